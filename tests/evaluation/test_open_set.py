"""Open-set measures (rejecting targets of categories outside the task), hand-computed."""

import json
import warnings
from dataclasses import replace

import numpy as np
import pytest

from evar.evaluation.calibration import fused_ece
from evar.evaluation.metrics import (
    detection_auroc,
    entropy,
    fpr_at_tpr,
    fused_by_step,
    open_set_metrics,
    risk_coverage_curve,
    selective_metrics,
    summarize,
)
from evar.evaluation.rollout import Records
from evar.evaluation.tables import open_set_table, report_markdown, table1
from evar.fileio import strict_json
from evar.task import UNKNOWN_CLASS
from tests.evaluation.test_metrics import T, _records
from tests.evaluation.test_tables import _row

CLOSED_KEYS = ("top1", "top3", "top1_by_step", "top3_by_step", "change", "stderr_top1_all",
               "uncertainty_by_step", "uncertainty_by_level", "by_category", "selective")


def test_auroc_counts_ties_half():
    # unknown 0.5 beats known 0.2 and ties known 0.5; unknown 0.9 beats both: 3.5 of 4 pairs
    score, unknown = np.array([0.2, 0.5, 0.5, 0.9]), np.array([0, 1, 0, 1])
    assert detection_auroc(score, unknown) == pytest.approx(0.875)
    assert np.isnan(detection_auroc(score, np.zeros(4)))


def test_fpr_at_tpr_rejects_ties_at_the_threshold_together():
    score = np.array([0.9, 0.8, 0.6, 0.4, 0.1, 0.5, 0.6, 0.7, 0.95])
    unknown = np.array([1, 1, 1, 1, 0, 0, 0, 0, 0])
    # 95 % of 4 unknown: all 4, threshold 0.4: known 0.5, 0.6, 0.7, 0.95 rejected
    assert fpr_at_tpr(score, unknown) == pytest.approx(0.8)
    # 75 %: 3, threshold 0.6: the known 0.6 tied with it is rejected too (0.6, 0.7, 0.95)
    assert fpr_at_tpr(score, unknown, 0.75) == pytest.approx(0.6)
    assert fpr_at_tpr(score, unknown, 0.5) == pytest.approx(0.2)  # threshold 0.8
    # 95 % of 20 unknown is 19: the one unknown at 0 need not be rejected
    twenty = np.r_[np.ones(19), 0.0, np.full(4, 0.5)]
    assert fpr_at_tpr(twenty, np.r_[np.ones(20), np.zeros(4)]) == 0.0
    # 55 % of 100 is 55 (not the 56 that 0.55 * 100 = 55.00000000000001 rounds up to)
    hundred = np.r_[np.ones(55), np.zeros(45), np.full(2, 0.5)]
    assert fpr_at_tpr(hundred, np.r_[np.ones(100), np.zeros(2)], 0.55) == 0.0
    assert np.isnan(fpr_at_tpr(score, np.zeros(9))) and np.isnan(fpr_at_tpr(score, np.ones(9)))
    with pytest.raises(ValueError, match=r"tpr must be in \(0, 1\]"):
        fpr_at_tpr(score, unknown, 0.0)
    with pytest.raises(ValueError, match="NaN or infinite"):
        fpr_at_tpr(np.array([np.nan, 0.1]), np.array([1, 0]))


def test_entropy_and_risk_coverage_curve():
    np.testing.assert_allclose(entropy(np.array([[0.5, 0.5, 0.0], [1.0, 0.0, 0.0]])),
                               [np.log(2), 0.0])
    # by u: 0.1 right, a tie at 0.2 (one wrong), 0.5 wrong: errors accepted 0, 0, 1/2, 1, 2
    u, errors = np.array([0.2, 0.1, 0.5, 0.2]), np.array([1, 0, 1, 0])
    coverage, risk = risk_coverage_curve(u, errors, points=5)  # k = 0 (taken as 1), 1, ..., 4
    np.testing.assert_allclose(coverage, [0.25, 0.5, 0.75, 1.0])
    np.testing.assert_allclose(risk, [0.0, 0.25, 1 / 3, 0.5])
    coverage, risk = risk_coverage_curve(u, errors, points=3)
    np.testing.assert_allclose(coverage, [0.25, 0.5, 1.0])
    np.testing.assert_allclose(risk, [0.0, 0.25, 0.5])
    assert [len(a) for a in risk_coverage_curve(np.zeros(0), np.zeros(0))] == [0, 0]


