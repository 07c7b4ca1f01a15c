"""`evar eval` and `evar report` on a tiny ``test-open`` split: the world places its open-set
targets (piano, bicycle, ...) and the rollouts record them with label ``UNKNOWN_CLASS``."""

import json

import numpy as np
import pytest
import torch

from evar.cli.main import main
from evar.recognition.checkpoint import save_checkpoint
from evar.recognition.model import build_recognizer
from evar.task import UNKNOWN_CLASS
from evar.world.episodes.records import save_episodes
from evar.world.episodes.sampling import make_episodes

OPEN_SET_KEYS = {"known_episodes", "unknown_episodes", "known_top1", "auroc", "auroc_entropy",
                 "fpr95", "fpr95_known_positive", "auroc_single_view", "auroc_by_step",
                 "risk_coverage", "aurc_open"}


@pytest.fixture
def open_split(tiny, tmp_path):
    """Four sampled ``test-open`` episodes (two open-set targets, two known: the split is
    balanced), their known-target half, the evidential and a softmax checkpoint."""
    _, checkpoint, _ = tiny
    episodes = make_episodes("test-open", count=4, apartments=1, seed=2, progress=False)
    torch.manual_seed(1)
    softmax = save_checkpoint(tmp_path / "softmax.safetensors",
                              build_recognizer(head="softmax").eval(), resolution=(64, 80))
    mixed = save_episodes(tmp_path / "open.json.gz", episodes)
    known = save_episodes(tmp_path / "known.json.gz",
                          [e for e in episodes if e.target_category_index != UNKNOWN_CLASS])
    return mixed, known, [checkpoint, softmax]


def _strict(text):
    def refuse(constant):
        raise ValueError(f"non-strict JSON constant {constant}")
    return json.loads(text, parse_constant=refuse)


def _numbers(value) -> list[float]:
    """The numbers of a JSON value in order (null as NaN)."""
    if isinstance(value, dict):
        return [n for key in sorted(value) for n in _numbers(value[key])]
    if isinstance(value, list):
        return [n for item in value for n in _numbers(item)]
    return [float("nan") if value is None else float(value)]


def _eval(episodes, checkpoints, out):
    return main(["eval", "--episodes", str(episodes), "--agents", "single-view,fixation",
                 "--fusions", "ds,vote", "--recognizer-checkpoint",
                 ",".join(str(c) for c in checkpoints), "--json", str(out)])


def test_eval_and_report_of_a_split_with_unknown_targets(open_split, tmp_path, capsys):
    mixed, known, checkpoints = open_split
    assert _eval(mixed, checkpoints, tmp_path / "open.json") == 0
    assert "open set: 2 unknown targets" in capsys.readouterr().out
    rows = _strict((tmp_path / "open.json").read_text())
    assert [(r["recognizer"], r["agent"], r["fusion"]) for r in rows] == [
        (head, agent, rule) for head in ("evidential", "softmax")
        for agent, rule in (("single-view", "ds"), ("fixation", "ds"), ("fixation", "vote"))]
    for row in rows:
        measures = row["open_set"]
        assert set(measures) == OPEN_SET_KEYS and row["episodes"] == 4
        assert measures["known_episodes"] == 2 and measures["unknown_episodes"] == 2
        assert measures["known_top1"] == row["top1"]["all"]
        for key in ("auroc", "auroc_entropy", "fpr95", "auroc_single_view", "aurc_open"):
            assert 0 <= measures[key] <= 1, key
        assert len(measures["auroc_by_step"]) == 10
        assert measures["auroc_by_step"][0] == measures["auroc_single_view"]
        curve = measures["risk_coverage"]
        assert curve["coverage"] == [0.25, 0.5, 0.75, 1.0] and len(curve["risk"]) == 4
        assert curve["risk"][-1] >= 0.5  # half of all targets are unknown
    # the closed-set numbers are those of the known-target episodes evaluated alone
    assert _eval(known, checkpoints, tmp_path / "known.json") == 0
    alone = _strict((tmp_path / "known.json").read_text())
    for row, other in zip(rows, alone, strict=True):
        assert "open_set" not in other and other["episodes"] == 2
        for key in ("top1_by_step", "uncertainty_by_step", "uncertainty_by_level",
                    "by_category", "selective"):
            np.testing.assert_allclose(_numbers(row[key]), _numbers(other[key]), atol=1e-5,
                                       err_msg=key)
    capsys.readouterr()
    report = tmp_path / "report"
    assert main(["report", str(tmp_path / "open.json"), "--out", str(report),
                 "--filmstrips", "1"]) == 0
    tables = (report / "tables.md").read_text()
    assert "## Open set" in tables and "### Ours" in tables and "### Softmax" in tables
    assert "(ours, 2 known-target of 4 episodes, 1 seed)" in tables
    assert tables.count("| fixation | vote |") == 2
    page = (report / "index.html").read_text()
    assert "Open set: Ours" in page and "Open set: Softmax" in page
    # a filmstrip of an open-set target has no class of it to mark as the truth
    assert "(open set: not a class of the recognizer)" in page
