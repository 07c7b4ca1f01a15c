import numpy as np
import pytest

from evar.recognition.metrics import auroc, calibration, recognition_metrics, topk_correct


def test_auroc_hand_computed():
    # positives score 0.35 and 0.8; negatives 0.1 and 0.4: 3 of 4 pairs ranked right
    assert auroc(np.array([0.1, 0.4, 0.35, 0.8]), np.array([0, 0, 1, 1])) == pytest.approx(0.75)
    assert auroc(np.array([1.0, 1.0]), np.array([0, 1])) == pytest.approx(0.5)  # a tie
    assert np.isnan(auroc(np.array([0.1, 0.2]), np.array([0, 0])))


def test_ece_hand_computed():
    ece, bins = calibration(np.array([0.9, 0.9, 0.3]), np.array([True, False, False]), bins=10)
    # bin 0.9: accuracy 0.5 vs confidence 0.9 (2 of 3); bin 0.3: 0 vs 0.3 (1 of 3)
    assert ece == pytest.approx(2 / 3 * 0.4 + 1 / 3 * 0.3)
    assert sum(b["count"] for b in bins) == 3


def test_topk_and_grouping():
    scores = np.array([[0.1, 0.7, 0.2], [0.5, 0.1, 0.4], [0.2, 0.3, 0.5]])
    labels = np.array([1, 2, 0])
    assert topk_correct(scores, labels, 1).tolist() == [True, False, False]
    assert topk_correct(scores, labels, 2).tolist() == [True, True, False]
    m = recognition_metrics(scores, np.array([0.1, 0.5, 0.9]), scores, labels,
                            np.array([0, 1, 2]))
    assert m["top1"] == {"easy": 100.0, "moderate": 0.0, "hard": 0.0, "all": pytest.approx(100 / 3)}
    assert m["uncertainty"]["hard"] == pytest.approx(0.9)
    assert m["auroc_uncertainty_error"] == pytest.approx(1.0)  # errors are the uncertain ones


def test_a_vacuous_opinion_is_never_right():
    belief = np.array([[[0.0, 0.0, 0.0], [0.1, 0.5, 0.2]]])  # [E, T, K], vacuous at t = 1
    assert topk_correct(belief, np.array([0]), 1).tolist() == [[False, False]]
    assert topk_correct(belief, np.array([0]), 3).tolist() == [[False, True]]
    assert topk_correct(belief[:, 0], np.array([0])).tolist() == [False]  # one step: [E, K]
    assert topk_correct(belief[:, 1], np.array([1])).tolist() == [True]
    m = recognition_metrics(belief[:, 0], np.array([1.0]), np.full((1, 3), 1 / 3),
                            np.array([0]), np.array([2]))
    assert m["top1"]["all"] == 0.0  # a box-less view counted wrong, not as class 0
