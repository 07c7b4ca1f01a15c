"""benchmarks/paired_difference.py on two hand-made evaluations of four episodes."""

import json
import runpy
from pathlib import Path

import numpy as np
import pytest

from evar.evaluation.rollout import Records

REPO = Path(__file__).resolve().parents[2]
LABELS = np.array([0, 1, 2, 0])


def _evaluation(tmp_path: Path, agent: str, answers: list[int], actions: np.ndarray,
                difficulty: tuple[int, ...] | list[int] = (0, 1, 2, 2)) -> Path:
    """An ``evar eval --json`` file whose agent names ``answers`` on every view, sure at 0.6."""
    episodes, steps, classes = len(answers), 10, 3
    belief = np.zeros((episodes, steps, classes), np.float32)
    belief[np.arange(episodes), :, answers] = 0.6
    records = Records(
        episode_ids=np.array([f"e{i}" for i in range(episodes)]), belief=belief,
        uncertainty=np.full((episodes, steps), 0.4, np.float32),
        visible=np.ones((episodes, steps), bool), pixels=np.ones((episodes, steps), np.int32),
        distance=np.ones((episodes, steps), np.float32), actions=actions.astype(np.int8),
        labels=LABELS, difficulty=np.array(difficulty))
    records.save(tmp_path / f"{agent}.npz")
    path = tmp_path / f"{agent}.json"
    path.write_text(json.dumps([{"recognizer": "evidential", "agent": agent, "fusion": "ds",
                                 "records_files": [str(tmp_path / f"{agent}.npz")]}]))
    return path


def test_paired_difference_by_hand(tmp_path, capsys):
    main = runpy.run_path(str(REPO / "benchmarks/paired_difference.py"))["main"]
    still = np.zeros((4, 9))
    turned = still.copy()
    turned[1, 3] = 1
    a = _evaluation(tmp_path, "a", [0, 1, 0, 1], still)  # right on episodes 0 and 1
    b = _evaluation(tmp_path, "b", [0, 0, 2, 0], turned)  # right on 0, 2 and 3
    out = tmp_path / "paired.json"
    assert main([str(a), str(b), "--json", str(out)]) == 0
    result = json.loads(out.read_text())
    # d = (0, -1, +1, +1): mean 0.25, sample std sqrt(2.75 / 3), over sqrt(4)
    assert result["difference"]["all"] == pytest.approx(25.0)
    assert result["stderr"]["all"] == pytest.approx(100 * np.sqrt(2.75 / 3) / 2)
    assert result["difference"]["hard"] == pytest.approx(100.0)
    assert result["stderr"]["easy"] is None  # one episode: no spread to measure
    assert result["episodes"] == {"easy": 1, "moderate": 1, "hard": 2, "all": 4}
    assert (result["only_b_right"], result["only_a_right"]) == (2, 1)
    assert result["same_action_steps"] == pytest.approx(100 * 35 / 36)
    assert result["same_action_episodes"] == pytest.approx(75.0)
    assert "the same action at 97.2 % of the steps" in capsys.readouterr().out


def test_a_level_without_episodes_is_none_not_nan(tmp_path, capsys):
    main = runpy.run_path(str(REPO / "benchmarks/paired_difference.py"))["main"]
    a = _evaluation(tmp_path, "a", [0, 1, 0, 1], np.zeros((4, 9)), difficulty=[1, 1, 2, 2])
    b = _evaluation(tmp_path, "b", [0, 1, 2, 1], np.zeros((4, 9)), difficulty=[1, 1, 2, 2])
    out = tmp_path / "paired.json"
    assert main([str(a), str(b), "--json", str(out)]) == 0
    result = json.loads(out.read_text())
    assert result["episodes"]["easy"] == 0
    assert result["difference"]["easy"] is None and result["stderr"]["easy"] is None
    assert result["difference"]["hard"] == pytest.approx(50.0)
    assert "easy      no episodes" in capsys.readouterr().out


def test_paired_difference_refuses_different_episodes(tmp_path, capsys):
    main = runpy.run_path(str(REPO / "benchmarks/paired_difference.py"))["main"]
    a = _evaluation(tmp_path, "a", [0, 1, 0, 1], np.zeros((4, 9)))
    other = tmp_path / "other"
    other.mkdir()
    b = _evaluation(other, "b", [0, 1, 0, 1], np.zeros((4, 9)))
    records = Records.load(other / "b.npz")
    records.episode_ids = np.array(["x0", "x1", "x2", "x3"])
    records.save(other / "b.npz")
    assert main([str(a), str(b)]) == 2
    assert "did not evaluate the same episodes" in capsys.readouterr().err
