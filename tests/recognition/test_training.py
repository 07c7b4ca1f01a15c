import dataclasses
import json
import shutil

import numpy as np
import pytest
import torch
from safetensors import safe_open
from safetensors.torch import load_file, save_file

import evar.recognition.train as train_module
from evar.agents.first_views import validation_views
from evar.cli.main import main
from evar.errors import ConfigError, DataFileError
from evar.recognition.checkpoint import load_recognizer, read_checkpoint, save_checkpoint
from evar.recognition.config import TrainConfig, load_train_config
from evar.recognition.model import build_recognizer
from evar.recognition.shards import load_manifest, open_frames, read_shard
from evar.recognition.train import LUMA, augment, shift_colours, train
from tests.recognition.conftest import TINY


def _config(frames_dir, val_file, **changes):
    base = dict(data=str(frames_dir), val_episodes=str(val_file), val_limit=6, iterations=4,
                batch_size=4, eval_every=2, checkpoint_every=2, log_every=1, bf16=False,
                channels_last=False, seed=1)
    return TrainConfig(**(base | changes))


def test_shards_and_manifest(frames_dir):
    manifest = load_manifest(frames_dir)
    assert [e["index"] for e in manifest["shards"]] == [0, 1]
    frames = open_frames(frames_dir)
    assert frames.images.shape[1:] == (64, 80, 3) and len(frames) == sum(
        e["frames"] for e in manifest["shards"])
    assert np.all(frames.boxes[:, 2] > frames.boxes[:, 0])
    shard = read_shard(frames_dir / "shard-00000.npz")
    assert np.array_equal(frames.images[np.arange(3)], shard["images"][:3])


def test_collection_resumes_and_refuses_other_configs(frames_dir, tmp_path):
    from evar.agents.frames import CollectConfig, collect

    before = (frames_dir / "shard-00001.npz").stat().st_mtime_ns
    collect(frames_dir, TINY, progress=False)  # nothing to do
    assert (frames_dir / "shard-00001.npz").stat().st_mtime_ns == before
    with pytest.raises(ConfigError, match="another collection config"):
        collect(frames_dir, CollectConfig(shards=3, height=64, width=80), progress=False)


def test_a_subset_of_shards(frames_dir):
    whole = open_frames(frames_dir)
    first = open_frames(frames_dir, max_shards=1)
    count = read_shard(frames_dir / "shard-00000.npz")["labels"].shape[0]
    assert len(first.labels) == count < len(whole.labels)
    np.testing.assert_array_equal(first.images[np.arange(count)], whole.images[np.arange(count)])
    with pytest.raises(DataFileError, match="2 finished shards, 3 asked for"):
        open_frames(frames_dir, max_shards=3)


