"""Recognizer checkpoints: one ``.safetensors`` file, configuration as JSON metadata.

Tensors: ``model.*`` (the state dict) and, in training checkpoints, ``optim.*`` (SGD momentum
buffers). Metadata: ``format``, ``model_config``, ``train_config``, ``class_names``,
``resolution`` ([H, W]), ``versions``, ``iteration`` and ``scheduler``; never pickled objects.
"""

from __future__ import annotations

import dataclasses
import json
from dataclasses import asdict
from pathlib import Path
from typing import Any

import torch
import torchvision

from evar import __version__
from evar.errors import DataFileError, EvarError
from evar.fileio import (
    atomic_write_bytes,
    half_where_it_fits,
    read_safetensors,
    safetensors_bytes,
)
from evar.recognition.model import QueryBoxRecognizer, RecognizerConfig, build_recognizer
from evar.task import CATEGORIES, GENERATOR_VERSION

FORMAT = "evar-recognizer-1"


def save_checkpoint(path: str | Path, model: QueryBoxRecognizer, *,
                    resolution: tuple[int, int], iteration: int = 0,
                    train_config: dict[str, Any] | None = None,
                    optimizer: torch.optim.Optimizer | None = None,
                    scheduler: Any = None, half: bool = False,
                    world: str = GENERATOR_VERSION) -> Path:
    """Write a checkpoint atomically; ``half`` stores float weights as fp16 (for shipping);
    ``world``: the world version of its training frames (an export keeps the recorded one)."""
    tensors: dict[str, torch.Tensor] = {}
    for name, value in model.state_dict().items():
        value = value.detach().cpu().contiguous()
        tensors[f"model.{name}"] = half_where_it_fits(value) if half else value
    if optimizer is not None:
        params = [p for group in optimizer.param_groups for p in group["params"]]
        for index, parameter in enumerate(params):
            buffer = optimizer.state.get(parameter, {}).get("momentum_buffer")
            if buffer is not None:
                tensors[f"optim.{index}"] = buffer.detach().cpu().contiguous()
    metadata = {
        "format": FORMAT,
        "model_config": json.dumps(asdict(model.config)),
        "train_config": json.dumps(train_config or {}),
        "class_names": json.dumps(list(CATEGORIES[:model.config.num_classes])),
        "resolution": json.dumps(list(resolution)),
        "versions": json.dumps({"evar": __version__, "torch": torch.__version__,
                                "torchvision": torchvision.__version__,
                                "world": world}),
        "iteration": str(iteration),
        "scheduler": json.dumps(scheduler.state_dict() if scheduler is not None else {}),
    }
    return atomic_write_bytes(path, safetensors_bytes(tensors, metadata))


def checkpoint_world(path: str | Path) -> str | None:
    """The world version a checkpoint records (its header alone is read; None where it
    records none or is no safetensors file)."""
    from safetensors import safe_open

    try:
        with safe_open(str(path), framework="pt") as handle:
            versions = json.loads((handle.metadata() or {}).get("versions", "{}"))
    except Exception:  # not a checkpoint: loading it names the problem
        return None
    world = versions.get("world") if isinstance(versions, dict) else None
    return world if isinstance(world, str) else None


def world_note(checkpoint: str | Path) -> str | None:
    """One line saying that ``checkpoint`` was trained on another world version than this
    evar builds (its scores on today's episodes are not the ones it was trained for), or
    None."""
    world = checkpoint_world(checkpoint)
    if world is None or world == GENERATOR_VERSION:
        return None
    return (f"note: {checkpoint} was trained on {world} frames; these episodes are "
            f"{GENERATOR_VERSION}'s")