def _opinions():
    """Four episodes, T = 2, K = 3, labels 0, 1 and two unknown targets (fused opinions)."""
    labels = np.array([0, 1, UNKNOWN_CLASS, UNKNOWN_CLASS])
    u = np.array([[0.5, 0.2], [0.6, 0.3], [0.4, 0.7], [0.9, 0.3]])
    belief = np.repeat(((1 - u) / 3)[..., None], 3, axis=-1)  # t = 1: vacuous-ish, uniform
    belief[:, 1] = [[0.6, 0.1, 0.1],   # right
                    [0.5, 0.2, 0.0],   # wrong (label 1)
                    [0.1, 0.1, 0.1],
                    [0.5, 0.1, 0.1]]
    return belief, u, labels


def test_open_set_metrics_hand_computed():
    belief, u, labels = _opinions()
    out = open_set_metrics(belief, u, labels)
    # t = 2: unknown u 0.7, 0.3 against known 0.2, 0.3: 1 + 1 + 1 + 1/2 of 4 pairs
    assert out["auroc"] == pytest.approx(0.875)
    # t = 1: unknown 0.4, 0.9 against known 0.5, 0.6: 0 + 2 of 4 pairs
    assert out["auroc_single_view"] == 0.5 and out["auroc_by_step"] == [0.5, 0.875]
    # entropies of b + u/3: 0.868 and 0.898 (known) below 1.099 and 0.950 (unknown)
    assert out["auroc_entropy"] == 1.0
    # both unknown rejected: threshold 0.3 rejects the known episode tied at 0.3 too
    assert out["fpr95"] == 0.5 and out["known_top1"] == 50.0
    # knowns positive: accepting both known (u <= 0.3) accepts the unknown at 0.3 too
    assert out["fpr95_known_positive"] == 0.5
    # accepted by u: 0.2 (right), the tie at 0.3 (wrong, unknown), 0.7 (unknown)
    assert out["risk_coverage"] == {"coverage": [0.25, 0.5, 0.75, 1.0],
                                    "risk": pytest.approx([0.0, 0.5, 2 / 3, 0.75])}
    assert out["aurc_open"] == pytest.approx((0 + 1 / 2 + 2 / 3 + 3 / 4) / 4)


def test_open_set_metrics_of_a_softmax_rank_by_its_top_probability():
    probability = np.array([[[0.8, 0.1, 0.1]], [[0.6, 0.3, 0.1]], [[0.4, 0.3, 0.3]],
                            [[0.7, 0.2, 0.1]]])
    labels = np.array([0, 1, UNKNOWN_CLASS, UNKNOWN_CLASS])
    out = open_set_metrics(probability, np.zeros((4, 1)), labels, has_uncertainty=False)
    # 1 - max: known 0.2, 0.4; unknown 0.6, 0.3: 2 + 1 of 4 pairs; threshold 0.3 rejects 0.4
    assert out["auroc"] == pytest.approx(0.75) and out["fpr95"] == 0.5
    assert out["auroc_entropy"] == 0.75  # entropies 0.64, 0.90 (known); 1.09, 0.80
    assert out["auroc_single_view"] == out["auroc"]  # T = 1
    tied = open_set_metrics(probability, np.zeros((4, 1)), labels)  # u = 0 for every one
    assert tied["auroc"] == 0.5 and tied["fpr95"] == 1.0
    assert out["fpr95_known_positive"] == 0.5  # accepting 0.2, 0.4 accepts 0.3 (unknown)
    assert tied["fpr95_known_positive"] == 1.0
    with pytest.raises(ValueError, match="open-set metrics: inputs hold NaN"):
        open_set_metrics(probability * np.nan, np.zeros((4, 1)), labels)


def _unknown_copy(records: Records) -> Records:
    """The same episodes as unknown targets (ids e2, e3), with half the evidence."""
    return replace(records, episode_ids=np.array(["e2", "e3"]), belief=records.belief * 0.5,
                   uncertainty=0.5 + 0.5 * records.uncertainty,
                   labels=np.full(2, UNKNOWN_CLASS))