def test_corrupt_or_missing_shards(frames_dir, tmp_path):
    copy = tmp_path / "frames"
    shutil.copytree(frames_dir, copy, ignore=shutil.ignore_patterns("cache"))
    data = (copy / "shard-00001.npz").read_bytes()
    (copy / "shard-00001.npz").write_bytes(data[: len(data) // 2])
    with pytest.raises(DataFileError, match=r"shard-00001\.npz: missing or altered"):
        open_frames(copy)
    with pytest.raises(DataFileError, match="corrupt or truncated shard"):
        read_shard(copy / "shard-00001.npz")
    (copy / "shard-00001.npz").unlink()
    with pytest.raises(DataFileError, match="missing"):
        open_frames(copy)


def test_augment_keeps_boxes_consistent():
    images = np.zeros((1, 10, 20, 3), np.uint8)
    images[0, 2:5, 3:8] = 255  # a white patch at x 3-8, y 2-5
    boxes = np.array([[3, 2, 8, 5]], np.float32)
    config = TrainConfig(hflip=1.0, box_jitter=0.0, color_jitter=0.0)
    x, b = augment(images, boxes, np.random.default_rng(0), config)
    assert b.tolist() == [[12.0, 2.0, 17.0, 5.0]]  # 20 - 8, 20 - 3
    assert torch.all(x[0, :, 2:5, 12:17] == 1) and x[0].sum() == 3 * 15


def test_crop_input_is_augmented_on_its_crops():
    """A flipped crop is the crop of the flipped frame: cutting first changes no pixel."""
    torch.manual_seed(0)
    model = build_recognizer(input="crop", crop_size=32, crop_min=16).eval()
    frames = np.random.default_rng(1).integers(0, 256, (2, 48, 64, 3), dtype=np.uint8)
    boxes = np.array([[10, 8, 22, 30], [40, 20, 63, 47]], np.float32)
    config = TrainConfig(input="crop", hflip=1.0, box_jitter=0.0, color_jitter=0.0)
    x, b = augment(frames, boxes, np.random.default_rng(0), config, model)
    mirrored = torch.from_numpy(np.stack([64 - boxes[:, 2], boxes[:, 1], 64 - boxes[:, 0],
                                          boxes[:, 3]], 1))
    expected, expected_boxes = model.crop_frames(frames[:, :, ::-1], mirrored)
    assert x.shape == (2, 3, 32, 32)
    torch.testing.assert_close(x, expected, atol=1e-5, rtol=0)
    torch.testing.assert_close(b, expected_boxes, atol=1e-4, rtol=0)


@pytest.mark.parametrize("input", ["full", "crop"])
def test_train_then_resume_continues_identically(frames_dir, val_file, tmp_path, monkeypatch,
                                                 input):
    # lr_step 1: the rate decays every iteration, so the resume crosses decays
    config = _config(frames_dir, val_file, input=input, crop_size=32, crop_min=16, lr_step=1,
                     lr_gamma=0.5)
    views = validation_views(config, tmp_path, progress=False)
    full = tmp_path / "full"
    train(config, full, val_views=views, progress=False)
    history = json.loads((full / "history.json").read_text())
    assert [h["iteration"] for h in history] == [2, 4]
    assert (full / "tensorboard").is_dir()

    killed = tmp_path / "killed"
    original = train_module._step

    def dies_at_three(*args):
        if args[5] == 3:
            raise KeyboardInterrupt
        return original(*args)

    monkeypatch.setattr(train_module, "_step", dies_at_three)
    with pytest.raises(KeyboardInterrupt):
        train(config, killed, val_views=views, progress=False)
    monkeypatch.setattr(train_module, "_step", original)
    assert read_checkpoint(killed / "last.safetensors")[1]["iteration"] == 2
    with pytest.raises(ConfigError, match="--resume"):
        train(config, killed, val_views=views, progress=False)
    train(config, killed, val_views=views, resume=True, progress=False)
    a, meta_full = read_checkpoint(full / "last.safetensors")
    b, meta = read_checkpoint(killed / "last.safetensors")
    assert meta["iteration"] == 4
    assert a.keys() == b.keys() and all(torch.equal(a[k], b[k]) for k in a)
    assert meta["scheduler"] == meta_full["scheduler"]
    assert meta["scheduler"]["_last_lr"] == [pytest.approx(config.lr * 0.5 ** 4)]
    assert (json.loads((killed / "history.json").read_text())
            == json.loads((full / "history.json").read_text()))
    with pytest.raises(ConfigError, match="differs in lr"):
        train(dataclasses.replace(config, lr=0.1), killed, val_views=views, resume=True,
              progress=False)
    # a checkpoint written before a config field existed resumes under that field's default
    path = killed / "last.safetensors"
    with safe_open(str(path), "pt") as handle:
        metadata = handle.metadata()
    tensors = load_file(str(path))
    saved = json.loads(metadata["train_config"])
    del saved["config"]["max_shards"]
    save_file(tensors, str(path), metadata=metadata | {"train_config": json.dumps(saved)})
    train(dataclasses.replace(config, iterations=5), killed, val_views=views, resume=True,
          progress=False)
    assert read_checkpoint(path)[1]["iteration"] == 5


def test_checkpoints_on_the_wall_clock_too(frames_dir, val_file, tmp_path, monkeypatch):
    saved: list[int] = []
    original = train_module.save_checkpoint

    def records(path, model, **kwargs):
        saved.append(kwargs["iteration"])
        return original(path, model, **kwargs)

    monkeypatch.setattr(train_module, "save_checkpoint", records)
    config = _config(frames_dir, val_file, iterations=3, checkpoint_every=100)
    train(config, tmp_path / "hourly", progress=False)
    assert saved == [3]  # only at the end: no interval reached
    saved.clear()
    train(dataclasses.replace(config, checkpoint_minutes=1e-9), tmp_path / "often",
          progress=False)
    assert saved == [1, 2, 3]  # every step is overdue
    # a resume may change the checkpoint interval: it does not change the trajectory
    train(dataclasses.replace(config, iterations=4, checkpoint_every=1), tmp_path / "often",
          resume=True, progress=False)
    assert saved[-1] == 4


def test_sigterm_checkpoints_the_iteration_then_stops(frames_dir, val_file, tmp_path,
                                                     monkeypatch, sigterm_terminates):
    import os
    import signal

    from evar.interrupts import Terminated

    original = train_module._step

    def terminated_in_step_two(*args):
        if args[5] == 1:
            os.kill(os.getpid(), signal.SIGTERM)  # as `timeout` or a scheduler would
        return original(*args)

    monkeypatch.setattr(train_module, "_step", terminated_in_step_two)
    config = _config(frames_dir, val_file, iterations=4, checkpoint_every=100)
    with pytest.raises(Terminated):
        train(config, tmp_path / "run", progress=False)
    # the step under way finished and was saved; the next one never started
    assert read_checkpoint(tmp_path / "run" / "last.safetensors")[1]["iteration"] == 2


def test_sigterm_in_the_last_iteration_lets_the_run_finish(frames_dir, val_file, tmp_path,
                                                          monkeypatch, sigterm_terminates):
    import os
    import signal

    original = train_module._step

    def terminated_in_the_last_step(*args):
        if args[5] == 2:
            os.kill(os.getpid(), signal.SIGTERM)
        return original(*args)

    monkeypatch.setattr(train_module, "_step", terminated_in_the_last_step)
    config = _config(frames_dir, val_file, iterations=3, checkpoint_every=100)
    assert train(config, tmp_path / "run", progress=False)["iterations"] == 3
    assert read_checkpoint(tmp_path / "run" / "last.safetensors")[1]["iteration"] == 3


def test_checkpoint_round_trip_and_bad_files(tmp_path):
    torch.manual_seed(0)
    model = build_recognizer().eval()
    path = save_checkpoint(tmp_path / "m.safetensors", model, resolution=(64, 80))
    loaded, meta = load_recognizer(path, num_classes=27, resolution=(64, 80))
    x, b = torch.rand(2, 3, 64, 80), torch.tensor([[5.0, 5.0, 40.0, 40.0]] * 2)
    assert torch.allclose(model(x, b).belief, loaded.eval()(x, b).belief)
    assert meta["class_names"][0] == "door" and meta["resolution"] == [64, 80]
    half = save_checkpoint(tmp_path / "h.safetensors", model, resolution=(64, 80), half=True)
    assert half.stat().st_size < 0.6 * path.stat().st_size
    with pytest.raises(DataFileError, match="has 27 classes, expected 10"):
        load_recognizer(path, num_classes=10)
    with pytest.raises(DataFileError, match="trained at 64x80"):
        load_recognizer(path, resolution=(256, 320))
    from evar.recognition.checkpoint import checkpoint_world, world_note
    from evar.task import GENERATOR_VERSION

    assert checkpoint_world(path) == GENERATOR_VERSION and world_note(path) is None
    older = save_checkpoint(tmp_path / "v3.safetensors", model, resolution=(64, 80),
                            world="evar-apartments-3")
    assert "trained on evar-apartments-3 frames" in world_note(older)
    from evar.cli.main import main

    exported = tmp_path / "v3-fp16.safetensors"
    assert main(["recognizer", "export", "--checkpoint", str(older), "--out",
                 str(exported)]) == 0
    assert checkpoint_world(exported) == "evar-apartments-3"  # not today's: its frames'
    junk = tmp_path / "junk.safetensors"
    junk.write_bytes(b"\x00" * 64)
    assert checkpoint_world(junk) is None
    with pytest.raises(DataFileError, match="not a checkpoint"):
        load_recognizer(junk)


def test_config_errors(tmp_path):
    path = tmp_path / "c.yaml"
    path.write_text("learning_rate: 0.1\n")
    with pytest.raises(ConfigError, match="unknown config key 'learning_rate'"):
        load_train_config(path)
    path.write_text("lr: -1\n")
    with pytest.raises(ConfigError, match="lr must be a number > 0"):
        load_train_config(path)


def test_cli_train_and_eval(frames_dir, val_file, tmp_path, capsys):
    config = tmp_path / "tiny.yaml"
    config.write_text(f"data: {frames_dir}\nval_episodes: {val_file}\nval_limit: 6\n"
                      "iterations: 2\nbatch_size: 4\neval_every: 2\ncheckpoint_every: 2\n"
                      "bf16: false\n")
    out = tmp_path / "run"
    assert main(["recognizer", "train", "--config", str(config), "--out", str(out)]) == 0
    assert f"{out} holds no run: starting a new one" in capsys.readouterr().err
    assert main(["recognizer", "train", "--config", str(config), "--out", str(out),
                 "--resume"]) == 0  # finished: nothing left to train
    assert f"resuming the run in {out}" in capsys.readouterr().err
    result = tmp_path / "eval.json"
    assert main(["recognizer", "eval", "--checkpoint", str(out / "last.safetensors"),
                 "--episodes", str(val_file), "--json", str(result)]) == 0
    metrics = json.loads(result.read_text())
    for key in ("top1", "top3", "uncertainty", "auroc_uncertainty_error", "ece"):
        assert key in metrics
    assert set(metrics["top1"]) == {"easy", "moderate", "hard", "all"}
    assert result.with_suffix(".png").stat().st_size > 1000
    shipped = tmp_path / "shipped.safetensors"
    assert main(["recognizer", "export", "--checkpoint", str(out / "last.safetensors"),
                 "--out", str(shipped)]) == 0
    tensors, meta = read_checkpoint(shipped)
    assert not any(k.startswith("optim.") for k in tensors)
    assert tensors["model.classifier.weight"].dtype == torch.float16
    assert meta["iteration"] == 2 and meta["train_config"]["config"]["iterations"] == 2
    capsys.readouterr()
    bad = tmp_path / "bad.safetensors"
    bad.write_text("hello")
    assert main(["recognizer", "eval", "--checkpoint", str(bad), "--episodes", str(val_file),
                 "--json", str(tmp_path / "x.json")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "not a checkpoint" in err
    assert not (tmp_path / "x.json").exists()
    import dataclasses

    from evar.world.episodes.records import load_episodes, save_episodes

    open_set = save_episodes(tmp_path / "open.json.gz", [dataclasses.replace(
        load_episodes(val_file)[0], split="test-open", target_category="piano")])
    assert main(["recognizer", "eval", "--checkpoint", str(out / "last.safetensors"),
                 "--episodes", str(open_set), "--json", str(tmp_path / "x.json")]) == 2
    assert "1 episodes target open-set objects" in capsys.readouterr().err


@pytest.mark.slow
def test_torchrun_data_parallel(frames_dir, val_file, tmp_path):
    import subprocess
    import sys

    config = tmp_path / "ddp.yaml"
    config.write_text(f"data: {frames_dir}\nval_episodes: {val_file}\nval_limit: 6\n"
                      "iterations: 2\nbatch_size: 4\neval_every: 2\ncheckpoint_every: 2\n"
                      "bf16: false\nchannels_last: false\nthreads: 1\n")
    out = tmp_path / "ddp"
    result = subprocess.run(
        [sys.executable, "-m", "torch.distributed.run", "--nproc_per_node", "2",
         "-m", "evar.cli.main", "recognizer", "train", "--config", str(config),
         "--out", str(out)], capture_output=True, text=True, timeout=600, check=False)
    assert result.returncode == 0, result.stderr[-2000:]
    assert read_checkpoint(out / "last.safetensors")[1]["iteration"] == 2


def test_every_shipped_config_loads():
    from pathlib import Path

    paths = sorted(Path("configs/recognizer").glob("*.yaml"))
    assert len(paths) >= 6
    for path in paths:
        config = load_train_config(path)
        assert config.data.startswith("runs/frames-"), path


def _rewrite(path, out, *, metadata=None, tensors=None):
    with safe_open(str(path), "pt") as handle:
        meta = handle.metadata()
    weights = load_file(str(path))
    save_file(tensors(weights) if tensors else weights, str(out),
              metadata=metadata(meta) if metadata else meta)
    return out


def _config_change(change):
    def edit(meta):
        config = json.loads(meta["model_config"])
        change(config)
        return meta | {"model_config": json.dumps(config)}
    return edit


@pytest.mark.parametrize("edit,message", [
    (dict(metadata=_config_change(lambda c: c.update(depth=3))), "unknown keys ['depth']"),
    (dict(metadata=_config_change(lambda c: c.pop("head"))), "lacks ['head']"),
    (dict(metadata=lambda m: {k: v for k, v in m.items() if k != "resolution"}),
     "resolution None is not [height, width]"),
    (dict(metadata=lambda m: m | {"iteration": "ten"}), "iteration 'ten' is not"),
    (dict(metadata=lambda m: m | {"class_names": json.dumps(
        list(reversed(json.loads(m["class_names"]))))}), "not the task's 27 categories"),
    (dict(tensors=lambda t: t | {"model.classifier.bias": torch.full_like(
        t["model.classifier.bias"], float("nan"))}), "model.classifier.bias holds NaN"),
])
def test_bad_checkpoint_metadata_is_one_line(tmp_path, capsys, edit, message, val_file):
    torch.manual_seed(0)
    good = save_checkpoint(tmp_path / "good.safetensors", build_recognizer().eval(),
                           resolution=(64, 80))
    bad = _rewrite(good, tmp_path / "bad.safetensors", **edit)
    code = main(["recognizer", "eval", "--checkpoint", str(bad), "--episodes",
                 str(val_file), "--json", str(tmp_path / "m.json")])
    err = capsys.readouterr().err
    assert code == 2 and err.count("\n") == 1 and message in err, err


def test_shift_colours_keeps_greys_and_luminance_and_desaturates_to_luminance():
    x = torch.rand(3, 3, 4, 4)
    x[:, :, 0, 0] = 0.5  # a grey pixel
    before = x.clone()
    luma = torch.tensor(LUMA)
    same = shift_colours(x, hue=np.zeros(3), saturation=np.ones(3))
    torch.testing.assert_close(same, x)
    turned = shift_colours(x, hue=np.array([1.0, -1.0, 0.0]), saturation=None)  # full turns
    torch.testing.assert_close(turned, x)
    rotated = shift_colours(x, hue=np.array([0.25, 0.5, -0.1]), saturation=None)
    torch.testing.assert_close(rotated[:, :, 0, 0], torch.full((3, 3), 0.5))
    assert not torch.allclose(rotated, x)
    inside = (rotated > 0) & (rotated < 1)  # where nothing was clamped, luminance is kept
    kept = inside.all(dim=1)
    torch.testing.assert_close(torch.einsum("c,bchw->bhw", luma, rotated)[kept],
                               torch.einsum("c,bchw->bhw", luma, x)[kept], atol=2e-3, rtol=0)
    grey = shift_colours(x, hue=None, saturation=np.zeros(3))  # saturation 0: luminance
    expected = torch.einsum("c,bchw->bhw", luma, x)
    for c in range(3):
        torch.testing.assert_close(grey[:, c], expected)
    assert torch.equal(x, before)  # the input is left as it was


def test_colour_jitter_is_drawn_only_when_on():
    """Off (the default), hue and saturation draw nothing, so older runs repeat exactly."""
    images = np.random.default_rng(1).integers(0, 256, (3, 8, 10, 3), dtype=np.uint8)
    boxes = np.array([[1, 1, 5, 5]] * 3, np.float32)
    plain = augment(images, boxes, np.random.default_rng(0), TrainConfig())
    rng = np.random.default_rng(0)
    again = augment(images, boxes, rng, TrainConfig(hue_jitter=0.0, saturation_jitter=0.0))
    torch.testing.assert_close(plain, again)
    shifted = augment(images, boxes, np.random.default_rng(0),
                      TrainConfig(hue_jitter=0.1, saturation_jitter=0.3))
    torch.testing.assert_close(shifted[1], plain[1])  # boxes unchanged
    assert not torch.allclose(shifted[0], plain[0])
    with pytest.raises(ConfigError, match="hue_jitter must be in"):
        TrainConfig(hue_jitter=0.7)


@pytest.mark.parametrize("mode,expected", [("on", True), ("off", False)])
def test_unset_bf16_follows_the_cpu_and_the_checkpoint_records_it(
        frames_dir, val_file, tmp_path, monkeypatch, mode, expected):
    monkeypatch.setenv("EVAR_BF16", mode)  # what default_bf16() answers on this CPU
    out = tmp_path / mode
    train(_config(frames_dir, val_file, bf16=None, iterations=1), out, progress=False)
    _, meta = read_checkpoint(out / "last.safetensors")
    assert meta["train_config"]["config"]["bf16"] is expected


def test_eval_records_shipped_files_by_their_repository_paths(tmp_path):
    """A record of the shipped split and checkpoint reads on another checkout: no absolute
    path of this machine in it."""
    result = tmp_path / "val-shift.json"
    assert main(["recognizer", "eval", "--recognizer", "softmax", "--episodes", "val-shift",
                 "--limit", "2", "--json", str(result)]) == 0
    metrics = json.loads(result.read_text())
    assert metrics["episodes_file"] == "data/episodes/val-shift.json.gz"
    assert metrics["checkpoint"] == "checkpoints/recognizer-softmax.safetensors"
    assert metrics["episodes"] == 2
