"""``evar bench recognizer``: images per second for inference and training, against the
plain torchvision ResNet on the same input."""

from __future__ import annotations

import time
from collections.abc import Sequence
from typing import Any

import torch
import torchvision

from evar.recognition.model import build_recognizer

PROFILES: dict[str, tuple[str, int, int]] = {"default": ("resnet18", 256, 320),
                                             "paper": ("resnet50", 640, 800)}


def _rate(fn: Any, images: int, repeats: int) -> float:
    fn()  # warm-up
    start = time.perf_counter()
    for _ in range(repeats):
        fn()
    return images * repeats / (time.perf_counter() - start)


def bench_profile(name: str, *, batches: Sequence[int] = (1, 32), train_batch: int = 16,
                  repeats: int = 3, fast: bool = True) -> dict[str, Any]:
    """Rates of one profile; ``fast`` uses channels_last + bf16 autocast. Inference uses the
    BatchNorm-folded model (as ``evar`` does); the torchvision reference is unfolded."""
    backbone, height, width = PROFILES[name]
    torch.manual_seed(0)
    model = build_recognizer(backbone=backbone).eval().fused()  # evar's inference path
    plain = getattr(torchvision.models, backbone)(weights=None).eval()
    plain.fc = torch.nn.Identity()
    if fast:
        model = model.to(memory_format=torch.channels_last)
        plain = plain.to(memory_format=torch.channels_last)
    row: dict[str, Any] = {"profile": name, "backbone": backbone, "height": height,
                           "width": width, "channels_last_bf16": fast}
    for batch in batches:
        images = torch.rand(batch, 3, height, width)
        if fast:
            images = images.contiguous(memory_format=torch.channels_last)
        boxes = torch.tensor([[width * 0.3, height * 0.3, width * 0.6, height * 0.7]] * batch)

        def ours(x: torch.Tensor = images, b: torch.Tensor = boxes) -> None:
            with torch.no_grad(), torch.autocast("cpu", torch.bfloat16, enabled=fast):
                model(x, b)

        def reference(x: torch.Tensor = images) -> None:
            with torch.no_grad(), torch.autocast("cpu", torch.bfloat16, enabled=fast):
                plain(x)

        row[f"inference_per_s_b{batch}"] = _rate(ours, batch, repeats)
        row[f"torchvision_per_s_b{batch}"] = _rate(reference, batch, repeats)
        row[f"ratio_b{batch}"] = row[f"inference_per_s_b{batch}"] / row[
            f"torchvision_per_s_b{batch}"]
    model = build_recognizer(backbone=backbone).train()
    if fast:
        model = model.to(memory_format=torch.channels_last)
    optimizer = torch.optim.SGD(model.parameters(), lr=1e-3, momentum=0.9)
    images = torch.rand(train_batch, 3, height, width)
    if fast:
        images = images.contiguous(memory_format=torch.channels_last)
    boxes = torch.tensor([[width * 0.3, height * 0.3, width * 0.6, height * 0.7]] * train_batch)
    labels = torch.randint(0, 27, (train_batch,))

    def step() -> None:
        with torch.autocast("cpu", torch.bfloat16, enabled=fast):
            out = model(images, boxes)
        loss = torch.nn.functional.cross_entropy(out.logits.float(), labels)
        optimizer.zero_grad()
        loss.backward()
        optimizer.step()

    row["train_per_s"] = _rate(step, train_batch, repeats)
    row["train_batch"] = train_batch
    return row


def bench_recognizer(profiles: Sequence[str] = ("default", "paper"), *, repeats: int = 3,
                     fast: bool = True) -> dict[str, Any]:
    """:func:`bench_profile` for each profile (paper: fewer repeats, training batch 4)."""
    rows = [bench_profile(name, repeats=repeats if name == "default" else 1,
                          train_batch=16 if name == "default" else 4, fast=fast)
            for name in profiles]
    return {"benchmark": "recognizer", "threads": torch.get_num_threads(),
            "torch": torch.__version__, "results": rows}


def format_recognizer(result: dict[str, Any]) -> str:
    """Text table of :func:`bench_recognizer`."""
    lines = [f"recognizer bench, {result['threads']} threads"]
    for row in result["results"]:
        lines.append(
            f"  {row['profile']} ({row['backbone']}, {row['height']}x{row['width']}"
            f"{', channels_last+bf16' if row['channels_last_bf16'] else ', fp32'}): "
            f"inference {row['inference_per_s_b1']:.1f} img/s at batch 1, "
            f"{row['inference_per_s_b32']:.1f} at 32 (torchvision trunk "
            f"{row['torchvision_per_s_b32']:.1f}, ratio {row['ratio_b32']:.2f}); "
            f"training {row['train_per_s']:.1f} img/s (batch {row['train_batch']})")
    return "\n".join(lines)
