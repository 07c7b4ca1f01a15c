"""The single-view evaluation (``evar recognizer eval``) and its reliability plot."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from evar.recognition.inference import predict
from evar.recognition.metrics import recognition_metrics
from evar.recognition.model import QueryBoxRecognizer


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
                   channels_last: bool = True, bf16: bool | None = None) -> dict[str, Any]:
    """Metrics of a model on rendered first views (see :func:`recognition_metrics`)."""
    out = predict(model, views["images"], views["boxes"], channels_last=channels_last,
                  bf16=bf16)
    return recognition_metrics(out["belief"], out["uncertainty"], out["probability"],
                               views["labels"], views["difficulty"],
                               error_score=out["error_score"])
