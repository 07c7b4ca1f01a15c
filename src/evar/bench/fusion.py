"""``evar bench fusion``: fused opinions per second against a plain elementwise kernel."""

from __future__ import annotations

from collections.abc import Sequence
from functools import partial
from typing import Any

import torch

from evar.bench.timing import median_seconds
from evar.evidence import fuse, opinion
from evar.evidence.fusion import fusion_rule


def random_opinions(steps: int, batch: int, num_classes: int, *, seed: int = 0,
                    dtype: torch.dtype = torch.float32) -> tuple[torch.Tensor, torch.Tensor]:
    """Per-step opinions from random exp-evidence: beliefs [T, B, K], uncertainties [T, B]."""
    generator = torch.Generator().manual_seed(seed)
    logits = torch.randn((steps, batch, num_classes), generator=generator, dtype=dtype) * 2
    return opinion(torch.exp(logits))


def bench_fusion(*, rule: str = "ds", batches: Sequence[int] = (1, 1_000, 1_000_000),
                 steps: int = 10, num_classes: int = 27, min_total_s: float = 0.5,
                 dtype: torch.dtype = torch.float32) -> dict[str, Any]:
    """Time ``fuse(beliefs[T, B, K], unc[T, B], rule)`` for each batch size B.

    In the same run, times ``torch.mul`` over a tensor of the same bytes as the inputs (a memory
    bound elementwise kernel: one read, one write), so ``ratio_to_elementwise`` shows how far
    the rule is from the memory-bandwidth floor.
    """
    fusion_rule(rule)
    rows = []
    for batch in batches:
        beliefs, uncertainties = random_opinions(steps, batch, num_classes, dtype=dtype)
        flat = torch.cat([beliefs.reshape(-1), uncertainties.reshape(-1)])
        fuse_s = median_seconds(partial(fuse, beliefs, uncertainties, rule),
                                min_total_s=min_total_s)
        kernel_s = median_seconds(partial(torch.mul, flat, 1.0001), min_total_s=min_total_s)
        nbytes = flat.numel() * flat.element_size()
        rows.append({
            "batch": batch,
            "fused_per_s": batch / fuse_s,
            "fuse_seconds": fuse_s,
            "elementwise_per_s": batch / kernel_s,
            "elementwise_seconds": kernel_s,
            "input_bytes": nbytes,
            "elementwise_gbytes_per_s": 2 * nbytes / kernel_s / 1e9,
            "ratio_to_elementwise": fuse_s / kernel_s,
        })
    return {
        "benchmark": "fusion",
        "rule": rule,
        "steps": steps,
        "num_classes": num_classes,
        "dtype": str(dtype).removeprefix("torch."),
        "threads": torch.get_num_threads(),
        "torch": torch.__version__,
        "results": rows,
    }


def format_fusion(result: dict[str, Any]) -> str:
    """A small text table of :func:`bench_fusion`'s result."""
    lines = [
        f"fusion rule {result['rule']!r}, T={result['steps']}, K={result['num_classes']}, "
        f"{result['dtype']}, {result['threads']} threads",
        f"{'batch':>9} {'fused/s':>14} {'elementwise/s':>14} {'ratio':>7}",
    ]
    for row in result["results"]:
        lines.append(f"{row['batch']:>9} {row['fused_per_s']:>14.4g} "
                     f"{row['elementwise_per_s']:>14.4g} {row['ratio_to_elementwise']:>7.1f}")
    return "\n".join(lines)
