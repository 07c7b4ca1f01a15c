"""What git tracks: no links except the package-data links, nothing that a local setup adds."""

import shutil
import subprocess
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
SHIPPED_LINKS = {"src/evar/_shipped/checkpoints", "src/evar/_shipped/configs",
                 "src/evar/_shipped/data"}
needs_git = pytest.mark.skipif(shutil.which("git") is None or not (REPO / ".git").exists(),
                               reason="not a git checkout")


@needs_git
def test_the_only_tracked_links_are_the_package_data_links():
    """A committed link in place of an ignored folder (runs, .venv) replaces that folder, and
    deletes its contents, in every checkout that merges it."""
    staged = subprocess.run(["git", "ls-files", "-s"], cwd=REPO, capture_output=True,
                            text=True, check=True).stdout.splitlines()
    links = {line.split("\t", 1)[1] for line in staged if line.startswith("120000 ")}
    assert links == SHIPPED_LINKS


@needs_git
@pytest.mark.parametrize("name", ["runs", ".venv", "out"])
def test_local_folders_are_ignored_even_as_links(name):
    result = subprocess.run(["git", "check-ignore", "--no-index", "-q", name], cwd=REPO)
    assert result.returncode == 0
