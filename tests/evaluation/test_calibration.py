"""Choosing ds_discount's and ds_calibrated's parameters on val rollouts (evar fusion calibrate)
and using them in evar eval."""

import itertools
import json
import shutil
from dataclasses import replace

import numpy as np
import pytest
import torch

from evar.cli.main import main
from evar.data import recognizer_checkpoint, recorded_file
from evar.evaluation.calibration import (
    GRIDS,
    calibration_path,
    choose_params,
    fused_ece,
    grid_eces,
)
from evar.evaluation.metrics import summarize
from evar.fileio import file_sha256
from evar.recognition.checkpoint import save_checkpoint
from evar.recognition.model import build_recognizer
from evar.task import UNKNOWN_CLASS
from evar.world.episodes.records import load_episodes, save_episodes
from evar.world.episodes.sampling import make_episodes
from tests.evaluation.test_metrics import T, _records

W_GRID = GRIDS["ds_discount"]["w"]


def test_choose_params_prefers_the_smallest_change_to_ds_on_ties():
    records = _records()
    records.belief[:] = 0.0
    records.uncertainty[:] = 1.0  # vacuous views: discounting changes nothing
    params, eces = choose_params(records, "ds_discount")
    assert params == {"w": 1.0} and len(eces) == len(W_GRID) and len(set(eces)) == 1
    params, eces = choose_params(records, "ds_calibrated")  # the map changes nothing either
    assert params == {"gamma": 1.0, "log_c": 0.0} and len(set(eces)) == 1
    assert len(eces) == len(GRIDS["ds_calibrated"]["gamma"]) * len(GRIDS["ds_calibrated"]["log_c"])


def test_fused_ece_hand_computed():
    # one episode, every step b = 0.5 on the true class 0 of K = 2, u = 0 (dogmatic):
    # ds keeps it, w changes nothing; projected top probability 0.5, right: ECE 0.5
    records = _records()
    records.belief = np.zeros((1, T, 2), np.float32)
    records.belief[0, :, 0] = records.belief[0, :, 1] = 0.5
    records.uncertainty = np.zeros((1, T), np.float32)
    records.labels = np.array([0])
    assert fused_ece(records, "ds_discount", {"w": 0.3}) == pytest.approx(0.5)
    assert fused_ece(records, "ds_calibrated", {"gamma": 0.1, "log_c": 3.0}) == pytest.approx(0.5)


@pytest.mark.parametrize("unknown", [False, True])
@pytest.mark.parametrize(("rule", "params"), [("ds_discount", {"w": 0.4}),
                                              ("ds_calibrated", {"gamma": 0.3, "log_c": -1.0})])
def test_fused_ece_is_the_ece_evar_eval_reports(unknown, rule, params):
    records = _records()
    if unknown:
        records.labels = np.array([0, UNKNOWN_CLASS])  # measured on the known target only
    row = summarize([records], agent="fixation", recognizer="evidential",
                    fusion=rule, fusion_params=params)
    assert fused_ece(records, rule, params) == pytest.approx(row["selective"]["ece"], abs=1e-12)


@pytest.mark.parametrize("unknown", [False, True])
@pytest.mark.parametrize("rule", ["ds_calibrated", "ds_discount"])
def test_grid_eces_are_each_grid_points_fused_ece(rule, unknown):
    records = _records()  # ds_calibrated: one ds fold read with every point of the grid
    if unknown:
        records.labels = np.array([0, UNKNOWN_CLASS])
    grid = GRIDS[rule]
    eces = grid_eces(records, rule)
    points = [dict(zip(grid, values, strict=True)) for values in itertools.product(*grid.values())]
    for index in range(0, len(points), 37):
        assert eces[index] == pytest.approx(fused_ece(records, rule, points[index]), abs=1e-12)


