import json

import numpy as np
import pytest

from evar.cli.main import main
from evar.errors import ConfigError
from evar.evaluation.audit import knn_predict


def test_knn_by_hand():
    train = np.array([[0.0, 0.0], [0.1, 0.0], [1.0, 1.0], [1.1, 1.0], [5.0, 5.0]])
    labels = np.array([0, 0, 1, 1, 2])
    query = np.array([[0.05, 0.0], [1.05, 1.0], [4.0, 4.0]])
    assert knn_predict(train, labels, query, 1).tolist() == [0, 1, 2]
    # k = 3 near (4, 4): neighbours 2 (d ~ 1.4), 1, 1 -> class 1 has two votes
    assert knn_predict(train, labels, query, 3).tolist() == [0, 1, 1]
    # a tie (one vote each with k = 2 between classes 1 and 2) goes to the nearest
    assert knn_predict(train, labels, np.array([[3.5, 3.5]]), 2).tolist() == [2]
    with pytest.raises(ConfigError, match=r"k must be in 1\.\.5"):
        knn_predict(train, labels, query, 6)


def test_features_are_scale_free():
    """Standardising by the training spread: scaling one feature changes nothing."""
    rng = np.random.default_rng(0)
    train, query = rng.normal(size=(40, 3)), rng.normal(size=(10, 3))
    labels = rng.integers(3, size=40)
    scaled = np.array([1.0, 100.0, 0.01])
    assert np.array_equal(knn_predict(train, labels, query, 5),
                          knn_predict(train * scaled, labels, query * scaled, 5))


def test_world_audit_cli_on_a_small_split(tiny, tmp_path, capsys):
    _, _, episodes = tiny
    out = tmp_path / "audit.json"
    assert main(["world", "audit", "--fit", str(episodes), "--score", str(episodes),
                 "--k", "1", "--height", "64", "--width", "80", "--json", str(out)]) == 0
    result = json.loads(out.read_text())
    # fitted and scored on the same episodes with k = 1: each view is its own neighbour
    assert result["box_top1"] == 100.0 and result["box_colour_top1"] == 100.0
    assert result["fit_episodes"] == result["score_episodes"] == 4
    assert sum(r["count"] for r in result["box_by_category"].values()) == 4
    assert "box + visible colour" in capsys.readouterr().out


def test_open_set_targets_are_left_out_of_the_audit(tiny):
    from dataclasses import replace

    from evar.evaluation.audit import shortcut_audit
    from evar.world.episodes.records import load_episodes

    episodes = load_episodes(tiny[2])
    relabelled = [replace(e, target_category="piano") if i % 2 else e
                  for i, e in enumerate(episodes)]
    result = shortcut_audit(episodes, relabelled, k=1, height=64, width=80)
    assert result["fit_episodes"] == 4 and result["score_episodes"] == 2
    assert result["box_top1"] == 100.0  # the known half, each its own neighbour
    unknown = [replace(e, target_category="globe") for e in episodes]
    with pytest.raises(ConfigError, match="episodes with known targets to fit on"):
        shortcut_audit(unknown, episodes)
