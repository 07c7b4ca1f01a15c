"""benchmarks/calibration_transfer.py: the calibration gap by the views' mean u, by hand."""

import runpy
from pathlib import Path

import numpy as np
import pytest
import torch

from evar.evaluation.rollout import Records
from evar.evidence.opinion import Opinion

REPO = Path(__file__).resolve().parents[2]


def _records(view_u: list[float]) -> Records:
    count, steps = len(view_u), 10
    return Records(
        episode_ids=np.array([f"e{i}" for i in range(count)]),
        belief=np.zeros((count, steps, 2), np.float32),
        uncertainty=np.repeat(np.array(view_u, np.float32)[:, None], steps, axis=1),
        visible=np.ones((count, steps), bool), pixels=np.ones((count, steps), np.int32),
        distance=np.ones((count, steps), np.float32),
        actions=np.zeros((count, steps - 1), np.int8), labels=np.zeros(count, np.int64),
        difficulty=np.zeros(count, np.int64))


def test_gap_by_view_uncertainty_by_hand():
    gap_by_view_uncertainty = runpy.run_path(
        str(REPO / "benchmarks/calibration_transfer.py"))["gap_by_view_uncertainty"]
    records = {"val": _records([0.1, 0.2, 0.3, 0.4, 0.5]), "test": _records([0.15, 0.45, 0.9])}
    # every fused opinion (0.6, 0.2 | u 0.2): top projected probability 0.6 + 0.2 / 2 = 0.7
    mapped = {s: Opinion(torch.tensor([[0.6, 0.2]] * len(r.labels), dtype=torch.float64),
                         torch.full((len(r.labels),), 0.2, dtype=torch.float64))
              for s, r in records.items()}
    hits = {"val": np.array([1, 1, 0, 1, 1], bool), "test": np.array([0, 1, 0], bool)}
    rows = gap_by_view_uncertainty(records, mapped, hits)
    assert len(rows) == 5 and rows[0]["u_low"] is None and rows[-1]["u_high"] is None
    assert [row["val"]["episodes"] for row in rows] == [1, 1, 1, 1, 1]
    assert [row["val"]["gap"] for row in rows] == pytest.approx([-0.3, -0.3, 0.7, -0.3, -0.3])
    # val's edges: -inf, 0.18, 0.26, 0.34, 0.42, inf; test's mean u 0.15 falls in the first
    # bin (wrong), 0.45 and 0.9 in the last (one right, one wrong)
    assert [row["test"]["episodes"] for row in rows] == [1, 0, 0, 0, 2]
    assert rows[1]["test"]["gap"] is None
    assert rows[0]["test"]["gap"] == pytest.approx(0.7)
    assert rows[4]["test"]["gap"] == pytest.approx(0.7 - 0.5)
