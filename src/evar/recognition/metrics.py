"""Recognition metrics: accuracy by difficulty and category, uncertainty, AUROC, ECE."""

from __future__ import annotations

from typing import Any

import numpy as np

from evar.task import CATEGORIES, LEVELS


def topk_correct(scores: np.ndarray, labels: np.ndarray, k: int = 1) -> np.ndarray:
    """Whether the label is among the ``k`` highest scores: scores [N, ..., K] (beliefs or
    probabilities) and labels [N] -> [N, ...] bool. A vacuous opinion (all scores zero, e.g.
    a view without the target's box) names no class, so it is never right."""
    top = np.argsort(-scores, axis=-1, kind="stable")[..., :k]
    label = labels.reshape(labels.shape + (1,) * (scores.ndim - 1))
    return (top == label).any(-1) & (scores.max(-1) > 0)


def auroc(scores: np.ndarray, positives: np.ndarray) -> float:
    """Area under the ROC curve of ``scores`` for detecting ``positives`` (ties count half).

    NaN when either class is empty.
    """
    positives = positives.astype(bool)
    n_pos, n_neg = int(positives.sum()), int((~positives).sum())
    if n_pos == 0 or n_neg == 0:
        return float("nan")
    order = np.argsort(scores, kind="mergesort")
    ranks = np.empty(len(scores))
    sorted_scores = scores[order]
    # average ranks over ties
    starts = np.r_[0, np.flatnonzero(np.diff(sorted_scores)) + 1]
    ends = np.r_[starts[1:], len(scores)]
    for start, end in zip(starts, ends, strict=True):
        ranks[order[start:end]] = (start + end - 1) / 2 + 1
    return float((ranks[positives].sum() - n_pos * (n_pos + 1) / 2) / (n_pos * n_neg))


def calibration(confidence: np.ndarray, correct: np.ndarray, bins: int = 15
                ) -> tuple[float, list[dict[str, float]]]:
    """Expected calibration error over equal-width confidence bins, and the bins."""
    edges = np.linspace(0, 1, bins + 1)
    index = np.clip(np.digitize(confidence, edges[1:-1]), 0, bins - 1)
    table, ece = [], 0.0
    for b in range(bins):
        members = index == b
        count = int(members.sum())
        acc = float(correct[members].mean()) if count else 0.0
        conf = float(confidence[members].mean()) if count else 0.0
        ece += count / max(len(confidence), 1) * abs(acc - conf)
        table.append({"low": float(edges[b]), "high": float(edges[b + 1]), "count": count,
                      "accuracy": acc, "confidence": conf})
    return ece, table


def recognition_metrics(belief: np.ndarray, uncertainty: np.ndarray, probability: np.ndarray,
                        labels: np.ndarray, difficulty: np.ndarray, *,
                        error_score: np.ndarray | None = None) -> dict[str, Any]:
    """Single-view metrics, keyed as the ``evar recognizer eval`` JSON contract.

    Args:
        belief: [N, K] beliefs (softmax: probabilities). Predictions are their argmax.
        uncertainty: [N] uncertainty mass (softmax: 0).
        probability: [N, K] expected probabilities (evidential: alpha / S), for ECE.
        labels, difficulty: [N] class index and level (0 easy, 1 moderate, 2 hard).
        error_score: score used for the error-detection AUROC (default ``uncertainty``;
            pass ``1 - max probability`` for a softmax model).
    """
    top1 = topk_correct(belief, labels, 1)
    top3 = topk_correct(belief, labels, 3)
    groups = {level: difficulty == i for i, level in enumerate(LEVELS)}
    groups["all"] = np.ones(len(labels), bool)

    def by_group(values: np.ndarray, scale: float = 1.0) -> dict[str, float]:
        return {name: float(values[mask].mean() * scale) if mask.any() else float("nan")
                for name, mask in groups.items()}

    ece, bins = calibration(probability.max(axis=1), top1)
    score = uncertainty if error_score is None else error_score
    per_category = {}
    for k, name in enumerate(CATEGORIES[:belief.shape[1]]):
        members = labels == k
        per_category[name] = {"count": int(members.sum()),
                              "top1": float(top1[members].mean() * 100) if members.any()
                              else float("nan")}
    return {
        "episodes": len(labels),
        "top1": by_group(top1, 100.0),
        "top3": by_group(top3, 100.0),
        "uncertainty": by_group(uncertainty),
        "auroc_uncertainty_error": auroc(score, ~top1),
        "ece": ece,
        "reliability": bins,
        "by_category": per_category,
    }
