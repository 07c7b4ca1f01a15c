"""Metrics of rollouts, computed from :class:`Records` only (the ``evar eval`` JSON rows):
accuracy by difficulty and step, the calibration and selective prediction of the fused
opinion, and, where targets of open-set categories (label ``UNKNOWN_CLASS``) are among the
episodes, how well uncertainty rejects them (pure numpy functions on confidences,
uncertainties and errors).

On episodes with unknown targets every closed-set measure (accuracy, uncertainty by level
and step, per category, ``selective``) is measured on the known-target episodes only; the
agent's trace (distance, visibility, actions) on all of them."""

from __future__ import annotations

import math
import warnings
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
import torch

from evar.evaluation.rollout import Records
from evar.evidence import RunningFusion, answers
from evar.recognition.metrics import auroc, calibration, topk_correct
from evar.task import ACTIONS, CATEGORIES, LEVELS, UNKNOWN_CLASS

GROUPS = (*LEVELS, "all")

MEASURES = ("top1", "top3", "top1_by_step", "top3_by_step", "change", "uncertainty_by_step",
            "stderr_top1_all", "uncertainty_by_level", "by_category", "distance_by_step",
            "visible_by_step", "action_shares_by_step", "selective")
"""The numeric fields of a results row (JSON ``null`` in them: not measured, e.g. a
difficulty level without episodes)."""

OPTIONAL_MEASURES = ("open_set",)
"""Numeric fields only some rows have: ``open_set`` where unknown targets were evaluated."""

ADDED_ROW_KEYS = ("fusion_params", "selective")
"""Fields :func:`summarize` writes that rows of older evar versions lack (the report accepts
such rows and shows these fields where present)."""

ECE_BINS = 15
SELECTIVE_KEYS = ("ece", "ece_belief", "auroc_u_error", "aurc", "augrc")
"""The ``selective`` measures of a row, each at t = T and ``*_by_step``."""

OPEN_SET_TPR = 0.95
"""The share of unknown targets rejected at the threshold where ``fpr95`` is measured."""
RISK_COVERAGE_POINTS = 21
"""Coverages at which the open-set risk-coverage curve of a row is kept."""

ROW_KEYS = ("recognizer", "agent", "passive", "fusion", "fusion_params", "episodes", "seeds",
            *MEASURES, "action_names")
"""The fields every row :func:`summarize` writes has."""

REQUIRED_ROW_KEYS = tuple(key for key in ROW_KEYS if key not in ADDED_ROW_KEYS)
"""The fields a results row needs to be reported: :data:`ROW_KEYS` less
:data:`ADDED_ROW_KEYS` (rows of older evar versions lack those)."""


def fused_by_step(records: Records, rule: str, *, observed: int | None = None,
                  params: Mapping[str, float] | None = None) -> tuple[np.ndarray, np.ndarray]:
    """The opinion fused over steps 1..t for every t: beliefs [E, T, K], uncertainty [E, T].

    Only the first ``observed`` steps are fused (default all); the opinion is then held, so a
    single view repeated over T steps is not fused with itself. ``params``: the rule's.
    """
    fusion = RunningFusion(rule, params)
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


def _finite(name: str, *arrays: np.ndarray) -> None:
    if not all(np.isfinite(a).all() for a in arrays):
        raise ValueError(f"{name}: inputs hold NaN or infinite values (NaN evidence?)")


def expected_calibration_error(confidence: np.ndarray, correct: np.ndarray,
                               bins: int = ECE_BINS) -> float:
    """Standard ECE: ``sum_b n_b / N * |accuracy_b - mean confidence_b|`` over ``bins``
    equal-width bins of [0, 1] (``[i/bins, (i+1)/bins)``, the last one closed). NaN for no
    samples.

    Raises:
        ValueError: for NaN or infinite confidences.
    """
    _finite("ECE", confidence)
    if len(confidence) == 0:
        return float("nan")
    return calibration(confidence, np.asarray(correct, bool), bins)[0]


def detection_auroc(score: np.ndarray, positives: np.ndarray) -> float:
    """AUROC of ``score`` for detecting ``positives``: the chance that a random positive
    scores higher than a random negative, ties counting half. NaN without both."""
    _finite("AUROC", score)
    return auroc(score, np.asarray(positives, bool))


def auroc_uncertainty_error(uncertainty: np.ndarray, errors: np.ndarray) -> float:
    """AUROC of ``uncertainty`` for detecting ``errors`` (:func:`detection_auroc`): the chance
    that a random error is more uncertain than a random correct answer."""
    return detection_auroc(uncertainty, errors)


