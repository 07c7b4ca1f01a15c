import json
import shutil

import numpy as np
import pytest
import torch

from evar.cli.main import main
from evar.evaluation.metrics import ADDED_ROW_KEYS
from evar.evaluation.rollout import Records
from evar.recognition.checkpoint import save_checkpoint
from evar.recognition.model import build_recognizer


def test_eval_writes_the_contract_and_resumes(tiny, capsys):
    root, checkpoint, episodes = tiny
    out = root / "results.json"
    args = ["eval", "--episodes", str(episodes), "--agents", "single-view,random,fixation",
            "--recognizer-checkpoint", str(checkpoint), "--seeds", "0,1", "--json", str(out)]
    assert main(args) == 0
    rows = json.loads(out.read_text())
    # ds_discount and ds_calibrated need a calibration this checkpoint lacks: left out, noted
    assert "ds_discount, ds_calibrated left out" in capsys.readouterr().out
    rules = ("ds", "max", "last", "average", "vote", "sl_average")
    assert [(r["agent"], r["fusion"]) for r in rows] == [("single-view", "ds")] + [
        (agent, f) for agent in ("random", "fixation") for f in rules]
    for row in rows:
        for key in ("recognizer", "agent", "fusion", "episodes", "seeds", "top1", "top3",
                    "top1_by_step", "top3_by_step", "change", "uncertainty_by_step",
                    "stderr_top1_all"):
            assert key in row
        assert row["episodes"] == 4 and row["seeds"] == 2
        assert len(row["top1_by_step"]["all"]) == 10
    single = rows[0]
    assert len(set(single["top1_by_step"]["all"])) == 1 and single["change"]["all"] == 0.0
    fused_u = single["uncertainty_by_step"]["fused"]  # one view is never fused with itself
    assert fused_u == pytest.approx(single["uncertainty_by_step"]["per_step"], abs=1e-6)
    assert len(set(fused_u)) == 1
    # agents whose actions ignore the seed are rolled out once and stand for every seed
    shared = {r["agent"]: r["seeds_share_rollout"] for r in rows}
    assert shared == {"single-view": True, "random": False, "fixation": True}
    assert all(r["stderr_top1_all"] == 0.0 for r in rows if r["agent"] != "random")
    parts = sorted((root / "results.json.parts").glob("*.npz"))
    assert [p.name for p in parts] == ["fixation-s0-c0000-r0.npz", "random-s0-c0000-r0.npz",
                                       "random-s1-c0000-r0.npz", "single-view-s0-c0000-r0.npz"]
    # records carry their episode ids; each row names its first seed's records
    fixation = Records.load(root / "results.json.parts" / "fixation-s0-c0000-r0.npz")
    assert sorted(fixation.episode_ids.tolist()) == sorted(rows[0]["episode_ids"])
    assert rows[-1]["records_files"] == [str(root / "results.json.parts" /
                                             "fixation-s0-c0000-r0.npz")]
    assert [r["passive"] for r in rows] == [True] + [False] * 12
    for row in rows:  # calibration and selective prediction by step, in strict JSON
        assert len(row["selective"]["aurc_by_step"]) == 10 and row["fusion_params"] == {}
        assert row["selective"]["ece"] is None or 0 <= row["selective"]["ece"] <= 1
    stamp = [p.stat().st_mtime_ns for p in parts]
    assert main(args) == 0  # resumes: nothing is rolled out again
    assert [p.stat().st_mtime_ns for p in parts] == stamp
    assert json.loads(out.read_text()) == rows


def test_bad_input_is_caught_before_rollouts(tiny, capsys):
    root, checkpoint, episodes = tiny
    out = root / "keep.json"
    out.write_text("[]")
    for agents, ckpt, extra, message in (
            ("fixation,nope", checkpoint, [], "unknown agent 'nope'"),
            ("fixation", root / "none.safetensors", [], "does not exist"),
            ("fixation", checkpoint, ["--fusions", "ds,maxx"], "unknown fusion rule 'maxx'"),
            ("fixation", checkpoint, ["--policy-checkpoint", f"fixation={checkpoint}"],
             "takes no checkpoint"),
            ("fixation", checkpoint, ["--policy-checkpoint", f"random={checkpoint}"],
             "names agents not evaluated: random")):
        capsys.readouterr()
        code = main(["eval", "--episodes", str(episodes), "--agents", agents,
                     "--recognizer-checkpoint", str(ckpt), "--json", str(out), *extra])
        err = capsys.readouterr().err
        assert code == 2 and err.count("\n") == 1 and message in err
    capsys.readouterr()
    code = main(["eval", "--episodes", str(episodes), "--recognizer-checkpoint", str(checkpoint),
                 "--json", str(out), "--compile", "always"])
    err = capsys.readouterr().err
    assert code == 2 and err.count("\n") == 1 and "compile mode 'always'" in err
    with pytest.raises(SystemExit) as exit_info:
        main(["eval", "--episodes", str(episodes), "--json", str(out), "--seeds", "0,1,0"])
    err = capsys.readouterr().err
    assert exit_info.value.code == 2 and "seeds repeat in '0,1,0'" in err
    assert out.read_text() == "[]"
    assert not (root / "keep.json.parts").exists() or not any(
        (root / "keep.json.parts").iterdir())


