"""Metrics of rollouts, computed from :class:`Records` only (the ``evar eval`` JSON rows)."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
import torch

from evar.evaluation.rollout import Records
from evar.evidence import RunningFusion
from evar.task import ACTIONS, CATEGORIES, LEVELS

GROUPS = (*LEVELS, "all")

MEASURES = ("top1", "top3", "top1_by_step", "top3_by_step", "change", "uncertainty_by_step",
            "stderr_top1_all", "uncertainty_by_level", "by_category", "distance_by_step",
            "visible_by_step", "action_shares_by_step")
"""The numeric fields of a results row (JSON ``null`` in them: not measured, e.g. a
difficulty level without episodes)."""

ROW_KEYS = ("recognizer", "agent", "passive", "fusion", "episodes", "seeds", *MEASURES,
            "action_names")
"""The fields every results row has (:func:`summarize`)."""


def fused_by_step(records: Records, rule: str, *, observed: int | None = None
                  ) -> tuple[np.ndarray, np.ndarray]:
    """The opinion fused over steps 1..t for every t: beliefs [E, T, K], uncertainty [E, T].

    Only the first ``observed`` steps are fused (default all); the opinion is then held, so a
    single view repeated over T steps is not fused with itself.
    """
    fusion = RunningFusion(rule)
    beliefs, uncertainties = [], []
    belief = torch.from_numpy(records.belief.astype(np.float64))
    unc = torch.from_numpy(records.uncertainty.astype(np.float64))
    steps = belief.shape[1]
    for t in range(min(steps, observed or steps)):
        fused = fusion.update(belief[:, t], unc[:, t])
        beliefs.append(fused.belief.numpy())
        uncertainties.append(fused.uncertainty.numpy())
    beliefs += beliefs[-1:] * (steps - len(beliefs))
    uncertainties += uncertainties[-1:] * (steps - len(uncertainties))
    return np.stack(beliefs, 1), np.stack(uncertainties, 1)


def _correct(belief: np.ndarray, labels: np.ndarray, k: int) -> np.ndarray:
    """[E, T] whether the label is in the top ``k`` of each fused belief."""
    top = np.argsort(-belief, axis=-1, kind="stable")[..., :k]
    return (top == labels[:, None, None]).any(-1)


def _by_group(values: np.ndarray, difficulty: np.ndarray) -> dict[str, np.ndarray]:
    """Mean over episodes of ``values`` [E, ...] per difficulty group."""
    masks = {level: difficulty == i for i, level in enumerate(LEVELS)} | {
        "all": np.ones(len(difficulty), bool)}
    return {g: values[m].mean(0) if m.any() else np.full(values.shape[1:], np.nan)
            for g, m in masks.items()}


def standard_error(values: np.ndarray) -> float:
    """Standard error of the mean over seeds: 0 with one value, and exactly 0 when every
    value is the same (a rollout shared by all seeds), not the mean's rounding error."""
    if len(values) < 2 or np.all(values == values[0]):
        return 0.0
    return float(values.std(ddof=1) / np.sqrt(len(values)))


def summarize(runs: Sequence[Records], *, agent: str, recognizer: str, fusion: str,
              passive: bool = False) -> dict[str, Any]:
    """One (recognizer, agent, fusion) row over several seeds' records of the same episodes.

    Accuracies are percent; means over seeds; ``stderr_top1_all`` is the standard error of
    top-1 (all) at t = T over seeds (0 with one seed). A ``passive`` agent's first view is
    its only observation: it is not fused with its repeats, and it has no action shares.
    """
    top1, top3, fused_u, final_hits, final_u = [], [], [], [], []
    for records in runs:
        belief, unc = fused_by_step(records, fusion,
                                    observed=1 if passive else None)
        final_u.append(_by_group(unc[:, -1], records.difficulty))
        hits = _correct(belief, records.labels, 1)
        final_hits.append(hits[:, -1])
        top1.append(_by_group(hits * 100.0, records.difficulty))
        top3.append(_by_group(_correct(belief, records.labels, 3) * 100.0, records.difficulty))
        fused_u.append(unc.mean(0))
    first = runs[0]
    mean = {g: np.mean([r[g] for r in top1], 0) for g in GROUPS}
    mean3 = {g: np.mean([r[g] for r in top3], 0) for g in GROUPS}
    final_all = np.array([r["all"][-1] for r in top1])
    stderr = standard_error(final_all)
    by_category = {}
    for k, name in enumerate(CATEGORIES[:first.belief.shape[-1]]):
        members = first.labels == k
        if members.any():
            by_category[name] = {"count": int(members.sum()), "top1": float(
                np.mean([h[members].mean() for h in final_hits]) * 100)}
    actions = np.concatenate([r.actions for r in runs])
    shares = [[float((actions[:, t] == a).mean()) for a in range(len(ACTIONS))]
              for t in range(actions.shape[1])] if not passive else []
    return {
        "recognizer": recognizer,
        "agent": agent,
        "passive": passive,
        "fusion": fusion,
        "episodes": len(first.labels),
        "seeds": len(runs),
        "top1": {g: float(mean[g][-1]) for g in GROUPS},
        "top3": {g: float(mean3[g][-1]) for g in GROUPS},
        "top1_by_step": {g: mean[g].tolist() for g in GROUPS},
        "top3_by_step": {g: mean3[g].tolist() for g in GROUPS},
        "change": {g: float(mean[g][-1] - mean[g][0]) for g in GROUPS},
        "uncertainty_by_step": {"fused": np.mean(fused_u, 0).tolist(),
                                "per_step": np.mean([r.uncertainty.mean(0) for r in runs],
                                                    0).tolist()},
        "stderr_top1_all": stderr,
        "uncertainty_by_level": {g: float(np.mean([u[g] for u in final_u])) for g in GROUPS},
        "by_category": by_category,
        "distance_by_step": np.mean([r.distance.mean(0) for r in runs], 0).tolist(),
        "visible_by_step": np.mean([r.visible.mean(0) for r in runs], 0).tolist(),
        "action_shares_by_step": shares,
        "action_names": list(ACTIONS),
    }