def read_checkpoint(path: str | Path) -> tuple[dict[str, torch.Tensor], dict[str, Any]]:
    """Tensors and decoded metadata of a checkpoint file.

    Raises:
        DataFileError: if the file is missing, not safetensors, or not an evar checkpoint.
    """
    tensors, metadata = read_safetensors(path, "checkpoint")
    if metadata.get("format") != FORMAT:
        raise DataFileError(f"{path}: not an evar recognizer checkpoint (format "
                            f"{metadata.get('format')!r})")
    try:
        decoded = {k: json.loads(v) for k, v in metadata.items()
                   if k not in ("format", "iteration")}
    except json.JSONDecodeError as error:
        raise DataFileError(f"{path}: metadata is not valid JSON ({error})") from None
    iteration = metadata.get("iteration", "0")
    if not iteration.isdigit():
        raise DataFileError(f"{path}: iteration {iteration!r} is not a non-negative integer")
    decoded["iteration"] = int(iteration)
    resolution = decoded.get("resolution")
    if not (isinstance(resolution, list) and len(resolution) == 2 and all(
            isinstance(v, int) and not isinstance(v, bool) and 8 <= v <= 4096
            for v in resolution)):
        raise DataFileError(f"{path}: resolution {resolution!r} is not [height, width] in "
                            "pixels")
    for name, tensor in tensors.items():
        if tensor.is_floating_point() and not torch.isfinite(tensor).all():
            raise DataFileError(f"{path}: tensor {name} holds NaN or infinite values")
    return tensors, decoded


ADDED_MODEL_FIELDS: dict[str, Any] = {"prior_weight": 1.0}
"""Model-config fields added after checkpoints were shipped, with the value that the older
checkpoints were trained with."""


def _model_config(path: str | Path, saved: Any) -> RecognizerConfig:
    """The architecture a checkpoint names: every field present (or one added since, with the
    value older checkpoints had), none unknown, valid."""
    fields = {f.name for f in dataclasses.fields(RecognizerConfig)}
    if not isinstance(saved, dict):
        raise DataFileError(f"{path}: metadata has no model_config")
    saved = ADDED_MODEL_FIELDS | saved
    unknown, missing = sorted(set(saved) - fields), sorted(fields - set(saved))
    if unknown or missing:
        raise DataFileError(f"{path}: model_config " + "; ".join(
            part for part in (f"has unknown keys {unknown}" if unknown else "",
                              f"lacks {missing}" if missing else "") if part))
    try:
        return RecognizerConfig(**saved)
    except (EvarError, TypeError) as error:
        raise DataFileError(f"{path}: model_config is invalid ({error})") from None


def check_task_classes(path: str | Path, meta: dict[str, Any]) -> None:
    """Refuse a checkpoint whose class names are not the task's 27 categories in order."""
    if meta.get("class_names") != list(CATEGORIES):
        raise DataFileError(f"{path}: its classes are not the task's 27 categories in order "
                            "(evar.task.CATEGORIES)")


def load_recognizer(path: str | Path, *, num_classes: int | None = None,
                    resolution: tuple[int, int] | None = None
                    ) -> tuple[QueryBoxRecognizer, dict[str, Any]]:
    """Build the recognizer a checkpoint describes and load its weights (as fp32).

    Raises:
        DataFileError: for a file that is not a checkpoint, a class count or resolution other
            than the one asked for, or weights that do not fit the architecture.
    """
    tensors, meta = read_checkpoint(path)
    config = _model_config(path, meta.get("model_config"))
    if num_classes is not None and config.num_classes != num_classes:
        raise DataFileError(f"{path}: checkpoint has {config.num_classes} classes, expected "
                            f"{num_classes}")
    if resolution is not None and tuple(meta["resolution"]) != tuple(resolution):
        raise DataFileError(f"{path}: checkpoint was trained at {meta['resolution'][0]}x"
                            f"{meta['resolution'][1]}, expected {resolution[0]}x{resolution[1]}")
    model = build_recognizer(**asdict(config))
    state = {k.removeprefix("model."): v.float() if v.is_floating_point() else v
             for k, v in tensors.items() if k.startswith("model.")}
    try:
        model.load_state_dict(state, strict=True)
    except RuntimeError as error:
        first = str(error).splitlines()[0]
        raise DataFileError(f"{path}: weights do not fit a {config.backbone} recognizer "
                            f"({first})") from None
    return model, meta


def restore_optimizer(tensors: dict[str, torch.Tensor], optimizer: torch.optim.Optimizer
                      ) -> None:
    """Put saved SGD momentum buffers back (parameters in the optimizer's order)."""
    params = [p for group in optimizer.param_groups for p in group["params"]]
    for index, parameter in enumerate(params):
        key = f"optim.{index}"
        if key in tensors:
            optimizer.state[parameter]["momentum_buffer"] = tensors[key].clone()