def fpr_at_tpr(score: np.ndarray, positives: np.ndarray, tpr: float = OPEN_SET_TPR) -> float:
    """The false positive rate when rejecting every sample with ``score >= tau``, where
    ``tau`` is the highest threshold that rejects at least ``tpr`` of the positives: the
    ``ceil(tpr P)``-th highest positive score (P positives). Samples tied at ``tau`` are all
    rejected, so the FPR counts every negative scoring ``>= tau``. NaN without both.

    Raises:
        ValueError: for NaN or infinite scores, or ``tpr`` outside (0, 1].
    """
    _finite("FPR@TPR", score)
    if not 0 < tpr <= 1:
        raise ValueError(f"FPR@TPR: tpr must be in (0, 1], got {tpr}")
    positives = np.asarray(positives, bool)
    pos, neg = score[positives], score[~positives]
    if len(pos) == 0 or len(neg) == 0:
        return float("nan")
    needed = math.ceil(round(tpr * len(pos), 9))  # 0.55 * 100 is 55.00000000000001: 55
    threshold = np.sort(pos)[::-1][needed - 1]
    return float((neg >= threshold).mean())


def entropy(probability: np.ndarray) -> np.ndarray:
    """Shannon entropy (nats) over the last axis, ``0 log 0 = 0``."""
    _finite("entropy", probability)
    positive = probability > 0
    return -np.where(positive, probability * np.log(np.where(positive, probability, 1)),
                     0.0).sum(-1)


def expected_errors_accepted(uncertainty: np.ndarray, errors: np.ndarray) -> np.ndarray:
    """``f[k]``, k = 0..N: the errors among the k least uncertain samples, in expectation over
    the order of tied samples (within a tie group, errors are accepted pro rata)."""
    _finite("risk-coverage", uncertainty)
    errors = np.asarray(errors, float)
    values, group, counts = np.unique(uncertainty, return_inverse=True, return_counts=True)
    group_errors = np.bincount(group.ravel(), weights=errors, minlength=len(values))
    ends, errors_to = np.cumsum(counts), np.cumsum(group_errors)
    k = np.arange(1, len(errors) + 1)
    g = np.searchsorted(ends, k, side="left")
    before = ends[g] - counts[g]
    accepted = errors_to[g] - group_errors[g] + (k - before) * group_errors[g] / counts[g]
    return np.concatenate([[0.0], accepted])


def aurc(uncertainty: np.ndarray, errors: np.ndarray) -> float:
    """Area under the risk-coverage curve, rejecting the most uncertain first:
    ``1/N sum_k f[k] / k`` (the selective risk of the k least uncertain, k = 1..N; ties in
    expectation, :func:`expected_errors_accepted`). NaN for no samples."""
    if len(uncertainty) == 0:
        return float("nan")
    accepted = expected_errors_accepted(uncertainty, errors)
    return float(np.mean(accepted[1:] / np.arange(1, len(accepted))))


def risk_coverage_curve(uncertainty: np.ndarray, errors: np.ndarray,
                        points: int = RISK_COVERAGE_POINTS) -> tuple[np.ndarray, np.ndarray]:
    """The risk-coverage curve rejecting the most uncertain first, at up to ``points``
    coverages: ``k / N`` for ``k = round(c N)`` (at least 1) with ``c`` evenly spaced in
    [0, 1], and the selective risk ``f[k] / k`` there (ties in expectation,
    :func:`expected_errors_accepted`). Empty for no samples."""
    count = len(uncertainty)
    if count == 0:
        return np.zeros(0), np.zeros(0)
    accepted = expected_errors_accepted(uncertainty, errors)
    k = np.unique(np.clip(np.rint(np.linspace(0, 1, points) * count), 1, count).astype(int))
    return k / count, accepted[k] / k


def augrc(uncertainty: np.ndarray, errors: np.ndarray) -> float:
    """Area under the generalized risk-coverage curve (Traub et al., NeurIPS 2024): the
    generalized risk ``f[k] / N`` (accepted and wrong, as a fraction of all samples)
    integrated over coverage ``k / N``, linear between the points. Equals
    ``(1 - AUROC) acc (1 - acc) + (1 - acc)^2 / 2``. NaN for no samples."""
    count = len(uncertainty)
    if count == 0:
        return float("nan")
    accepted = expected_errors_accepted(uncertainty, errors)
    return float((accepted[1:] + accepted[:-1]).sum() / (2 * count * count))


def projected_probability(belief: np.ndarray, uncertainty: np.ndarray) -> np.ndarray:
    """The projected probability ``b + u / K`` of opinions: beliefs [..., K], uncertainty
    [...] (a softmax's own probability, u = 0)."""
    return belief + uncertainty[..., None] / belief.shape[-1]


def _rejection_score(belief: np.ndarray, uncertainty: np.ndarray, has_uncertainty: bool
                     ) -> np.ndarray:
    """What ranks opinions for rejection: the fused u, or (softmax) 1 - the top probability."""
    if has_uncertainty:
        return uncertainty
    return 1 - projected_probability(belief, uncertainty).max(-1)


