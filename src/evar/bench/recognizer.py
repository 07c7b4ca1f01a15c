"""``evar bench recognizer``: images per second for inference and training, against the
plain torchvision ResNet on the same input, on the CPU or (``device="cuda"``) a GPU."""

from __future__ import annotations

import time
from collections.abc import Sequence
from functools import partial
from typing import Any

import numpy as np
import torch
import torchvision

from evar.bench.machine import cpu_model
from evar.devices import synchronize, torch_device
from evar.recognition.inference import Predictor
from evar.recognition.model import build_recognizer
from evar.recognition.precision import native_bf16

PROFILES: dict[str, tuple[str, int, int]] = {"default": ("resnet18", 256, 320),
                                             "paper": ("resnet50", 640, 800)}


def _rate(fn: Any, images: int, repeats: int, device: torch.device) -> float:
    fn()  # warm-up
    synchronize(device)
    start = time.perf_counter()
    for _ in range(repeats):
        fn()
    synchronize(device)
    return images * repeats / (time.perf_counter() - start)


def bench_profile(name: str, *, batches: Sequence[int] = (1, 32), train_batch: int = 16,
                  repeats: int = 3, fast: bool = True, compile: bool = False,
                  device: str = "cpu") -> dict[str, Any]:
    """Rates of one profile on ``device``; ``fast`` uses channels_last + bf16 autocast.

    Inference is timed through :class:`~evar.recognition.inference.Predictor` on uint8 frames
    (evar's own path: BatchNorm folded, conversion included), eager and, with ``compile``,
    compiled (``compile_s``: the first call, compilation included); the torchvision
    reference is the unfolded eager ResNet on float input.
    """
    backbone, height, width = PROFILES[name]
    where = torch_device(device)
    rate = partial(_rate, repeats=repeats, device=where)
    torch.manual_seed(0)
    model = build_recognizer(backbone=backbone).eval()
    plain = getattr(torchvision.models, backbone)(weights=None).eval().to(where)
    plain.fc = torch.nn.Identity()
    if fast:
        plain = plain.to(memory_format=torch.channels_last)
    row: dict[str, Any] = {"profile": name, "backbone": backbone, "height": height,
                           "width": width, "channels_last_bf16": fast}
    rng = np.random.default_rng(0)
    for batch in batches:
        frames = rng.integers(0, 256, (batch, height, width, 3), dtype=np.uint8)
        boxes = np.array([[width * 0.3, height * 0.3, width * 0.6, height * 0.7]] * batch,
                         np.float32)
        images = torch.rand(batch, 3, height, width, device=where)
        if fast:
            images = images.contiguous(memory_format=torch.channels_last)
        eager = Predictor(model, batch_size=batch, channels_last=fast, bf16=fast, device=where)

        def reference(x: torch.Tensor = images) -> None:
            with torch.no_grad(), torch.autocast(where.type, torch.bfloat16, enabled=fast):
                plain(x)

        row[f"inference_per_s_b{batch}"] = rate(partial(eager, frames, boxes), batch)
        row[f"torchvision_per_s_b{batch}"] = rate(reference, batch)
        row[f"ratio_b{batch}"] = row[f"inference_per_s_b{batch}"] / row[
            f"torchvision_per_s_b{batch}"]
        if compile:
            compiled = Predictor(model, batch_size=batch, channels_last=fast, bf16=fast,
                                 compile="on", device=where)
            start = time.perf_counter()
            compiled(frames, boxes)
            row[f"compile_s_b{batch}"] = time.perf_counter() - start
            row[f"compiled_per_s_b{batch}"] = rate(partial(compiled, frames, boxes), batch)
    model = build_recognizer(backbone=backbone).train().to(where)
    if fast:
        model = model.to(memory_format=torch.channels_last)
    optimizer = torch.optim.SGD(model.parameters(), lr=1e-3, momentum=0.9)
    images = torch.rand(train_batch, 3, height, width, device=where)
    if fast:
        images = images.contiguous(memory_format=torch.channels_last)
    train_boxes = torch.tensor([[width * 0.3, height * 0.3, width * 0.6, height * 0.7]]
                               * train_batch, device=where)
    labels = torch.randint(0, 27, (train_batch,), device=where)

    def step() -> None:
        with torch.autocast(where.type, torch.bfloat16, enabled=fast):
            out = model(images, train_boxes)
        loss = torch.nn.functional.cross_entropy(out.logits.float(), labels)
        optimizer.zero_grad()
        loss.backward()
        optimizer.step()

    row["train_per_s"] = rate(step, train_batch)
    row["train_batch"] = train_batch
    return row


def bench_recognizer(profiles: Sequence[str] = ("default", "paper"), *, repeats: int = 3,
                     fast: bool = True, compile: bool = False, device: str = "cpu"
                     ) -> dict[str, Any]:
    """:func:`bench_profile` for each profile (paper: fewer repeats, training batch 4) on
    ``device``; ``gpu`` names the GPU (None on the CPU)."""
    where = torch_device(device)
    rows = [bench_profile(name, repeats=repeats if name == "default" else 1,
                          train_batch=16 if name == "default" else 4, fast=fast,
                          compile=compile, device=device)
            for name in profiles]
    return {"benchmark": "recognizer", "cpu": cpu_model(), "bf16_native": native_bf16(),
            "cpu_capability": torch.backends.cpu.get_cpu_capability(),
            "threads": torch.get_num_threads(), "torch": torch.__version__,
            "device": where.type,
            "gpu": torch.cuda.get_device_name(where) if where.type == "cuda" else None,
            "results": rows}


def format_recognizer(result: dict[str, Any]) -> str:
    """Text table of :func:`bench_recognizer`."""
    where = (f"GPU {result['gpu']}" if result.get("gpu") else
             f"{result['threads']} threads, {result['cpu']}, {result['cpu_capability']}, "
             f"native bf16: {'yes' if result['bf16_native'] else 'no'}")
    lines = [f"recognizer bench, {where}"]
    for row in result["results"]:
        lines.append(
            f"  {row['profile']} ({row['backbone']}, {row['height']}x{row['width']}"
            f"{', channels_last+bf16' if row['channels_last_bf16'] else ', fp32'}): "
            f"inference {row['inference_per_s_b1']:.1f} img/s at batch 1, "
            f"{row['inference_per_s_b32']:.1f} at 32 (torchvision trunk "
            f"{row['torchvision_per_s_b32']:.1f}, ratio {row['ratio_b32']:.2f}); "
            f"training {row['train_per_s']:.1f} img/s (batch {row['train_batch']})")
        if "compiled_per_s_b32" in row:
            lines.append(
                f"    compiled: {row['compiled_per_s_b1']:.1f} img/s at batch 1, "
                f"{row['compiled_per_s_b32']:.1f} at 32 (ratio to torchvision "
                f"{row['compiled_per_s_b32'] / row['torchvision_per_s_b32']:.2f}; compile "
                f"{row['compile_s_b1']:.0f} s + {row['compile_s_b32']:.0f} s)")
    return "\n".join(lines)
