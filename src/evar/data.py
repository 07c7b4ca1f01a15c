"""Where the shipped files are: one lookup for episode splits and checkpoints.

Shipped files keep their repository paths (``data/episodes/test.json.gz``,
``checkpoints/recognizer-evidential.safetensors``). They are found in the source checkout
(an editable install, or running from the repository) and otherwise as package data of a
non-editable ``pip install .`` (``evar/_shipped/``, which links to the same folders in the
checkout), whatever the working directory.
"""

from __future__ import annotations

import os
from pathlib import Path

from evar.errors import DataFileError
from evar.task import SPLITS

_PACKAGE = Path(__file__).resolve().parent
_ROOTS = (_PACKAGE.parents[1], _PACKAGE / "_shipped")
"""The source checkout (``src/evar/`` -> the repository), then the installed package data."""


def shipped_file(relative: str | os.PathLike[str]) -> Path:
    """The shipped file at repository path ``relative``; raises :class:`DataFileError`
    naming the places looked in."""
    for root in _ROOTS:
        candidate = root / relative
        if candidate.is_file():
            return candidate
    raise DataFileError(f"shipped file {relative} not found (looked in "
                        f"{', '.join(str(r) for r in _ROOTS)})")


def portable_path(path: str | os.PathLike[str]) -> str:
    """``path`` as a results file records it: relative to the repository (or the installed
    package data) when it lies in one, so that the record reads on another machine or
    checkout (:func:`recorded_file`); else absolute."""
    resolved = Path(path).resolve()
    inside = [resolved.relative_to(root.resolve()) for root in _ROOTS
              if resolved.is_relative_to(root.resolve())]
    # the innermost root: an installed package's data lies below the checkout-style root too
    return str(min(inside, key=lambda p: len(p.parts))) if inside else str(resolved)


def recorded_file(path: str | os.PathLike[str]) -> Path:
    """A file named in a results record: the path itself where it exists (or is absolute),
    else the shipped file at that repository path (see :func:`portable_path`)."""
    given = Path(path)
    if given.exists() or given.is_absolute():
        return given
    try:
        return shipped_file(given)
    except DataFileError:
        return given  # reading it names the missing file


def split_file(split: str) -> Path:
    """The shipped episodes file of ``split`` (e.g. ``val``, ``test``; ``train``: the pool)."""
    return shipped_file(f"data/episodes/{split}.json.gz")


def episodes_path(name_or_path: str | os.PathLike[str]) -> Path:
    """A split name (one of :data:`evar.task.SPLITS`) as its shipped file, else the path (a
    repository path such as ``data/episodes/val.json.gz`` that does not exist here is the
    shipped file: :func:`recorded_file`)."""
    if isinstance(name_or_path, str) and name_or_path in SPLITS:
        return split_file(name_or_path)
    return recorded_file(name_or_path)


def recognizer_checkpoint(head: str) -> Path:
    """The shipped recognizer checkpoint of ``head`` (``evidential``, ``softmax``)."""
    return shipped_file(f"checkpoints/recognizer-{head}.safetensors")