def test_report_tables(tiny, capsys):
    root, checkpoint, episodes = tiny
    results = root / "report-results.json"
    assert main(["eval", "--episodes", str(episodes), "--agents", "single-view,fixation",
                 "--recognizer-checkpoint", str(checkpoint), "--json", str(results)]) == 0
    assert main(["report", str(results), "--out", str(root / "report")]) == 0
    text = (root / "report" / "tables.md").read_text()
    assert "| Ours + Single-View (ours, 4 episodes" in text
    assert "| Ours + Fixation (paper, MP3D) | 66.2 | 88.0" in text
    assert "| vote (Ours + Fixation, ours)" in text
    assert "## Calibration and selective prediction" in text and "### `fixation`" in text
    assert "| Ours + Fixation | sl_average |" in text
    for name in ("success_by_step", "uncertainty_by_difficulty", "uncertainty_by_step",
                 "success_by_category", "distance_and_actions"):
        assert (root / "report" / f"{name}.png").read_bytes()[:4] == b"\x89PNG"
    softmax = root / "softmax.json"  # rows of another recognizer, as a second file
    softmax.write_text(json.dumps([r | {"recognizer": "softmax"}
                                   for r in json.loads(results.read_text())]))
    assert main(["report", str(results), str(softmax), "--out", str(root / "both"),
                 "--filmstrips", "0"]) == 0
    both = (root / "both" / "tables.md").read_text()
    assert "| Ours + Fixation (ours" in both and "| Softmax + Fixation (ours" in both
    bad = root / "bad.json"
    bad.write_text("{}")
    capsys.readouterr()
    assert main(["report", str(results), str(bad), "--out", str(root / "r2")]) == 2
    assert "bad.json: not an `evar eval` results list" in capsys.readouterr().err
    assert not (root / "r2").exists()


def test_unwritable_output_is_refused_before_rollouts(tiny, tmp_path, capsys):
    _, checkpoint, episodes = tiny
    blocker = tmp_path / "file"
    blocker.write_text("x")
    code = main(["eval", "--episodes", str(episodes), "--agents", "fixation",
                 "--recognizer-checkpoint", str(checkpoint), "--json",
                 str(blocker / "out.json")])
    err = capsys.readouterr().err
    assert code == 2 and err.startswith("evar: error: cannot write to") and err.count("\n") == 1


