"""Calibration and selective prediction of fused opinions, against hand-computed values."""

import json

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from evar.errors import DataFileError
from evar.evaluation.metrics import (
    SELECTIVE_KEYS,
    augrc,
    aurc,
    auroc_uncertainty_error,
    expected_calibration_error,
    expected_errors_accepted,
    selective_metrics,
    summarize,
)
from evar.evaluation.rollout import Records
from evar.fileio import strict_json
from tests.evaluation.test_metrics import T, _records


def test_ece_hand_computed():
    # bins of width 1/15: 0.9, 0.9 share one (accuracy 1/2), 0.3 and 0.5 are alone:
    # 2/4 |0.5 - 0.9| + 1/4 |0 - 0.3| + 1/4 |1 - 0.5| = 0.2 + 0.075 + 0.125
    confidence = np.array([0.9, 0.9, 0.3, 0.5])
    assert expected_calibration_error(confidence, np.array([1, 0, 0, 1])) == pytest.approx(0.4)
    assert expected_calibration_error(np.array([1.0, 0.0]), np.array([1, 0])) == 0.0
    assert np.isnan(expected_calibration_error(np.zeros(0), np.zeros(0, bool)))


def test_risk_coverage_hand_computed_with_ties():
    # by u: 0.1 (right), then a tie at 0.2 (one wrong, one right), then 0.5 (wrong);
    # errors accepted for k = 0..4: 0, 0, 1/2 (half the tie in expectation), 1, 2
    u, errors = np.array([0.2, 0.1, 0.5, 0.2]), np.array([1, 0, 1, 0])
    np.testing.assert_allclose(expected_errors_accepted(u, errors), [0, 0, 0.5, 1, 2])
    # AURC = 1/4 (0/1 + 0.5/2 + 1/3 + 2/4)
    assert aurc(u, errors) == pytest.approx((0.25 + 1 / 3 + 0.5) / 4)
    # AUGRC: trapezoids of f/N over steps of 1/N: (0 + 0.5 + 1.5 + 3) / (2 * 16)
    assert augrc(u, errors) == pytest.approx(5 / 32)
    # errors' u (0.2, 0.5) against right answers' (0.1, 0.2): 1 + 1/2 + 1 + 1 over 4 pairs
    assert auroc_uncertainty_error(u, errors) == pytest.approx(0.875)


def test_risk_coverage_extremes():
    u = np.array([0.1, 0.9])
    assert aurc(u, np.array([0, 1])) == pytest.approx(0.25)  # risks 0, 1/2
    assert aurc(u, np.array([1, 0])) == pytest.approx(0.75)  # risks 1, 1/2
    assert aurc(np.array([0.5, 0.5]), np.array([0, 1])) == pytest.approx(0.5)
    assert augrc(u, np.array([0, 1])) == pytest.approx(0.125)
    assert augrc(np.array([0.5, 0.5]), np.array([0, 1])) == pytest.approx(0.25)
    assert aurc(u, np.zeros(2)) == 0.0 and augrc(u, np.zeros(2)) == 0.0
    assert np.isnan(auroc_uncertainty_error(u, np.zeros(2)))
    assert np.isnan(aurc(np.zeros(0), np.zeros(0))) and np.isnan(augrc(np.zeros(0), np.zeros(0)))


@given(st.lists(st.tuples(st.sampled_from([0.0, 0.1, 0.25, 0.5, 0.9]), st.booleans()),
                min_size=2, max_size=30))
@settings(max_examples=60)
def test_augrc_equals_traub_closed_form(samples):
    u = np.array([s[0] for s in samples])
    errors = np.array([s[1] for s in samples])
    accuracy = 1 - errors.mean()
    if errors.all() or not errors.any():
        closed = 0.5 * (1 - accuracy) ** 2
    else:
        closed = ((1 - auroc_uncertainty_error(u, errors)) * accuracy * (1 - accuracy)
                  + 0.5 * (1 - accuracy) ** 2)
    assert augrc(u, errors) == pytest.approx(closed, abs=1e-12)


