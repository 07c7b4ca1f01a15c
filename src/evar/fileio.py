"""Atomic file writes: results and checkpoints go to a temp file, then are renamed into place."""

from __future__ import annotations

import hashlib
import json
import math
import os
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import TYPE_CHECKING, Any

from evar.errors import ConfigError, EvarError

if TYPE_CHECKING:
    import torch

FP16_MAX = 65504.0
"""The largest finite float16."""


_UMASK = os.umask(0)
os.umask(_UMASK)
"""The process's umask, read once at import (reading it means setting it, which is not
thread-safe: another thread would create files meanwhile under umask 0)."""


def atomic_write_bytes(path: str | os.PathLike[str], data: bytes) -> Path:
    """Write ``data`` to ``path`` so that readers see the old file or the whole new one.

    Raises:
        EvarError: if the directory cannot be created or written.
    """
    target = Path(path)
    try:
        target.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".tmp", dir=target.parent)
    except OSError as error:
        raise EvarError(f"cannot write {target}: {error.strerror or error}") from None
    try:
        with os.fdopen(fd, "wb") as handle:
            handle.write(data)
            handle.flush()
            os.fsync(handle.fileno())
        os.chmod(tmp, 0o666 & ~_UMASK)  # mkstemp makes 0600; give the usual permissions
        os.replace(tmp, target)
    except OSError as error:  # a full disk, a directory in the way: the old file stays
        Path(tmp).unlink(missing_ok=True)
        raise EvarError(f"cannot write {target}: {error.strerror or error}") from None
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return target


def strict_json(obj: Any) -> Any:
    """``obj`` with every NaN or infinite float replaced by None (JSON ``null``: not
    measured), so that the JSON written is strict."""
    if isinstance(obj, float):
        return obj if math.isfinite(obj) else None
    if isinstance(obj, dict):
        return {k: strict_json(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [strict_json(v) for v in obj]
    return obj


def nan_for_null(obj: Any) -> Any:
    """The inverse of :func:`strict_json` for numbers read back: ``null`` becomes NaN."""
    if obj is None:
        return math.nan
    if isinstance(obj, dict):
        return {k: nan_for_null(v) for k, v in obj.items()}
    if isinstance(obj, list):
        return [nan_for_null(v) for v in obj]
    return obj


def atomic_write_json(path: str | os.PathLike[str], obj: Any) -> Path:
    """Write ``obj`` as indented strict JSON (NaN and infinities as ``null``), atomically
    (see :func:`atomic_write_bytes`)."""
    text = json.dumps(strict_json(obj), indent=2, allow_nan=False)
    return atomic_write_bytes(path, (text + "\n").encode())


def atomic_write_npz(path: str | os.PathLike[str], arrays: dict[str, Any], *,
                     compressed: bool = False) -> Path:
    """Write numpy arrays as ``.npz`` atomically (see :func:`atomic_write_bytes`)."""
    import io

    import numpy as np

    buffer = io.BytesIO()
    (np.savez_compressed if compressed else np.savez)(buffer, **arrays)
    return atomic_write_bytes(path, buffer.getvalue())


def file_sha256(path: str | os.PathLike[str]) -> str:
    """The hex sha256 of a file's bytes, read in 1 MiB blocks."""
    digest = hashlib.sha256()
    with open(path, "rb") as handle:
        for block in iter(lambda: handle.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()


def check_not_source(source: str | os.PathLike[str], out: str | os.PathLike[str]) -> None:
    """Refuse to write ``out`` over ``source`` (e.g. an export over the training checkpoint
    it reads, which ``--resume`` still needs).

    Raises:
        ConfigError: when both name the same file.
    """
    if Path(out).exists() and Path(source).exists() and Path(out).samefile(source):
        raise ConfigError(f"{out} is the file being read; write the output elsewhere")


def check_writable(directory: str | os.PathLike[str]) -> Path:
    """Create ``directory`` if needed and check that files can be written in it.

    Raises:
        EvarError: naming the directory, before any long job starts.
    """
    path = Path(directory)
    try:
        path.mkdir(parents=True, exist_ok=True)
        fd, probe = tempfile.mkstemp(prefix=".write-check.", dir=path)
        os.close(fd)
        os.unlink(probe)
    except OSError as error:
        raise EvarError(f"cannot write to {path}: {error.strerror or error}") from None
    return path


def check_output_file(path: str | os.PathLike[str]) -> Path:
    """Check, before a long job, that ``path`` can be written as a file: not a directory,
    in a writable directory. Raises :class:`EvarError` naming it."""
    target = Path(path)
    if target.is_dir():
        raise EvarError(f"cannot write {target}: it is a directory; give a file path")
    check_writable(target.parent)
    return target


@contextmanager
def exclusive_lock(path: str | os.PathLike[str], *, what: str) -> Iterator[None]:
    """Hold an exclusive advisory lock on ``path`` (created if needed) for the block; a
    second holder gets an :class:`EvarError` naming ``what`` at once, never waits."""
    import fcntl

    handle = open(path, "a")
    try:
        try:
            fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            raise EvarError(f"cannot write {what}: it is locked") from None
        yield
    finally:
        handle.close()


def half_where_it_fits(tensor: torch.Tensor) -> torch.Tensor:
    """A float tensor as fp16 (for a shipped checkpoint), unless one of its values lies
    beyond fp16's range: a BatchNorm running variance can (it would turn into inf and zero
    its channel's output), and stays at its own precision. Other tensors are unchanged."""
    if not tensor.is_floating_point() or tensor.numel() == 0:
        return tensor
    if float(tensor.abs().max()) > FP16_MAX:
        return tensor
    return tensor.half()


def safetensors_bytes(tensors: dict[str, torch.Tensor], metadata: dict[str, str]) -> bytes:
    """``tensors`` and ``metadata`` as the bytes of a ``.safetensors`` file, the same bytes
    for the same contents: the library writes its metadata in hash order, which differs from
    process to process, and a checkpoint's identity is its sha256 (an evaluation's parts, a
    policy's recognizer). The header is rewritten with sorted keys (offsets are relative to
    the data, which is unchanged) and padded with spaces to a multiple of 8 bytes."""
    from safetensors.torch import save

    raw = save(tensors, metadata=metadata)
    size = int.from_bytes(raw[:8], "little")
    header = json.dumps(json.loads(raw[8:8 + size]), sort_keys=True, separators=(",", ":"),
                        ensure_ascii=False).encode()
    header += b" " * (-len(header) % 8)
    return len(header).to_bytes(8, "little") + header + raw[8 + size:]


def read_safetensors(path: str | os.PathLike[str], what: str
                     ) -> tuple[dict[str, Any], dict[str, str]]:
    """The tensors and the raw string metadata of a ``.safetensors`` file; one
    :class:`DataFileError` naming ``what`` (e.g. "checkpoint") for a missing or unreadable
    file."""
    import json

    from safetensors import SafetensorError
    from safetensors.torch import load

    from evar.errors import DataFileError

    target = Path(path)
    if not target.is_file():
        raise DataFileError(f"{target}: {what} does not exist")
    raw = target.read_bytes()
    try:
        tensors = load(raw)
        header = json.loads(raw[8:8 + int.from_bytes(raw[:8], "little")])
    except (SafetensorError, ValueError, OverflowError) as error:
        raise DataFileError(f"{target}: not a {what} ({error})") from None
    metadata = header.get("__metadata__", {}) if isinstance(header, dict) else {}
    return tensors, metadata