def test_interrupt_keeps_finished_results(tiny, capsys, monkeypatch):
    import evar.evaluation.runner as runner

    root, checkpoint, episodes = tiny
    out = root / "interrupted.json"
    out.write_text("[]")

    def interrupted(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(runner, "_job", interrupted)
    code = main(["eval", "--episodes", str(episodes), "--agents", "fixation",
                 "--recognizer-checkpoint", str(checkpoint), "--json", str(out)])
    assert code == 130 and "interrupted" in capsys.readouterr().err
    assert out.read_text() == "[]"


def test_several_recognizers_share_one_rollout(tiny, capsys):
    root, checkpoint, episodes = tiny
    torch.manual_seed(1)
    softmax = save_checkpoint(root / "tiny-softmax.safetensors",
                              build_recognizer(head="softmax").eval(), resolution=(64, 80))
    out = root / "two.json"
    args = ["eval", "--episodes", str(episodes), "--agents", "fixation", "--fusions", "ds",
            "--recognizer-checkpoint", f"{checkpoint},{softmax}", "--json", str(out)]
    assert main(args) == 0
    rows = json.loads(out.read_text())
    assert [(r["recognizer"], r["checkpoint"]) for r in rows] == [
        ("evidential", str(checkpoint)), ("softmax", str(softmax))]
    parts = root / "two.json.parts"
    first, second = (Records.load(parts / f"fixation-s0-c0000-r{k}.npz") for k in (0, 1))
    np.testing.assert_array_equal(first.actions, second.actions)  # the same rollout
    np.testing.assert_array_equal(first.pixels, second.pixels)
    assert not np.allclose(first.belief, second.belief)  # recognised by each model
    assert set(np.unique(second.uncertainty)) <= {0.0, 1.0} and first.uncertainty.min() > 0
    capsys.readouterr()
    code = main([*args[:-4], "--recognizer-checkpoint", str(softmax), "--json", str(out)])
    err = capsys.readouterr().err
    assert code == 2 and "holds the parts of another evaluation" in err
    assert json.loads(out.read_text()) == rows
    code = main([*args[:-4], "--recognizer-checkpoint", str(softmax), "--json", str(out),
                 "--discard-stale-parts"])
    assert code == 0 and "discarded 2 parts" in capsys.readouterr().err
    assert [r["checkpoint"] for r in json.loads(out.read_text())] == [str(softmax)]
    assert main(args) == 2  # the parts now belong to the softmax-only evaluation
    wide = save_checkpoint(root / "wide.safetensors", build_recognizer().eval(),
                           resolution=(64, 96))
    code = main(["eval", "--episodes", str(episodes), "--agents", "fixation",
                 "--recognizer-checkpoint", f"{checkpoint},{wide}", "--json",
                 str(root / "wide.json")])
    assert code == 2 and "different resolutions" in capsys.readouterr().err
    twin = shutil.copy(checkpoint, root / "twin.safetensors")
    code = main(["eval", "--episodes", str(episodes), "--agents", "fixation",
                 "--recognizer-checkpoint", f"{checkpoint},{twin}", "--json",
                 str(root / "twin.json")])
    assert code == 2 and "two checkpoints with the evidential head" in capsys.readouterr().err
    assert not (root / "twin.json").exists()


def _strict(text):
    def refuse(constant):
        raise ValueError(f"non-strict JSON constant {constant}")
    return json.loads(text, parse_constant=refuse)


def test_results_are_strict_json_and_report_refuses_bad_rows(tiny, tmp_path, capsys):
    _root, checkpoint, episodes = tiny
    results = tmp_path / "strict.json"
    assert main(["eval", "--episodes", str(episodes), "--agents", "fixation", "--fusions", "ds",
                 "--recognizer-checkpoint", str(checkpoint), "--json", str(results)]) == 0
    rows = _strict(results.read_text())  # 4 episodes: some difficulty level is empty
    assert any(v is None for row in rows for v in row["top1"].values())
    report = tmp_path / "report"
    assert main(["report", str(results), "--out", str(report), "--filmstrips", "0"]) == 0
    assert "| - |" in (report / "tables.md").read_text()  # the empty level shows as "-"
    before = (report / "tables.md").read_bytes()
    for name, content, message in (
            ("empty.json", "[]", "holds no results rows"),
            ("partial.json", json.dumps([{k: v for k, v in rows[0].items() if k != "change"}]),
             "row 0 lacks change")):
        (tmp_path / name).write_text(content)
        capsys.readouterr()
        assert main(["report", str(tmp_path / name), "--out", str(report)]) == 2
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and message in err
    assert (report / "tables.md").read_bytes() == before  # the old report is intact
    older = tmp_path / "older.json"  # a row of an evar before selective and fusion parameters
    older.write_text(json.dumps([{k: v for k, v in rows[0].items()
                                  if k not in (*ADDED_ROW_KEYS, "fusion_calibration")}]))
    assert main(["report", str(older), "--out", str(tmp_path / "older"),
                 "--filmstrips", "0"]) == 0
    tables = (tmp_path / "older" / "tables.md").read_text()
    assert "| Ours + Fixation (ours, 4 episodes" in tables and "Calibration" not in tables
    ids = tmp_path / "ids.json"
    ids.write_text(json.dumps([rows[0] | {"episode_ids": ["nowhere-1"]}]))
    assert main(["report", str(ids), "--out", str(tmp_path / "r3")]) == 2
    assert "lacks 1 of the evaluated episodes" in capsys.readouterr().err
    # records gone (e.g. results copied without their parts): filmstrips cannot be made, and
    # nothing of the existing report is replaced before that is known
    gone = tmp_path / "gone.json"
    gone.write_text(json.dumps([rows[0] | {"records_files": [str(tmp_path / "none.npz")]}]))
    (report / "tables.md").write_text("an earlier report")
    assert main(["report", str(gone), "--out", str(report)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "--filmstrips 0" in err
    assert (report / "tables.md").read_text() == "an earlier report"


def test_output_failures_are_one_line(tiny, tmp_path, capsys, monkeypatch):
    _root, checkpoint, episodes = tiny
    directory = tmp_path / "is-a-dir.json"
    directory.mkdir()
    code = main(["eval", "--episodes", str(episodes), "--agents", "single-view",
                 "--recognizer-checkpoint", str(checkpoint), "--json", str(directory)])
    err = capsys.readouterr().err
    assert code == 2 and err.count("\n") == 1 and "is a directory" in err
    import evar.fileio as fileio

    def full_disk(*args, **kwargs):
        raise OSError(28, "No space left on device")

    out = tmp_path / "full.json"
    out.write_text("old")
    monkeypatch.setattr(fileio.os, "fsync", full_disk)
    code = main(["eval", "--episodes", str(episodes), "--agents", "single-view",
                 "--recognizer-checkpoint", str(checkpoint), "--json", str(out)])
    err = capsys.readouterr().err
    assert code == 2 and err.count("\n") == 1 and "No space left on device" in err
    assert out.read_text() == "old" and not list(tmp_path.glob(".full.json.*"))


def test_parts_are_locked_and_a_corrupt_part_is_recomputed(tiny, tmp_path, capsys):
    from evar.fileio import exclusive_lock

    _, checkpoint, episodes = tiny
    out = tmp_path / "locked.json"
    args = ["eval", "--episodes", str(episodes), "--agents", "fixation", "--fusions", "ds",
            "--recognizer-checkpoint", str(checkpoint), "--json", str(out)]
    parts = tmp_path / "locked.json.parts"
    parts.mkdir()
    with exclusive_lock(parts / ".lock", what="test"):
        assert main(args) == 2
        assert "another evar eval is writing it" in capsys.readouterr().err
    assert main(args) == 0
    rows = json.loads(out.read_text())
    part = parts / "fixation-s0-c0000-r0.npz"
    part.write_bytes(part.read_bytes()[:100])  # truncated, as by a full disk
    capsys.readouterr()
    assert main(args) == 0
    assert f"{part}: not a records file" in capsys.readouterr().err
    assert json.loads(out.read_text()) == rows


def test_an_empty_episodes_file_is_refused(tiny, tmp_path, capsys):
    from evar.world.episodes.records import save_episodes

    _, checkpoint, _ = tiny
    empty = save_episodes(tmp_path / "empty.json.gz", [])
    code = main(["eval", "--episodes", str(empty), "--recognizer-checkpoint", str(checkpoint),
                 "--json", str(tmp_path / "e.json")])
    err = capsys.readouterr().err
    assert code == 2 and err.count("\n") == 1 and "no episodes" in err


def test_report_draws_the_learned_agents_curves(tiny, tmp_path, capsys):
    """A row of a learned agent brings its policy's learning curves; a row whose policy
    checkpoint is gone is refused before the existing report is touched."""
    import torch

    from evar.agents.policy_net import PolicyNetwork
    from evar.agents.ppo import PPOConfig, save_policy

    _root, checkpoint, episodes = tiny
    torch.manual_seed(0)
    config = PPOConfig(height=64, width=80, policy_height=16, policy_width=16, hidden=8,
                       channels=4)
    policy = save_policy(tmp_path / "policy.safetensors",
                         PolicyNetwork(config.policy_config()).eval(), config=config,
                         update=2, env_steps=36, recognizer_sha256="",
                         history=[{"update": 2, "env_steps": 36, "top1": 25.0}],
                         returns=[[18, 1.5], [36, 2.0]])
    results = tmp_path / "ours.json"
    assert main(["eval", "--episodes", str(episodes), "--agents", "ours", "--fusions", "ds",
                 "--recognizer-checkpoint", str(checkpoint), "--policy-checkpoint",
                 f"ours={policy}", "--json", str(results)]) == 0
    report = tmp_path / "report"
    assert main(["report", str(results), "--out", str(report), "--filmstrips", "0"]) == 0
    assert (report / "learning_curves.png").read_bytes()[:4] == b"\x89PNG"
    assert "learning_curves.png" in (report / "index.html").read_text()
    policy.unlink()
    (report / "tables.md").write_text("an earlier report")
    capsys.readouterr()
    assert main(["report", str(results), "--out", str(report), "--filmstrips", "0"]) == 2
    assert capsys.readouterr().err.count("\n") == 1
    assert (report / "tables.md").read_text() == "an earlier report"
