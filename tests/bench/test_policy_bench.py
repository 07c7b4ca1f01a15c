import dataclasses
import json
import tempfile
from pathlib import Path

import pytest
import torch

from evar.agents.ppo import PPOConfig
from evar.recognition.checkpoint import save_checkpoint
from evar.recognition.model import build_recognizer


def test_bench_policy_json(tmp_path, capsys):
    pytest.importorskip("sb3_contrib")
    import yaml

    from evar.cli.main import main

    torch.manual_seed(0)
    recognizer = save_checkpoint(tmp_path / "rec.safetensors", build_recognizer().eval(),
                                 resolution=(64, 80))
    config = PPOConfig(num_envs=2, vector="sync", episodes_per_rollout=1, epochs=1,
                       minibatches=1, height=64, width=80, policy_height=64, policy_width=80,
                       channels=4, hidden=16,
                       recognizer=str(recognizer), compile="off")
    path = tmp_path / "c.yaml"
    path.write_text(yaml.safe_dump(dataclasses.asdict(config)))
    out = tmp_path / "policy.json"
    sb3_folders = set(Path(tempfile.gettempdir()).glob("SB3-*"))
    assert main(["bench", "policy", "--config", str(path), "--updates", "1", "--json",
                 str(out)]) == 0
    result = json.loads(out.read_text())
    for key in ("env_steps_per_s", "env_steps_per_s_2proc", "learner_steps_per_s",
                "sb3_env_steps_per_s", "sb3_paper_encoder_env_steps_per_s"):
        assert isinstance(result[key], float) and result[key] > 0, key
    assert result["learner_ratio_to_sb3_paper_encoder"] == pytest.approx(
        result["learner_steps_per_s"] / result["sb3_paper_encoder_env_steps_per_s"])
    assert result["num_envs"] == 2 and result["rollout_steps"] == 9 and "cores)" in result["cpu"]
    assert result["vector"] == "sync" and result["updates"] == 1
    assert set(Path(tempfile.gettempdir()).glob("SB3-*")) == sb3_folders  # no logger litter
    printed = capsys.readouterr().out
    assert "sb3-contrib RecurrentPPO" in printed and "with the paper's encoder" in printed


def test_sb3_gets_the_papers_encoder_and_one_shared_recurrent_layer():
    """The same-network comparison gives sb3 our encoder (its features: channels x h/16 x
    w/16, plus the frame change) and one LSTM of our hidden size shared by actor and critic."""
    pytest.importorskip("sb3_contrib")
    import gymnasium as gym
    import numpy as np

    from evar.bench.policy import _paper_encoder_kwargs

    config = PPOConfig(policy_height=16, policy_width=32, channels=4, hidden=24,
                       frame_change=True)
    kwargs = _paper_encoder_kwargs(config)
    assert kwargs["lstm_hidden_size"] == 24 and kwargs["shared_lstm"]
    assert not kwargs["enable_critic_lstm"]
    assert kwargs["net_arch"] == {"pi": [], "vf": []}  # linear heads, as ours
    space = gym.spaces.Dict({"image": gym.spaces.Box(0, 255, (16, 32, 7), np.uint8),
                             "change": gym.spaces.Box(0, np.inf, (1,), np.float32)})
    extractor = kwargs["features_extractor_class"](space).eval()
    assert extractor.features_dim == 4 * 1 * 2 + 1
    image = torch.rand(3, 7, 16, 32)
    features = extractor({"image": image, "change": torch.ones(3, 1)})
    assert features.shape == (3, 9) and torch.equal(features[:, -1], torch.ones(3))
    boxed = _paper_encoder_kwargs(dataclasses.replace(config, box_features=True))
    extractor = boxed["features_extractor_class"](space)
    assert extractor.features_dim == 4 * 1 * 2 + 4 + 1
    assert extractor({"image": image, "change": torch.ones(3, 1)}).shape == (3, 13)


def test_policy_observation_carries_the_frame_change():
    """sb3's learner sees what ours does: with ``frame_change`` the wrapper adds the change of
    the current view since the last step (0 right after a reset)."""
    import numpy as np

    from evar.agents.policy_net import CHANGE_SCALE, pool_views
    from evar.bench.policy import PolicyObservation
    from evar.task import TURN_LEFT
    from evar.world.env import make_env

    config = PPOConfig(height=64, width=80, policy_height=16, policy_width=16,
                       frame_change=True)
    env = PolicyObservation(make_env(split="val", height=64, width=80, seed=0,
                                     render_mode="rgb_array"), config)
    obs, _ = env.reset(seed=0)
    assert obs["image"].shape == (16, 16, 7) and obs["change"].tolist() == [0.0]
    before = pool_views(env.render()[None], config.policy_config())
    obs, *_ = env.step(TURN_LEFT)  # the view moves
    after = pool_views(env.render()[None], config.policy_config())
    expected = float((after - before).abs().mean()) * CHANGE_SCALE
    assert obs["change"].dtype == np.float32 and obs["change"][0] > 0
    np.testing.assert_allclose(obs["change"][0], expected, rtol=1e-5)
    plain = PolicyObservation(make_env(split="val", height=64, width=80, seed=0),
                              dataclasses.replace(config, frame_change=False))
    assert set(plain.reset(seed=0)[0]) == {"image"}


def test_bench_times_full_updates_even_with_a_critic_warm_up(monkeypatch):
    """The warm-up is training's loop's choice; the bench's updates train actor and critic."""
    from evar.bench import policy as bench

    calls = []
    monkeypatch.setattr(bench, "ppo_update", lambda *args, **kwargs: calls.append(kwargs))
    monkeypatch.setattr(bench, "collect", lambda *args, **kwargs: None)
    monkeypatch.setattr(bench, "make_training_env", lambda config, rank: _NoEnv())
    monkeypatch.setattr(bench, "walk_seeds", lambda config, rank: None)
    rate = bench._loop_rate(PPOConfig(critic_warmup_updates=25), 2)
    assert rate > 0 and len(calls) == 3
    assert not any(kwargs.get("critic_only") for kwargs in calls)


class _NoEnv:
    def close(self) -> None:
        pass


def test_learner_profile_prints_its_timing_and_both_tables(tmp_path, capsys):
    import runpy

    import yaml

    torch.manual_seed(0)
    recognizer = save_checkpoint(tmp_path / "rec.safetensors", build_recognizer().eval(),
                                 resolution=(64, 80))
    config = PPOConfig(num_envs=2, vector="sync", episodes_per_rollout=1, epochs=1,
                       minibatches=1, height=64, width=80, policy_height=64, policy_width=80,
                       channels=4, hidden=16, recognizer=str(recognizer), compile="off")
    path = tmp_path / "c.yaml"
    path.write_text(yaml.safe_dump(dataclasses.asdict(config)))
    main = runpy.run_path(str(Path(__file__).resolve().parents[2]
                              / "benchmarks/learner_profile.py"))["main"]
    assert main(["--config", str(path), "--updates", "1", "--rows", "3"]) == 0
    printed = capsys.readouterr().out
    assert "per update of 18 steps" in printed and "env-steps/s" in printed
    assert "one update:" in printed and "one collection:" in printed
    assert main(["--config", str(tmp_path / "missing.yaml")]) == 2