def test_calibrate_then_eval_uses_w(tiny, tmp_path, capsys):
    _, checkpoint, episodes = tiny
    own = shutil.copy(checkpoint, tmp_path / "rec.safetensors")
    assert main(["fusion", "calibrate", "--episodes", str(episodes), "--agent", "fixation",
                 "--recognizer-checkpoint", str(own)]) == 0
    written = tmp_path / "rec.fusion.json"  # next to the checkpoint by default
    calibration = json.loads(written.read_text())
    assert calibration["format"] == "evar-fusion-calibration-2"
    discount = calibration["rules"]["ds_discount"]
    w = discount["params"]["w"]
    assert w in W_GRID and discount["ece_by_grid"][W_GRID.index(w)] == min(
        discount["ece_by_grid"]) == discount["ece"]
    assert calibration["ece_ds"] == discount["ece_by_grid"][-1]  # w = 1 is ds
    mapped = calibration["rules"]["ds_calibrated"]
    grid = GRIDS["ds_calibrated"]
    identity = grid["gamma"].index(1.0) * len(grid["log_c"]) + grid["log_c"].index(0.0)
    assert mapped["ece_by_grid"][identity] == pytest.approx(calibration["ece_ds"], abs=1e-12)
    assert mapped["ece"] == min(mapped["ece_by_grid"]) <= calibration["ece_ds"]
    assert mapped["params"]["gamma"] in grid["gamma"] and mapped["params"]["log_c"] in grid[
        "log_c"]
    assert calibration["episodes_evaluated"] == 4 and calibration["agent"] == "fixation"
    assert calibration["checkpoint"] == str(own)  # outside the repository: absolute
    printed = capsys.readouterr().out
    assert f"wrote {written}" in printed and "ds_calibrated gamma = " in printed
    # chosen parameters off the defaults (whatever the tiny model's best is) must reach the
    # rows and change them
    calibration["rules"]["ds_discount"]["params"] = {"w": 0.25}
    calibration["rules"]["ds_calibrated"]["params"] = {"gamma": 0.5, "log_c": -2.0}
    written.write_text(json.dumps(calibration))
    out = tmp_path / "results.json"
    assert main(["eval", "--episodes", str(episodes), "--agents", "fixation",
                 "--recognizer-checkpoint", str(own), "--fusions", "ds,ds_discount,ds_calibrated",
                 "--json", str(out)]) == 0
    rows = {r["fusion"]: r for r in json.loads(out.read_text())}
    assert rows["ds_discount"]["fusion_params"] == {"w": 0.25}
    assert rows["ds_calibrated"]["fusion_params"] == {"gamma": 0.5, "log_c": -2.0}
    assert rows["ds_discount"]["fusion_calibration"] == str(written)
    assert rows["ds"]["fusion_params"] == {} and rows["ds"]["fusion_calibration"] is None
    fused = {rule: np.array(row["uncertainty_by_step"]["fused"]) for rule, row in rows.items()}
    assert np.all(fused["ds_discount"] > fused["ds"])  # less evidence per view: more u
    assert np.all(fused["ds_calibrated"] > fused["ds"])  # E -> e^-2 sqrt(E) < E for E > 1
    assert rows["ds_calibrated"]["top1"] == rows["ds"]["top1"]  # the same answers
    assert rows["ds_calibrated"]["selective"]["auroc_u_error"] == pytest.approx(
        rows["ds"]["selective"]["auroc_u_error"], nan_ok=True)  # the same ranking by u
    capsys.readouterr()
    assert main(["fusion", "calibrate", "--episodes", str(episodes), "--agent", "fixation",
                 "--recognizer-checkpoint", str(own)]) == 0  # again: it says what it replaces
    assert (f"wrote {written} (replacing ds_discount w = 0.25; ds_calibrated gamma = 0.5, "
            "log_c = -2" in capsys.readouterr().out)


def test_eval_notes_each_uncalibrated_checkpoint(tiny, tmp_path, capsys):
    """Of two recognizers only one is calibrated (with a first-format file: ds_discount only):
    its ds_discount rows are there, and what is missing is noted by rule and name."""
    _, checkpoint, episodes = tiny
    calibrated = shutil.copy(checkpoint, tmp_path / "calibrated.safetensors")
    torch.manual_seed(3)
    plain = save_checkpoint(tmp_path / "plain.safetensors",  # one evaluation: one per head
                            build_recognizer(head="softmax").eval(), resolution=(64, 80))
    calibration_path(calibrated).write_text(json.dumps(
        {"format": "evar-fusion-calibration-1", "rule": "ds_discount", "params": {"w": 0.5},
         "checkpoint_sha256": file_sha256(calibrated)}))
    out = tmp_path / "results.json"
    capsys.readouterr()
    assert main(["eval", "--episodes", str(episodes), "--agents", "fixation",
                 "--recognizer-checkpoint", f"{calibrated},{plain}", "--json", str(out)]) == 0
    printed = capsys.readouterr().out
    assert f"ds_discount, ds_calibrated left out for {plain}: no fusion calibration" in printed
    # a file of the first format (ds_discount only) is read: only ds_calibrated is missing
    assert f"ds_calibrated left out for {calibrated}: no fusion calibration" in printed
    assert printed.count("left out") == 2
    discounted = [r["checkpoint"] for r in json.loads(out.read_text())
                  if r["fusion"] == "ds_discount"]
    assert discounted == [str(calibrated)]


