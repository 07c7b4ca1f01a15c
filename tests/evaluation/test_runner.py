import json
import shutil
from pathlib import Path

import pytest
import torch

from evar.errors import ConfigError, DataFileError
from evar.evaluation import runner
from evar.evaluation.rollout import Records
from evar.evaluation.runner import MANIFEST, evaluate
from evar.fileio import file_sha256
from evar.recognition.checkpoint import save_checkpoint
from evar.recognition.model import build_recognizer


def _fixation(episodes, checkpoint, parts, **kwargs):
    return evaluate(episodes, ["fixation"], checkpoint, fusions=("ds",), parts_dir=parts,
                    progress=False, **kwargs)


def test_parts_are_tied_to_the_checkpoint_contents_and_episode_count(tiny, tmp_path, capsys):
    _, shipped, episodes = tiny
    checkpoint = shutil.copy(shipped, tmp_path / "model.safetensors")
    parts = tmp_path / "run.parts"
    first = _fixation(episodes, checkpoint, parts)
    manifest = json.loads((parts / MANIFEST).read_text())
    assert manifest["episodes_evaluated"] == 4
    assert manifest["checkpoints"][0]["sha256"] == file_sha256(checkpoint)
    part = parts / "fixation-s0-c0000-r0.npz"
    old_records = file_sha256(part)
    again = _fixation(episodes, checkpoint, parts)  # resumed from the same parts
    assert json.dumps(again) == json.dumps(first) and file_sha256(part) == old_records
    moved = tmp_path / "elsewhere"  # the same files in another checkout resume too
    moved.mkdir()
    _fixation(shutil.copy(episodes, moved), shutil.copy(checkpoint, moved), parts)
    assert file_sha256(part) == old_records
    with pytest.raises(ConfigError, match=r"parts of another evaluation \(other number of "
                                          r"episodes \(--limit\)\); pass "
                                          r"--discard-stale-parts"):
        _fixation(episodes, checkpoint, parts, limit=2)  # other chunks
    torch.manual_seed(5)  # a retrained model written over the same path
    save_checkpoint(checkpoint, build_recognizer().eval(), resolution=(64, 80))
    with pytest.raises(ConfigError, match=r"\(other recognizer checkpoints\)"):
        _fixation(episodes, checkpoint, parts)
    capsys.readouterr()
    fresh = _fixation(episodes, checkpoint, parts, discard_stale=True)
    assert "discarded 1 parts of another evaluation" in capsys.readouterr().err
    assert file_sha256(part) != old_records  # the new model's records, not the old ones
    assert json.dumps(fresh) != json.dumps(first)
    assert json.loads((parts / MANIFEST).read_text())["checkpoints"][0]["sha256"] == \
        file_sha256(checkpoint)


def test_parts_are_tied_to_the_recognizers_precision(tiny, tmp_path, monkeypatch):
    """Parts recognised in fp32 are not resumed in bf16 (the CPU picks the precision): the
    refusal names the setting that continues them."""
    _, checkpoint, episodes = tiny
    parts = tmp_path / "run.parts"
    monkeypatch.setenv("EVAR_BF16", "off")
    _fixation(episodes, checkpoint, parts)
    assert json.loads((parts / MANIFEST).read_text())["precision"] == "fp32"
    monkeypatch.setenv("EVAR_BF16", "on")
    with pytest.raises(ConfigError, match="other recognizer precision; this run's precision "
                                          "is bf16, EVAR_BF16=off switches it"):
        _fixation(episodes, checkpoint, parts)


def test_a_checkpoint_rewritten_while_it_is_evaluated_stops_the_evaluation(tiny, tmp_path):
    _, shipped, _ = tiny
    checkpoint = shutil.copy(shipped, tmp_path / "last.safetensors")
    claimed = file_sha256(checkpoint)
    assert runner._predictor(str(checkpoint), claimed, "off") is not None
    torch.manual_seed(5)  # a training run writes its next checkpoint there
    save_checkpoint(checkpoint, build_recognizer().eval(), resolution=(64, 80))
    # this process keeps the claimed weights it loaded; another worker would load anew
    assert runner._predictor(str(checkpoint), claimed, "off") is not None
    runner._PREDICTORS.clear()
    with pytest.raises(DataFileError, match="changed during the evaluation"):
        runner._predictor(str(checkpoint), claimed, "off")
    with pytest.raises(DataFileError, match="changed during the evaluation"):
        runner._unchanged(str(checkpoint), claimed)


def test_parts_must_hold_their_chunks_episodes(tiny, tmp_path):
    _, checkpoint, episodes = tiny
    parts = tmp_path / "run.parts"
    _fixation(episodes, checkpoint, parts)
    part = parts / "fixation-s0-c0000-r0.npz"
    records = Records.load(part)
    records.episode_ids = records.episode_ids[::-1].copy()  # another order: other chunks
    records.save(part)
    with pytest.raises(DataFileError, match="do not hold their chunks' episodes"):
        _fixation(episodes, checkpoint, parts)


def test_parts_without_a_manifest_are_refused(tiny, tmp_path):
    _, checkpoint, episodes = tiny
    parts = tmp_path / "old.parts"
    parts.mkdir()
    (parts / "fixation-s0-c0000-r0.npz").write_bytes(b"from an older evar")
    with pytest.raises(ConfigError, match=r"parts without a manifest\.json"):
        _fixation(episodes, checkpoint, parts)
    assert (parts / "fixation-s0-c0000-r0.npz").read_bytes() == b"from an older evar"


def test_shipped_policies_tie_the_parts_and_draw_the_curves():
    from evar.agents import make_agent
    from evar.data import shipped_file
    from evar.evaluation.figures import policy_runs
    from evar.evaluation.runner import shipped_policies

    shipped = shipped_file("checkpoints/policy-uncertainty.safetensors")
    built = {"fixation": make_agent("fixation"), "ours": make_agent("ours")}
    assert shipped_policies(built, {}) == {"ours": shipped}
    assert shipped_policies(built, {"ours": Path("mine.safetensors")}) == {}
    for recorded in (None, "checkpoints/policy-uncertainty.safetensors"):  # older rows: None
        runs = policy_runs([{"agent": "fixation", "policy_checkpoint": None},
                            {"agent": "ours", "policy_checkpoint": recorded}])
        assert [agent for agent, _ in runs] == ["ours"]
        assert runs[0][1]["config"]["reward"] == "uncertainty"


def test_results_do_not_depend_on_the_number_of_workers(tiny, tmp_path, monkeypatch):
    """Each chunk of episodes is rolled out on its own (seeded per episode), so two worker
    processes give byte-identical results to one (the CLI's default is 2)."""
    _, checkpoint, episodes = tiny
    monkeypatch.setattr(runner, "CHUNK", 2)  # 4 episodes: two chunks, one per worker
    one = _fixation(episodes, checkpoint, tmp_path / "one.parts", workers=1)
    two = _fixation(episodes, checkpoint, tmp_path / "two.parts", workers=2)
    assert len(list((tmp_path / "two.parts").glob("fixation-s0-c*.npz"))) == 2
    same_parts = json.dumps(one).replace("one.parts", "two.parts")  # rows name their parts
    assert json.dumps(two) == same_parts
