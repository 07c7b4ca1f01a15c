"""The documentation names only files the repository holds."""

import re
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
DOCS = ["README.md", *sorted(p.relative_to(REPO).as_posix() for p in (REPO / "docs").glob("*.md"))]
SHIPPED = re.compile(r"(?:docs/results|benchmarks/results|configs|checkpoints|data/episodes)"
                     r"/[A-Za-z0-9_\-./{}*]+")
PLACEHOLDER = re.compile(r"[{}*]|[A-Z]{3,}|mine")  # {a,b}, globs, NAME / SPLIT, examples


def named_files(text: str) -> set[str]:
    """Repository paths of shipped outputs that ``text`` names literally (not runtime
    folders such as ``*.json.parts/``, nor placeholders)."""
    paths = {m.rstrip(".,)`:;") for m in SHIPPED.findall(text)}
    return {p for p in paths if not PLACEHOLDER.search(p) and ".parts" not in p}


def test_named_files_finds_literal_paths_only():
    text = ("see docs/results/test-full.json, `configs/policy/steady.yaml`) and "
            "docs/results/NAME-val.json, docs/results/{a,b}.png, "
            "checkpoints/policy-mine.safetensors and docs/results/test-full.json.parts/")
    assert named_files(text) == {"docs/results/test-full.json", "configs/policy/steady.yaml"}


@pytest.mark.parametrize("doc", DOCS)
def test_every_file_a_doc_names_exists(doc):
    missing = sorted(p for p in named_files((REPO / doc).read_text()) if not (REPO / p).exists())
    assert not missing, f"{doc} names files the repository does not hold: {missing}"