def test_calibration_refusals_are_one_line(tiny, tmp_path, capsys):
    _, checkpoint, episodes = tiny
    test_split = tmp_path / "test.json.gz"
    save_episodes(test_split, make_episodes("test", count=1, apartments=1, seed=3,
                                            progress=False))
    open_split = save_episodes(tmp_path / "test-open.json.gz",
                               [replace(e, split="test-open") for e in load_episodes(episodes)])
    other = shutil.copy(checkpoint, tmp_path / "other.safetensors")
    stale = tmp_path / "stale.json"
    stale.write_text(json.dumps({"format": "evar-fusion-calibration-1", "rule": "ds_discount",
                                 "params": {"w": 0.5}, "checkpoint_sha256": "0" * 64}))
    bad_params = tmp_path / "bad.json"
    bad_params.write_text(json.dumps({
        "format": "evar-fusion-calibration-2", "checkpoint_sha256": file_sha256(other),
        "rules": {"ds_calibrated": {"params": {"gamma": -1.0, "log_c": 0.0}}}}))
    cases = [
        (["eval", "--episodes", str(episodes), "--agents", "fixation",
          "--recognizer-checkpoint", str(other), "--fusion-calibration", str(bad_params),
          "--json", str(tmp_path / "r.json")], "bad.json: not a fusion calibration file"),
        (["fusion", "calibrate", "--episodes", str(test_split), "--recognizer-checkpoint",
          str(other), "--json", str(tmp_path / "c.json")], "validation episodes only"),
        (["fusion", "calibrate", "--episodes", str(open_split), "--recognizer-checkpoint",
          str(other), "--out", str(tmp_path / "c.json")], "test-open.json.gz: holds test"),
        (["fusion", "calibrate", "--episodes", str(episodes), "--agent", "single-view",
          "--recognizer-checkpoint", str(other), "--out", str(tmp_path / "c.json")],
         "single-view is passive: its single view is never fused"),
        (["fusion", "calibrate", "--episodes", str(episodes), "--agent", "nope",
          "--recognizer-checkpoint", str(other), "--out", str(tmp_path / "c.json")],
         "unknown agent 'nope'"),
        (["fusion", "calibrate", "--episodes", str(episodes), "--limit", "2",
          "--recognizer-checkpoint", str(other)], "--limit calibrates on part of the split"),
        (["eval", "--episodes", str(episodes), "--agents", "fixation",
          "--recognizer-checkpoint", str(other), "--fusions", "ds_discount",
          "--json", str(tmp_path / "r.json")], "ds_discount needs parameters chosen on val"),
        (["eval", "--episodes", str(episodes), "--agents", "fixation",
          "--recognizer-checkpoint", str(other), "--fusion-calibration", str(stale),
          "--json", str(tmp_path / "r.json")], "calibrated for none of the recognizer"),
    ]
    for args, message in cases:
        capsys.readouterr()
        assert main(args) == 2
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and message in err, err
    assert not (tmp_path / "c.json").exists() and not (tmp_path / "r.json").exists()
    assert not (tmp_path / "other.fusion.json").exists()


@pytest.mark.parametrize("head", ["evidential", "softmax"])
def test_shipped_calibrations_belong_to_the_shipped_checkpoints(head):
    """A recognizer retrained without recalibrating (evar fusion calibrate) fails here."""
    checkpoint = recognizer_checkpoint(head)
    calibration = json.loads(calibration_path(checkpoint).read_text())
    assert calibration["checkpoint"] == f"checkpoints/recognizer-{head}.safetensors"
    assert calibration["checkpoint_sha256"] == file_sha256(checkpoint)
    assert calibration["episodes"] == "data/episodes/val-shift.json.gz"
    assert calibration["episodes_sha256"] == file_sha256(recorded_file(calibration["episodes"]))


def test_calibration_refuses_a_checkpoint_rewritten_while_it_runs(tiny, tmp_path,
                                                                  monkeypatch):
    import evar.evaluation.calibration as calibration_module
    from evar.errors import DataFileError

    _, checkpoint, episodes = tiny
    target = shutil.copy(checkpoint, tmp_path / "last.safetensors")

    def rewritten_meanwhile(*args, **kwargs):
        torch.manual_seed(9)  # a training run writes its next checkpoint there
        save_checkpoint(target, build_recognizer().eval(), resolution=(64, 80))
        return _records()

    monkeypatch.setattr(calibration_module, "validation_records", rewritten_meanwhile)
    with pytest.raises(DataFileError, match="changed during the calibration"):
        calibration_module.calibrate(episodes, "fixation", target, progress=False)