def selective_metrics(belief: np.ndarray, uncertainty: np.ndarray, labels: np.ndarray, *,
                      has_uncertainty: bool = True) -> dict[str, Any]:
    """Calibration and selective prediction of fused opinions, at the last step and by step.

    The answer is the top belief; ``ece`` is the ECE of its projected probability
    ``b + u / K``, ``ece_belief`` of its belief; ``auroc_u_error``, ``aurc`` and ``augrc``
    rank by the fused u, or (``has_uncertainty=False``, softmax) by 1 - the top probability.

    Args:
        belief: [E, T, K], uncertainty: [E, T] fused opinions; labels: [E], known classes.

    Raises:
        ValueError: for NaN or infinite opinions, or unknown targets among the labels.
    """
    _finite("selective metrics", belief, uncertainty)
    if (labels == UNKNOWN_CLASS).any():
        raise ValueError("selective metrics: labels hold unknown targets (-1); measure the "
                         "known-target episodes")
    probability = projected_probability(belief, uncertainty)
    errors = answers(belief) != labels[:, None]  # as top-1
    confidence = probability.max(-1)
    score = _rejection_score(belief, uncertainty, has_uncertainty)
    by_step: dict[str, list[float]] = {key: [] for key in SELECTIVE_KEYS}
    for t in range(belief.shape[1]):
        by_step["ece"].append(expected_calibration_error(confidence[:, t], ~errors[:, t]))
        by_step["ece_belief"].append(expected_calibration_error(belief[:, t].max(-1),
                                                                ~errors[:, t]))
        by_step["auroc_u_error"].append(auroc_uncertainty_error(score[:, t], errors[:, t]))
        by_step["aurc"].append(aurc(score[:, t], errors[:, t]))
        by_step["augrc"].append(augrc(score[:, t], errors[:, t]))
    return ({key: values[-1] for key, values in by_step.items()}
            | {f"{key}_by_step": values for key, values in by_step.items()})


def open_set_metrics(belief: np.ndarray, uncertainty: np.ndarray, labels: np.ndarray, *,
                     has_uncertainty: bool = True) -> dict[str, Any]:
    """How well the fused opinion rejects unknown targets (label ``UNKNOWN_CLASS``, the
    positives), ranked by the fused u, or (``has_uncertainty=False``, softmax) by 1 - the top
    probability.

    Returns ``auroc`` (at t = T), ``auroc_by_step``, ``auroc_single_view`` (t = 1),
    ``auroc_entropy`` (ranked by the entropy of the projected probability ``b + u / K``, a
    softmax's own probability), ``fpr95`` (:func:`fpr_at_tpr` of the known targets at 95 %
    of the unknown ones rejected), ``known_top1`` (percent, known targets), and the open-set
    ``risk_coverage`` curve (``coverage``, ``risk``: accepting the least uncertain share of
    all episodes, the share of accepted that are unknown or misclassified) with its area
    ``aurc_open`` (:func:`aurc`). NaN where undefined (e.g. AUROC without unknown targets).

    Args:
        belief: [E, T, K], uncertainty: [E, T] fused opinions; labels: [E].

    Raises:
        ValueError: for NaN or infinite opinions.
    """
    _finite("open-set metrics", belief, uncertainty)
    unknown = labels == UNKNOWN_CLASS
    known = ~unknown
    score = _rejection_score(belief, uncertainty, has_uncertainty)
    spread = entropy(projected_probability(belief, uncertainty))
    answer = answers(belief[:, -1])  # as top-1
    errors = unknown | (answer != labels)
    by_step = [detection_auroc(score[:, t], unknown) for t in range(belief.shape[1])]
    coverage, risk = risk_coverage_curve(score[:, -1], errors)
    return {
        "known_top1": float((answer[known] == labels[known]).mean() * 100) if known.any()
        else float("nan"),
        "auroc": by_step[-1],
        "auroc_entropy": detection_auroc(spread[:, -1], unknown),
        "fpr95": fpr_at_tpr(score[:, -1], unknown),
        # the OOD literature's FPR@95TPR, known targets positive: unknowns accepted
        "fpr95_known_positive": fpr_at_tpr(-score[:, -1], known),
        "auroc_single_view": by_step[0],
        "auroc_by_step": by_step,
        "risk_coverage": {"coverage": coverage.tolist(), "risk": risk.tolist()},
        "aurc_open": aurc(score[:, -1], errors),
    }


def _mean_over_seeds(values: Sequence[Any]) -> Any:
    """The mean of per-seed measures, key by key (numbers and lists of them element-wise)."""
    if isinstance(values[0], dict):
        return {key: _mean_over_seeds([v[key] for v in values]) for key in values[0]}
    return _nanmean(values).tolist()


