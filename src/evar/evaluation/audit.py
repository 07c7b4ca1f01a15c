"""The shortcut audit: how much of the category do the query box and the target's colour give
away without looking at the object's appearance?

k-nearest-neighbour classifiers are fitted on one split's first views and scored on
another's: (a) on the query box's geometry only (centre x, centre y, width, height, as
fractions of the image), (b) on the box plus the mean and spread of the target's visible
colour (RGB over its mask). A world that tests recognition keeps both far below what a
recognizer reaches on the same views.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from tqdm import tqdm

from evar.agents.heuristics import SingleViewAgent
from evar.agents.loop import run_episodes
from evar.errors import ConfigError
from evar.task import CATEGORIES, UNKNOWN_CLASS
from evar.world.episodes.records import Episode
from evar.world.sim.kinematics import AgentConfig

CHUNK = 300  # episodes rendered at a time (bounds memory)


def first_view_features(episodes: Sequence[Episode], height: int, width: int, *,
                        body: AgentConfig | None = None, progress: bool = False
                        ) -> dict[str, np.ndarray]:
    """Per episode: ``box`` float64[N, 4] (cx, cy, w, h as image fractions), ``colour``
    float64[N, 6] (mean and standard deviation of R, G, B over the target's visible pixels,
    in [0, 1]) and ``labels`` int64[N]."""
    boxes, colours = [], []
    bar = tqdm(total=len(episodes), desc="first views", unit="ep", disable=not progress)
    for start in range(0, len(episodes), CHUNK):
        rollout = run_episodes(episodes[start:start + CHUNK], SingleViewAgent(), height=height,
                               width=width, record_masks=True, body=body)
        bar.update(len(rollout.episode_ids))
        assert rollout.masks is not None
        x0, y0, x1, y1 = rollout.boxes[:, 0].astype(np.float64).T
        boxes.append(np.stack([(x0 + x1) / 2 / width, (y0 + y1) / 2 / height,
                               (x1 - x0) / width, (y1 - y0) / height], 1))
        for image, mask in zip(rollout.images[:, 0], rollout.masks[:, 0], strict=True):
            pixels = image[mask.astype(bool)].astype(np.float64) / 255
            if len(pixels) == 0:
                colours.append(np.zeros(6))
            else:
                colours.append(np.concatenate([pixels.mean(0), pixels.std(0)]))
    bar.close()
    return {"box": np.concatenate(boxes) if boxes else np.zeros((0, 4)),
            "colour": np.array(colours).reshape(-1, 6),
            "labels": np.array([e.target_category_index for e in episodes], np.int64)}


def knn_predict(train: np.ndarray, labels: np.ndarray, query: np.ndarray, k: int
                ) -> np.ndarray:
    """Majority class of each query's ``k`` nearest training points (Euclidean, on features
    standardised by the training set's mean and spread); ties go to the class with the
    nearest member among the tied."""
    if k < 1 or k > len(train):
        raise ConfigError(f"k must be in 1..{len(train)} (training points), got {k}")
    mean, std = train.mean(0), train.std(0)
    std[std == 0] = 1.0
    a, b = (train - mean) / std, (query - mean) / std
    predictions = np.empty(len(query), np.int64)
    for start in range(0, len(b), 1024):
        block = b[start:start + 1024]
        distance = ((block[:, None, :] - a[None, :, :]) ** 2).sum(-1)
        nearest = np.argsort(distance, axis=1, kind="stable")[:, :k]
        for row, neighbours in enumerate(nearest):
            votes = np.bincount(labels[neighbours], minlength=labels.max() + 1)
            tied = np.flatnonzero(votes == votes.max())
            # neighbours are ordered nearest first: the first whose class is tied wins
            predictions[start + row] = next(int(c) for c in labels[neighbours] if c in tied)
    return predictions


def _top1(predictions: np.ndarray, labels: np.ndarray) -> dict[str, Any]:
    per_category = {}
    for index, name in enumerate(CATEGORIES):
        members = labels == index
        if members.any():
            per_category[name] = {"count": int(members.sum()),
                                  "top1": float((predictions[members] == index).mean() * 100)}
    return {"top1": float((predictions == labels).mean() * 100), "by_category": per_category}


def shortcut_audit(fit: Sequence[Episode], score: Sequence[Episode], *, height: int = 256,
                   width: int = 320, k: int = 15, body: AgentConfig | None = None,
                   progress: bool = False) -> dict[str, Any]:
    """Fit k-NN on ``fit``'s first views and score on ``score``'s; percent top-1. Episodes
    whose target is of an open-set category (no class to give away) are left out of both.

    ``body`` is the camera the views are rendered with (default ``AgentConfig()``).

    Returns ``box_top1``, ``box_colour_top1``, ``majority_top1`` (always the most common
    class of ``fit``), their per-category top-1, and the sizes.
    """
    fit, score = ([e for e in episodes if e.target_category_index != UNKNOWN_CLASS]
                  for episodes in (fit, score))
    if not fit or not score:
        raise ConfigError("the audit needs episodes with known targets to fit on and to "
                          "score on")
    a = first_view_features(fit, height, width, body=body, progress=progress)
    b = first_view_features(score, height, width, body=body, progress=progress)
    box = _top1(knn_predict(a["box"], a["labels"], b["box"], k), b["labels"])
    both = _top1(knn_predict(np.hstack([a["box"], a["colour"]]), a["labels"],
                             np.hstack([b["box"], b["colour"]]), k), b["labels"])
    majority = int(np.bincount(a["labels"]).argmax())
    return {"box_top1": box["top1"], "box_colour_top1": both["top1"],
            "majority_top1": float((b["labels"] == majority).mean() * 100),
            "majority_class": CATEGORIES[majority], "k": k, "fit_episodes": len(fit),
            "score_episodes": len(score), "height": height, "width": width,
            "box_by_category": box["by_category"],
            "box_colour_by_category": both["by_category"]}


def format_audit(result: dict[str, Any]) -> str:
    """The audit as text: overall top-1, then per category."""
    lines = [f"shortcut audit: {result['k']}-NN fitted on {result['fit_episodes']} first "
             f"views, scored on {result['score_episodes']}",
             f"  box geometry only:        {result['box_top1']:5.1f} % top-1",
             f"  box + visible colour:     {result['box_colour_top1']:5.1f} % top-1",
             f"  majority class ({result['majority_class']}): {result['majority_top1']:5.1f} %",
             f"  {'category':<18}{'count':>6}{'box':>8}{'box+colour':>12}"]
    for name, row in result["box_by_category"].items():
        colour = result["box_colour_by_category"][name]["top1"]
        lines.append(f"  {name:<18}{row['count']:>6}{row['top1']:>8.1f}{colour:>12.1f}")
    return "\n".join(lines)
