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


def test_audit_fitted_and_scored_on_the_same_views_finds_each_itself(tiny):
    from evar.evaluation.audit import shortcut_audit
    from evar.world.episodes.records import load_episodes

    _, _, episodes = tiny
    same = load_episodes(episodes)
    result = shortcut_audit(same, same, height=64, width=80, k=1, progress=False)
    # k = 1 on the views it was fitted on: each view is its own neighbour
    assert result["box_top1"] == 100.0 and result["box_colour_top1"] == 100.0


def test_world_audit_cli_on_a_small_split(tiny, tmp_path, capsys):
    from evar.world.episodes.records import load_episodes, save_episodes

    _, _, episodes = tiny
    loaded = load_episodes(episodes)
    fit = save_episodes(tmp_path / "fit.json.gz", loaded[:2])
    score = save_episodes(tmp_path / "score.json.gz", loaded[2:])
    out = tmp_path / "audit.json"
    assert main(["world", "audit", "--fit", str(fit), "--score", str(score),
                 "--k", "1", "--height", "64", "--width", "80", "--json", str(out)]) == 0
    result = json.loads(out.read_text())
    assert 0 <= result["box_top1"] <= 100 and 0 <= result["box_colour_top1"] <= 100
    assert result["fit_episodes"] == result["score_episodes"] == 2
    assert sum(r["count"] for r in result["box_by_category"].values()) == 2
    assert "box + visible colour" in capsys.readouterr().out
    assert main(["world", "audit", "--fit", str(episodes), "--score", str(episodes),
                 "--json", str(tmp_path / "same.json")]) == 2
    assert "--fit and --score share 4 episodes" in capsys.readouterr().err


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
