import json

from evar.cli.main import main
from evar.evaluation.metrics import ADDED_ROW_KEYS, summarize
from evar.evaluation.tables import primary_rows, showcase_agent, table1, table2
from evar.fileio import strict_json
from tests.evaluation.test_metrics import _records

LEVELS = ("easy", "moderate", "hard", "all")


def _row(recognizer, agent, seeds=5, shared=False):
    return {"recognizer": recognizer, "agent": agent, "passive": agent == "single-view",
            "fusion": "ds", "episodes": 10,
            "seeds": seeds, "seeds_share_rollout": shared,
            "top1": dict.fromkeys(LEVELS, 50.0), "top3": dict.fromkeys(LEVELS, 75.0),
            "change": dict.fromkeys(LEVELS, 1.5), "stderr_top1_all": 0.25}


def test_table1_says_when_seeds_share_one_rollout():
    text = table1([_row("evidential", "random"), _row("evidential", "fixation", shared=True),
                   _row("softmax", "fixation", seeds=1, shared=True)])
    assert "| Ours + Random (ours, 10 episodes, 5 seeds) | 50.0 | 75.0 |" in text
    assert "| 50.0 ± 0.2 | 75.0 | +1.5 |" in text  # All top-1 with its standard error
    assert "| Ours + Fixation (ours, 10 episodes, deterministic: 1 rollout) |" in text
    assert "| Softmax + Fixation (ours, 10 episodes, 1 seed) |" in text
    assert text.count("| +1.5 | +1.5 | +1.5 | +1.5 |") == 3


def test_primary_rows_prefer_the_evidential_recognizer():
    rows = [_row("evidential", "fixation"), _row("softmax", "fixation")]
    assert primary_rows(rows) == rows[:1]
    assert primary_rows(rows[1:]) == rows[1:]
    assert primary_rows([]) == []


def test_report_shows_selective_beside_accuracy_and_leaves_older_rows_out(tmp_path):
    """Through `evar report`: a row of an older evar (without the added keys) is accepted, in
    Tables 1-2 but not in the calibration/selective table."""
    new = summarize([_records()], agent="fixation", recognizer="evidential",
                    fusion="ds_discount", fusion_params={"w": 0.00316})
    new["selective"] |= {"ece": 0.0512, "ece_belief": 0.25, "auroc_u_error": float("nan"),
                         "aurc": 0.1, "augrc": 0.0625}
    old = {key: value for key, value in summarize(
        [_records()], agent="fixation", recognizer="softmax", fusion="vote").items()
        if key not in ADDED_ROW_KEYS}
    for name, rows in (("both", [new, old]), ("old", [old])):
        results = tmp_path / f"{name}.json"
        results.write_text(json.dumps(strict_json(rows), allow_nan=False))
        assert main(["report", str(results), "--out", str(tmp_path / name),
                     "--filmstrips", "0"]) == 0
    text = (tmp_path / "both" / "tables.md").read_text()
    assert ("| Ours + Fixation | ds_discount (w = 0.00316) | 100.0 | 0.051 | 0.250 | - | 0.100 | "
            "0.062 |") in text
    assert "| vote (Softmax + Fixation, ours) |" in text  # the older row is in Table 2 ...
    assert "| Softmax + Fixation | vote |" not in text  # ... not in the selective table
    assert "### `fixation`" in text
    assert "Calibration" not in (tmp_path / "old" / "tables.md").read_text()


def test_showcase_agent_is_ours_else_the_last_moving_one():
    rows = [_row("evidential", a) for a in ("single-view", "fixation", "ours", "ours-binary")]
    assert showcase_agent(rows) == "ours"  # not the binary-reward ablation written after it
    assert showcase_agent(rows[:2] + rows[3:]) == "ours-binary"
    assert showcase_agent(rows[:1]) is None


def test_table2_adds_the_binary_reward_ablation_of_ours():
    ablation = _row("evidential", "ours-binary") | {"top1": dict.fromkeys(LEVELS, 40.0)}
    text = table2([_row("evidential", "ours"), ablation, _row("evidential", "fixation")],
                  "ours")
    assert "| ds (Ours, ours) | 50.0 | 50.0 | 50.0 | 50.0 | 75.0 |" in text
    assert ("| w/o u-aware reward (Ours + binary reward, ours) | 40.0 | 40.0 | 40.0 | 40.0 | "
            "75.0 |") in text
    assert "Fixation" not in text
    assert "w/o u-aware reward (Ours" not in table2([ablation], "fixation")


def test_report_refuses_results_of_different_episodes(tmp_path):
    paths = []
    for name, episodes in (("test", 10), ("open", 12)):
        row = summarize([_records()], agent="fixation", recognizer="evidential", fusion="ds")
        row |= {"episodes_file": f"data/episodes/{name}.json.gz", "episodes": episodes,
                "recognizer": "evidential" if name == "test" else "softmax"}
        paths.append(tmp_path / f"{name}.json")
        paths[-1].write_text(json.dumps(strict_json([row]), allow_nan=False))
    code = main(["report", *map(str, paths), "--out", str(tmp_path / "out"), "--filmstrips", "0"])
    assert code != 0 and not (tmp_path / "out").exists()