def test_summarize_measures_known_targets_and_adds_open_set():
    known = [_records(), _records(first_step_right=True)]
    mixed = [Records.concatenate([r, _unknown_copy(r)]) for r in known]
    closed = summarize(known, agent="fixation", recognizer="evidential", fusion="ds")
    row = summarize(mixed, agent="fixation", recognizer="evidential", fusion="ds")
    assert "open_set" not in closed
    for key in CLOSED_KEYS:  # exactly the numbers of the known-target episodes alone
        assert json.dumps(row[key]) == json.dumps(closed[key]), key
    assert row["episodes"] == 4 and row["by_category"] == closed["by_category"]
    open_set = row["open_set"]
    assert open_set["known_episodes"] == 2 and open_set["unknown_episodes"] == 2
    assert open_set["known_top1"] == closed["top1"]["all"] == 100.0
    per_seed = []
    for records in mixed:  # means over seeds of open_set_metrics on the fused opinions
        belief, unc = fused_by_step(records, "ds")
        per_seed.append(open_set_metrics(belief, unc, records.labels))
    assert open_set["auroc"] == pytest.approx(np.mean([s["auroc"] for s in per_seed]))
    assert open_set["auroc_by_step"] == pytest.approx(
        np.mean([s["auroc_by_step"] for s in per_seed], 0))
    assert open_set["risk_coverage"]["risk"] == pytest.approx(
        np.mean([s["risk_coverage"]["risk"] for s in per_seed], 0))
    assert len(open_set["auroc_by_step"]) == T and open_set["auroc_single_view"] == \
        open_set["auroc_by_step"][0]
    u = fused_by_step(mixed[0], "ds")[1][:, -1]
    assert u[2:].min() > u[:2].max() and open_set["auroc"] == 1.0  # unknown: more uncertain
    assert open_set["fpr95"] == 0.0
    passive = summarize(mixed, agent="single-view", recognizer="evidential", fusion="ds",
                        passive=True)
    assert passive["open_set"]["auroc_by_step"] == [passive["open_set"]["auroc"]] * T


def test_only_unknown_targets_give_null_closed_set_measures():
    records = _unknown_copy(_records())
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no mean of an empty slice
        row = summarize([records], agent="fixation", recognizer="evidential", fusion="ds")
    text = json.loads(json.dumps(strict_json(row), allow_nan=False))
    assert text["top1"]["all"] is None and text["by_category"] == {}
    assert text["uncertainty_by_step"]["fused"] == [None] * T
    assert text["open_set"]["auroc"] is None and text["open_set"]["fpr95"] is None
    assert text["open_set"]["known_top1"] is None
    assert text["open_set"]["aurc_open"] == 1.0  # every accepted target is unknown


def test_selective_metrics_refuse_unknown_labels_and_calibration_skips_them():
    belief, u, labels = _opinions()
    with pytest.raises(ValueError, match=r"labels hold unknown targets \(-1\)"):
        selective_metrics(belief, u, labels)
    records = _records()
    mixed = Records.concatenate([records, _unknown_copy(records)])
    assert fused_ece(mixed, "ds_discount", {"w": 0.5}) == fused_ece(records, "ds_discount",
                                                               {"w": 0.5})


def test_open_set_table_and_report_section():
    measures = {"known_episodes": 10, "unknown_episodes": 10, "known_top1": 62.5,
                "auroc": 0.8125, "auroc_entropy": 0.75, "fpr95": 0.4,
                "auroc_single_view": float("nan")}
    rows = [_row("evidential", "fixation") | {"open_set": measures},
            _row("softmax", "fixation") | {"fusion": "vote", "open_set": measures},
            _row("evidential", "random")]  # a row without open-set measures
    text = open_set_table(rows, "evidential")
    assert "| fixation | ds | 62.5 | 0.812 | 0.750 | 0.400 | - |" in text
    assert text.count("\n") == 2 and "random" not in text
    assert "| fixation | vote | 62.5 |" in open_set_table(rows, "softmax")
    markdown = report_markdown(rows)
    assert "## Open set" in markdown and "### Ours" in markdown and "### Softmax" in markdown
    assert "(ours, 10 known-target of 10 episodes, 5 seeds)" in table1(rows)
    assert "(ours, 10 episodes, 5 seeds)" in table1(rows)
    assert "## Open set" not in report_markdown(rows[2:])
