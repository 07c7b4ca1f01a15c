"""Batch inference and the single-view evaluation (``evar recognizer eval``)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import torch

from evar.recognition.metrics import recognition_metrics
from evar.recognition.model import QueryBoxRecognizer


@torch.no_grad()
def predict(model: QueryBoxRecognizer, images: np.ndarray, boxes: np.ndarray, *,
            batch_size: int = 32, channels_last: bool = True, bf16: bool = True
            ) -> dict[str, np.ndarray]:
    """Opinions for uint8 images [N, H, W, 3] and boxes [N, 4].

    Runs a :meth:`~QueryBoxRecognizer.fused` copy (``model`` itself is left as it is).
    Returns ``belief`` [N, K], ``uncertainty`` [N], ``probability`` [N, K] (evidential:
    alpha / S; softmax: the softmax) and ``error_score`` [N] (evidential: u; softmax: one
    minus the top probability), all float32.
    """
    net = model if model.is_fused else model.fused()  # BatchNorm folded: ~1.4x faster
    if channels_last:
        net = net.to(memory_format=torch.channels_last)
    parts: dict[str, list[np.ndarray]] = {"belief": [], "uncertainty": [], "probability": []}
    for start in range(0, len(images), batch_size):
        x = torch.from_numpy(np.ascontiguousarray(images[start:start + batch_size]))
        x = x.permute(0, 3, 1, 2).float() / 255.0
        if channels_last:
            x = x.contiguous(memory_format=torch.channels_last)
        b = torch.from_numpy(np.asarray(boxes[start:start + batch_size], np.float32))
        with torch.autocast("cpu", dtype=torch.bfloat16, enabled=bf16):
            out = net(x, b)
        if out.evidence is not None:
            alpha = out.evidence.float() + 1
            probability = alpha / alpha.sum(-1, keepdim=True)
        else:
            probability = out.belief.float()
        parts["belief"].append(out.belief.float().numpy())
        parts["uncertainty"].append(out.uncertainty.float().numpy())
        parts["probability"].append(probability.numpy())
    result = {k: np.concatenate(v) for k, v in parts.items()}
    if model.config.head == "softmax":
        result["error_score"] = 1.0 - result["probability"].max(axis=1)
    else:
        result["error_score"] = result["uncertainty"]
    return result


def reliability_plot(metrics: dict[str, Any], path: str | Path, title: str) -> Path:
    """Reliability diagram (accuracy vs confidence per bin, counts below) as a PNG."""
    import io

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from evar.fileio import atomic_write_bytes

    bins = metrics["reliability"]
    centers = [(b["low"] + b["high"]) / 2 for b in bins]
    width = bins[0]["high"] - bins[0]["low"]
    fig, (top, bottom) = plt.subplots(2, 1, figsize=(5, 6), sharex=True,
                                      gridspec_kw={"height_ratios": [3, 1]})
    top.bar(centers, [b["accuracy"] for b in bins], width=width * 0.95, color="tab:blue",
            label="accuracy")
    top.plot([0, 1], [0, 1], "k--", lw=1, label="perfect calibration")
    top.set_ylabel("accuracy")
    top.set_title(f"{title}\nECE {metrics['ece']:.3f}, top-1 {metrics['top1']['all']:.1f} %")
    top.legend(loc="upper left")
    bottom.bar(centers, [b["count"] for b in bins], width=width * 0.95, color="0.5")
    bottom.set_xlabel("confidence (top expected probability)")
    bottom.set_ylabel("count")
    fig.tight_layout()
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", dpi=100)
    plt.close(fig)
    return atomic_write_bytes(path, buffer.getvalue())


def evaluate_views(model: QueryBoxRecognizer, views: dict[str, np.ndarray], *,
                   channels_last: bool = True, bf16: bool = True) -> dict[str, Any]:
    """Metrics of a model on rendered first views (see :func:`recognition_metrics`)."""
    out = predict(model, views["images"], views["boxes"], channels_last=channels_last,
                  bf16=bf16)
    return recognition_metrics(out["belief"], out["uncertainty"], out["probability"],
                               views["labels"], views["difficulty"],
                               error_score=out["error_score"])