def _nanmean(values: Sequence[Any]) -> np.ndarray:
    """The mean over seeds (axis 0) of the seeds where a measure is defined (e.g. AUROC u ->
    error at a step where one seed made no error), NaN where none is."""
    with warnings.catch_warnings():  # "mean of empty slice" where no seed defines it
        warnings.simplefilter("ignore", RuntimeWarning)
        return np.nanmean(np.asarray(values, np.float64), axis=0)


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
              passive: bool = False, fusion_params: Mapping[str, float] | None = None,
              has_uncertainty: bool = True) -> dict[str, Any]:
    """One (recognizer, agent, fusion) row over several seeds' records of the same episodes.

    Accuracies are percent; means over seeds; ``stderr_top1_all`` is the standard error of
    top-1 (all) at t = T over seeds (0 with one seed). A ``passive`` agent's first view is
    its only observation: it is not fused with its repeats, and it has no action shares.
    ``selective`` holds :func:`selective_metrics` (means over seeds); ``has_uncertainty`` is
    False for a softmax recognizer. ``fusion_params`` are the rule's parameters. Where some
    targets are unknown (label ``UNKNOWN_CLASS``), the closed-set measures are those of the
    known-target episodes and ``open_set`` holds :func:`open_set_metrics` (means over seeds)
    with ``known_episodes`` and ``unknown_episodes``; otherwise the row has no ``open_set``.
    """
    top1, top3, fused_u, final_hits, final_u, selective, open_set = [], [], [], [], [], [], []
    first = runs[0]
    known = first.labels != UNKNOWN_CLASS  # the same episodes in every seed's records
    labels, difficulty = first.labels[known], first.difficulty[known]
    for records in runs:
        belief, unc = fused_by_step(records, fusion, observed=1 if passive else None,
                                    params=fusion_params)
        if not known.all():
            open_set.append(open_set_metrics(belief, unc, records.labels,
                                             has_uncertainty=has_uncertainty))
        belief, unc = belief[known], unc[known]
        selective.append(selective_metrics(belief, unc, labels,
                                           has_uncertainty=has_uncertainty))
        final_u.append(_by_group(unc[:, -1], difficulty))
        hits = topk_correct(belief, labels, 1)
        final_hits.append(hits[:, -1])
        top1.append(_by_group(hits * 100.0, difficulty))
        top3.append(_by_group(topk_correct(belief, labels, 3) * 100.0, difficulty))
        fused_u.append(_by_group(unc, difficulty)["all"])  # NaN without known targets
    mean = {g: np.mean([r[g] for r in top1], 0) for g in GROUPS}
    mean3 = {g: np.mean([r[g] for r in top3], 0) for g in GROUPS}
    final_all = np.array([r["all"][-1] for r in top1])
    stderr = standard_error(final_all)
    by_category = {}
    for k, name in enumerate(CATEGORIES[:first.belief.shape[-1]]):
        members = labels == k
        if members.any():
            by_category[name] = {"count": int(members.sum()), "top1": float(
                np.mean([h[members].mean() for h in final_hits]) * 100)}
    actions = np.concatenate([r.actions for r in runs])
    shares = [[float((actions[:, t] == a).mean()) for a in range(len(ACTIONS))]
              for t in range(actions.shape[1])] if not passive else []
    row = {
        "recognizer": recognizer,
        "agent": agent,
        "passive": passive,
        "fusion": fusion,
        "fusion_params": dict(fusion_params or {}),
        "episodes": len(first.labels),
        "seeds": len(runs),
        "top1": {g: float(mean[g][-1]) for g in GROUPS},
        "top3": {g: float(mean3[g][-1]) for g in GROUPS},
        "top1_by_step": {g: mean[g].tolist() for g in GROUPS},
        "top3_by_step": {g: mean3[g].tolist() for g in GROUPS},
        "change": {g: float(mean[g][-1] - mean[g][0]) for g in GROUPS},
        "uncertainty_by_step": {"fused": np.mean(fused_u, 0).tolist(),
                                "per_step": np.mean([_by_group(r.uncertainty[known],
                                                               difficulty)["all"]
                                                     for r in runs], 0).tolist()},
        "stderr_top1_all": stderr,
        "uncertainty_by_level": {g: float(np.mean([u[g] for u in final_u])) for g in GROUPS},
        "by_category": by_category,
        "distance_by_step": np.mean([r.distance.mean(0) for r in runs], 0).tolist(),
        "visible_by_step": np.mean([r.visible.mean(0) for r in runs], 0).tolist(),
        "action_shares_by_step": shares,
        "action_names": list(ACTIONS),
        "selective": {key: _nanmean([s[key] for s in selective]).tolist()
                      for key in selective[0]},
    }
    if open_set:
        row["open_set"] = {"known_episodes": int(known.sum()),
                           "unknown_episodes": int((~known).sum())} | _mean_over_seeds(open_set)
    return row
