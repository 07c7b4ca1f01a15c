"""Frame shards: compressed ``.npz`` files of (image, box, label) plus a JSON manifest.

A shard holds ``images`` uint8[N, H, W, 3], ``boxes`` float32[N, 4] (xyxy pixels, the target's
visible pixels), ``labels`` int16[N], ``difficulty`` int8[N] (of the episode), ``steps``
int8[N] and ``visible_pixels`` int32[N]. ``manifest.json`` lists the finished shards, so an
interrupted collection resumes where it stopped. For training, images are unpacked once into
an uncompressed memory-mapped cache next to the shards (random access without holding the
data set in memory).
"""

from __future__ import annotations

import json
import os
import zipfile
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from evar.errors import DataFileError
from evar.fileio import atomic_write_json, atomic_write_npz, file_sha256

MANIFEST = "manifest.json"
FORMAT = "evar-frames-1"
ARRAYS = ("images", "boxes", "labels", "difficulty", "steps", "visible_pixels")


def write_shard(path: Path, arrays: dict[str, np.ndarray]) -> str:
    """Write one shard atomically; returns its sha256."""
    missing = [name for name in ARRAYS if name not in arrays]
    if missing:
        raise ValueError(f"shard arrays missing {missing}")
    written = atomic_write_npz(path, {name: arrays[name] for name in ARRAYS}, compressed=True)
    return file_sha256(written)


def read_shard(path: Path) -> dict[str, np.ndarray]:
    """Read and check one shard; raises :class:`DataFileError` naming the file."""
    if not path.is_file():
        raise DataFileError(f"{path}: shard is missing")
    try:
        with np.load(path, allow_pickle=False) as data:
            arrays = {name: data[name] for name in ARRAYS}
    except (OSError, ValueError, KeyError, EOFError, zipfile.BadZipFile) as error:
        raise DataFileError(f"{path}: corrupt or truncated shard ({error})") from None
    n = len(arrays["labels"])
    if any(len(a) != n for a in arrays.values()) or arrays["images"].ndim != 4:
        raise DataFileError(f"{path}: shard arrays disagree in length or shape")
    return arrays


def load_manifest(root: Path) -> dict[str, Any]:
    """The manifest of a shard directory (an empty one if none was written yet)."""
    path = root / MANIFEST
    if not path.exists():
        return {"format": FORMAT, "config": None, "shards": []}
    try:
        manifest = json.loads(path.read_text())
    except (OSError, json.JSONDecodeError) as error:
        raise DataFileError(f"{path}: unreadable manifest ({error})") from None
    if manifest.get("format") != FORMAT:
        raise DataFileError(f"{path}: not an evar frame manifest (format "
                            f"{manifest.get('format')!r})")
    return dict(manifest)


def save_manifest(root: Path, manifest: dict[str, Any]) -> None:
    """Write the manifest atomically."""
    atomic_write_json(root / MANIFEST, manifest)


@dataclass
class FrameSet:
    """All frames of a shard directory, images memory-mapped, metadata in memory."""

    images: np.ndarray
    boxes: np.ndarray
    labels: np.ndarray
    difficulty: np.ndarray
    steps: np.ndarray

    def __len__(self) -> int:
        return len(self.labels)


def open_frames(root: Path, *, max_shards: int = 0) -> FrameSet:
    """Open a shard directory for training, unpacking images into ``cache/`` on first use;
    ``max_shards`` > 0 uses only the first that many shards (by index).

    Raises:
        DataFileError: for a missing manifest, too few shards, or a missing, corrupt or
            altered shard.
    """
    root = Path(root)
    manifest = load_manifest(root)
    if not manifest["shards"]:
        raise DataFileError(f"{root}: no finished shards (run `evar recognizer collect`)")
    if max_shards:
        if len(manifest["shards"]) < max_shards:
            raise DataFileError(f"{root}: {len(manifest['shards'])} finished shards, "
                                f"{max_shards} asked for")
        manifest["shards"] = sorted(manifest["shards"], key=lambda e: e["index"])[:max_shards]
    cache = root / "cache"
    cache.mkdir(exist_ok=True)
    images: list[np.ndarray] = []
    rest: dict[str, list[np.ndarray]] = {name: [] for name in ARRAYS[1:]}
    for entry in manifest["shards"]:
        shard = root / entry["file"]
        cached = cache / (Path(entry["file"]).stem + f"-{entry['sha256'][:12]}.npy")
        if cached.exists():
            meta = np.load(cache / (cached.stem + "-meta.npz"))
            arrays = {name: meta[name] for name in ARRAYS[1:]}
        else:
            digest = file_sha256(shard) if shard.exists() else ""
            if digest != entry["sha256"]:
                raise DataFileError(f"{shard}: missing or altered since it was written "
                                    "(sha256 mismatch); re-run the collection")
            arrays = read_shard(shard)
            # unique temporary names: several runs may unpack the same cache at once
            tag = f".{os.getpid()}.tmp"
            meta_path = cache / (cached.stem + "-meta.npz")
            meta_tmp = meta_path.with_suffix(f"{tag}.npz")
            tmp = cached.with_suffix(f"{tag}.npy")
            np.save(tmp, arrays.pop("images"))
            meta_arrays: dict[str, Any] = arrays
            np.savez(meta_tmp, **meta_arrays)
            os.replace(meta_tmp, meta_path)
            os.replace(tmp, cached)
        images.append(np.load(cached, mmap_mode="r"))
        for name in ARRAYS[1:]:
            rest[name].append(arrays[name])
    shapes = {a.shape[1:] for a in images}
    if len(shapes) != 1:
        raise DataFileError(f"{root}: shards have different image shapes {sorted(shapes)}")
    return FrameSet(
        images=_ConcatenatedImages(images),  # type: ignore[arg-type]
        boxes=np.concatenate(rest["boxes"]), labels=np.concatenate(rest["labels"]),
        difficulty=np.concatenate(rest["difficulty"]), steps=np.concatenate(rest["steps"]))


class _ConcatenatedImages:
    """Index several memory-mapped arrays as one, without copying them."""

    def __init__(self, parts: list[np.ndarray]) -> None:
        self.parts = parts
        self.offsets = np.cumsum([0] + [len(p) for p in parts])
        self.shape = (int(self.offsets[-1]), *parts[0].shape[1:])

    def __len__(self) -> int:
        return self.shape[0]

    def __getitem__(self, index: np.ndarray) -> np.ndarray:
        index = np.asarray(index)
        part = np.searchsorted(self.offsets, index, side="right") - 1
        return np.stack([self.parts[p][i - self.offsets[p]] for p, i in zip(part, index,
                                                                               strict=True)])
