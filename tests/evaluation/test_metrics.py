import numpy as np
import pytest

from evar.evaluation.metrics import fused_by_step, standard_error, summarize
from evar.evaluation.rollout import Records

T, K = 10, 27


def _records(first_step_right: bool = False) -> Records:
    """Episode 0 (easy, label 0): step 1 weakly says class 1, steps 2-10 strongly class 0.
    Episode 1 (hard, label 2): every step says class 2."""
    belief = np.zeros((2, T, K), np.float32)
    unc = np.zeros((2, T), np.float32)
    belief[0, 0, 0 if first_step_right else 1], unc[0, 0] = 0.2, 0.8
    belief[0, 1:, 0], unc[0, 1:] = 0.7, 0.3
    belief[1, :, 2], unc[1, :] = 0.6, 0.4
    return Records(episode_ids=np.array(["e0", "e1"]), belief=belief, uncertainty=unc,
                   visible=np.ones((2, T), bool),
                   pixels=np.full((2, T), 500, np.int32),
                   distance=np.tile(np.linspace(4.0, 3.1, T, dtype=np.float32), (2, 1)),
                   actions=np.zeros((2, T - 1), np.int8), labels=np.array([0, 2]),
                   difficulty=np.array([0, 2]))


@pytest.mark.parametrize("rule", ["ds", "last", "average", "max", "vote"])
def test_by_step_accuracy_and_change(rule):
    row = summarize([_records()], agent="fixation", recognizer="evidential", fusion=rule)
    assert row["top1_by_step"]["hard"] == [100.0] * T
    assert row["top1_by_step"]["easy"][0] == 0.0
    assert row["top1"]["easy"] == 100.0 and row["top1"]["all"] == 100.0
    assert row["change"]["all"] == 50.0 and row["change"]["hard"] == 0.0
    assert np.isnan(row["top1"]["moderate"])
    assert row["by_category"]["door"] == {"count": 1, "top1": 100.0}
    assert row["distance_by_step"][0] == pytest.approx(4.0)


def test_ds_fusion_lowers_uncertainty_by_step():
    _, unc = fused_by_step(_records(), "ds")
    assert np.all(np.diff(unc, axis=1) <= 1e-12)
    # hand-computed second step of episode 0: b0 = 0.7 * 0.8, b1 = 0.2 * 0.3, u = 0.8 * 0.3
    assert unc[0, 1] == pytest.approx(0.24 / (0.56 + 0.06 + 0.24))


def test_one_observation_is_held_not_fused_with_itself():
    records = _records()
    belief, unc = fused_by_step(records, "ds", observed=1)
    np.testing.assert_allclose(unc, np.repeat(records.uncertainty[:, :1], T, axis=1))
    np.testing.assert_allclose(belief, np.repeat(records.belief[:, :1], T, axis=1))
    row = summarize([records], agent="single-view", recognizer="evidential", fusion="ds",
                    passive=True)
    assert row["uncertainty_by_step"]["fused"] == pytest.approx([0.6] * T)  # (0.8 + 0.4) / 2
    assert row["top1_by_step"]["easy"] == [0.0] * T  # its first view was wrong
    assert row["passive"] and row["action_shares_by_step"] == []


def test_seeds_mean_and_standard_error():
    runs = [_records(), _records()]
    runs[1].belief[1, -1] = 0
    runs[1].belief[1, -1, 5] = 0.9  # seed 1: episode 1 wrong at the last step
    row = summarize(runs, agent="random", recognizer="evidential", fusion="last")
    assert row["seeds"] == 2 and row["top1"]["all"] == 75.0
    # final top-1 (all) per seed: 100 and 50 -> std 35.36, stderr 25
    assert row["stderr_top1_all"] == pytest.approx(25.0)
    assert len(row["action_shares_by_step"]) == T - 1
    assert row["action_shares_by_step"][0][0] == 1.0  # every recorded action is move_forward


def test_standard_error_of_a_shared_rollout_is_exactly_zero():
    shared = np.full(5, 1585 / 27)  # 58.70...%: np.std gives 3.6e-15 from the mean's rounding
    assert standard_error(shared) == 0.0
    assert standard_error(np.array([100.0])) == 0.0
    assert standard_error(np.array([100.0, 50.0])) == pytest.approx(25.0)


def test_records_round_trip(tmp_path):
    records = _records()
    records.save(tmp_path / "r.npz")
    loaded = Records.load(tmp_path / "r.npz")
    assert np.array_equal(loaded.belief, records.belief)
    both = Records.concatenate([records, loaded])
    assert both.belief.shape == (4, T, K)
    assert both.episode_ids.tolist() == ["e0", "e1", "e0", "e1"] and both.episode("e1") == 1


def test_records_load_names_a_bad_file(tmp_path):
    from evar.errors import DataFileError

    (tmp_path / "bad.npz").write_bytes(b"PK\x03\x04 truncated")
    with pytest.raises(DataFileError, match=r"bad\.npz"):
        Records.load(tmp_path / "bad.npz")
    with pytest.raises(DataFileError, match="'e9' is not in these records"):
        _records().episode("e9")


def test_a_vacuous_opinion_names_no_class():
    from evar.evaluation.metrics import answers

    belief = np.array([[[0.0, 0.0, 0.0], [0.1, 0.5, 0.2]]])  # vacuous at t = 1
    assert answers(belief).tolist() == [[-1, 1]]


def test_means_over_seeds_skip_a_seed_where_a_measure_is_undefined():
    from evar.evaluation.metrics import _mean_over_seeds

    per_seed = [{"auroc": [0.6, float("nan")], "aurc": 0.2},
                {"auroc": [0.8, float("nan")], "aurc": float("nan")}]
    mean = _mean_over_seeds(per_seed)
    assert mean["auroc"][0] == pytest.approx(0.7) and np.isnan(mean["auroc"][1])
    assert mean["aurc"] == pytest.approx(0.2)
