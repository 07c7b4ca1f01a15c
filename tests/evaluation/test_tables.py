from evar.evaluation.tables import primary_rows, report_markdown, selective_table, table1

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


def test_selective_table_beside_accuracy_and_older_rows_left_out():
    selective = {"ece": 0.0512, "ece_belief": 0.25, "auroc_u_error": float("nan"),
                 "aurc": 0.1, "augrc": 0.0625}
    rows = [_row("evidential", "fixation") | {"fusion": "ds_discount", "fusion_params": {"w": 0.6},
                                              "selective": selective},
            _row("softmax", "fixation") | {"fusion": "vote"}]  # an older row: no selective
    text = selective_table(rows, "fixation")
    assert ("| Ours + Fixation | ds_discount (w = 0.60) | 50.0 | 0.051 | 0.250 | - | 0.100 | "
            "0.062 |") in text
    assert "Softmax" not in text and selective_table(rows, "random").count("\n") == 1
    assert "### `fixation`" in report_markdown(rows)
    assert "Calibration" not in report_markdown(rows[1:])