def test_nan_is_one_clear_error():
    for function in (aurc, augrc, auroc_uncertainty_error):
        with pytest.raises(ValueError, match="NaN or infinite"):
            function(np.array([0.1, np.nan]), np.array([0, 1]))
    with pytest.raises(ValueError, match="NaN or infinite"):
        expected_calibration_error(np.array([np.nan]), np.array([1]))
    belief = np.full((1, 2, 3), 0.2)
    belief[0, 1, 0] = np.nan
    with pytest.raises(ValueError, match="selective metrics: inputs hold NaN"):
        selective_metrics(belief, np.full((1, 2), 0.4), np.array([0]))


def test_records_with_nan_opinions_are_refused(tmp_path):
    records = _records()
    records.belief[0, 3, 0] = np.nan
    records.save(tmp_path / "nan.npz")
    with pytest.raises(DataFileError, match=r"nan\.npz: holds NaN or infinite opinions"):
        Records.load(tmp_path / "nan.npz")


def test_selective_metrics_hand_computed_and_softmax_scores():
    # two episodes, K = 2, T = 1: episode 0 right (b 0.6, u 0.2), episode 1 wrong (b 0.3 on
    # class 0 vs label 1, u 0.5); projected top probabilities 0.7 and 0.55
    belief = np.array([[[0.6, 0.2]], [[0.3, 0.2]]])
    unc = np.array([[0.2], [0.5]])
    out = selective_metrics(belief, unc, np.array([0, 1]))
    assert out["ece"] == pytest.approx(0.5 * 0.3 + 0.5 * 0.55)
    assert out["ece_belief"] == pytest.approx(0.5 * 0.4 + 0.5 * 0.3)
    assert out["auroc_u_error"] == 1.0 and out["aurc"] == pytest.approx(0.25)
    assert out["augrc"] == pytest.approx(0.125) and out["ece_by_step"] == [out["ece"]]
    # softmax: u = 0 and 1 - max probability ranks instead: 0.4 (right) vs 0.45 (wrong)
    soft = np.array([[[0.6, 0.4]], [[0.45, 0.55]]])
    out = selective_metrics(soft, np.zeros((2, 1)), np.array([0, 0]), has_uncertainty=False)
    assert out["auroc_u_error"] == 1.0 and out["aurc"] == pytest.approx(0.25)
    tied = selective_metrics(soft, np.zeros((2, 1)), np.array([0, 0]))  # u = 0 for both: a tie
    assert tied["auroc_u_error"] == 0.5 and tied["aurc"] == pytest.approx(0.5)


def test_rows_carry_selective_by_step_and_write_strict_json():
    row = summarize([_records(), _records()], agent="fixation", recognizer="evidential",
                    fusion="ds")
    selective = row["selective"]
    assert set(selective) == {*SELECTIVE_KEYS, *(f"{k}_by_step" for k in SELECTIVE_KEYS)}
    assert all(len(selective[f"{k}_by_step"]) == T for k in SELECTIVE_KEYS)
    # t = 1: episode 0 wrong (top belief 0.2, u 0.8), episode 1 right (0.6, u 0.4), K = 27
    assert selective["ece_by_step"][0] == pytest.approx(0.3 + 0.2 / 27)
    assert selective["auroc_u_error_by_step"][0] == 1.0
    # t = 10: both right: no errors to detect (null in JSON), zero risk
    assert np.isnan(selective["auroc_u_error"]) and selective["aurc"] == 0.0
    text = json.dumps(strict_json(row), allow_nan=False)
    assert json.loads(text)["selective"]["auroc_u_error"] is None
    assert row["fusion_params"] == {}
    discounted = summarize([_records()], agent="fixation", recognizer="evidential",
                           fusion="ds_discount", fusion_params={"w": 0.5})
    assert discounted["fusion_params"] == {"w": 0.5}
    assert (discounted["uncertainty_by_step"]["fused"][-1]
            > row["uncertainty_by_step"]["fused"][-1])
