import dataclasses

import numpy as np
import pytest
import torch
import yaml

import evar.agents.imitation as imitation
from evar.agents.imitation import (
    behaviour_clone,
    demonstrations,
    fixation_labels,
    imitation_metrics,
    training_episodes,
)
from evar.agents.policy_net import PolicyNetwork, make_optimizer
from evar.agents.ppo import PPOConfig, read_policy
from evar.errors import ConfigError, UnknownNameError

TINY = {"height": 64, "width": 80, "policy_height": 16, "policy_width": 16, "channels": 4,
        "hidden": 16}


@pytest.fixture(scope="module")
def demos():
    episodes = training_episodes(20, seed=0)
    assert len(episodes) == 20 and len({e.apartment_seed for e in episodes}) == 2  # whole ones
    torch.manual_seed(0)
    net = PolicyNetwork(PPOConfig(**TINY).policy_config())
    return net, demonstrations(episodes, net, height=64, width=80)


def test_demonstrations_are_the_fixation_episodes(demos):
    from evar.agents import FixationAgent, run_episodes

    _, data = demos
    assert data.views.shape == (20, 9, 3, 16, 16) and data.masks.shape == (20, 9, 16, 16)
    episodes = training_episodes(20, seed=0)[:3]
    rollout = run_episodes(episodes, FixationAgent(), height=64, width=80)
    assert torch.equal(data.actions[:3], torch.from_numpy(rollout.actions).long())
    assert torch.equal(data.labels, data.actions)  # the heuristic drove: it labels its own
    images, previous, start = data.batch(torch.tensor([0, 1]))
    assert images.shape == (9, 2, 7, 16, 16) and start[0].all() and not start[1:].any()
    assert torch.equal(images[:, :, :3], images[:1, :, 3:6].expand(9, -1, -1, -1, -1))
    assert torch.equal(previous[1:], data.actions[:2, :-1].T)


def test_fixation_labels_another_drivers_states():
    from evar.agents import FixationAgent, RandomAgent, run_episodes
    from evar.task import LOOK_DOWN, LOOK_UP, TURN_LEFT, TURN_RIGHT

    episodes = training_episodes(20, seed=0)[:6]
    rollout = run_episodes(episodes, RandomAgent(), height=64, width=80, seed=3)
    labels = fixation_labels(rollout)
    assert labels.shape == (6, 9) and (labels != rollout.actions).mean() > 0.4
    # where the box is off-centre the label steers towards it, whatever the driver did
    boxes = rollout.boxes[:, :9].astype(np.float64)
    dx = ((boxes[..., 0] + boxes[..., 2]) / 2 - 40) / 80
    dy = ((boxes[..., 1] + boxes[..., 3]) / 2 - 32) / 64
    tol_x, tol_y = FixationAgent().tolerance
    turn = (np.abs(dx) > tol_x) & (np.abs(dx) >= np.abs(dy))
    tilt = (np.abs(dy) > tol_y) & (np.abs(dy) > np.abs(dx))
    assert turn.any() and tilt.any()
    assert (labels[turn] == np.where(dx[turn] > 0, TURN_RIGHT, TURN_LEFT)).all()
    assert (labels[tilt] == np.where(dy[tilt] > 0, LOOK_DOWN, LOOK_UP)).all()
    fixation = run_episodes(episodes, FixationAgent(), height=64, width=80)
    assert (fixation_labels(fixation) == fixation.actions).all()
    assert (labels[:, 0] == fixation.actions[:, 0]).all()  # the same first view


def test_cloning_imitates_fixation(demos):
    net, data = demos
    before = imitation_metrics(net, data)
    behaviour_clone(net, data, epochs=30, batch_episodes=5, lr=3e-3, eps=5e-5, seed=0)
    after = imitation_metrics(net, data)
    assert after["cross_entropy"] < 0.7 * before["cross_entropy"]
    assert after["agreement"] > 0.5
    assert after["first_action_agreement"] > 0.2  # chance: 1 in 5 actions


def test_a_lookahead_teacher_labels_fixations_states(tiny_recognizer):
    from evar.agents import FixationAgent, run_episodes
    from evar.agents.imitation import teacher_labeller

    config = PPOConfig(recognizer=str(tiny_recognizer), compile="off", **TINY)
    labeller = teacher_labeller("oracle", config)
    episodes = training_episodes(20, seed=0)[:4]
    torch.manual_seed(0)
    net = PolicyNetwork(config.policy_config())
    data = demonstrations(episodes, net, height=64, width=80, labeller=labeller, previews=True)
    rollout = run_episodes(episodes, FixationAgent(), height=64, width=80,
                           record_previews=True)
    assert torch.equal(data.actions, torch.from_numpy(rollout.actions).long())  # fixation drove
    assert torch.equal(data.labels, torch.from_numpy(labeller(rollout)))  # the oracle labels
    assert (data.labels != data.actions).any()
    with pytest.raises(UnknownNameError, match="teacher"):
        teacher_labeller("greedy", config)


@pytest.fixture(scope="module")
def tiny_config(tmp_path_factory, tiny_recognizer):
    root = tmp_path_factory.mktemp("bc")
    config = PPOConfig(total_env_steps=18, num_envs=2, vector="sync", episodes_per_rollout=1,
                       epochs=1, minibatches=1, recognizer=str(tiny_recognizer), compile="off",
                       val_limit=2, eval_every=1, checkpoint_every=1, bc_episodes=10,
                       bc_epochs=2, bc_batch_episodes=5, dagger_rounds=1, dagger_episodes=4,
                       dagger_epochs=1, **TINY)
    path = root / "c.yaml"
    path.write_text(yaml.safe_dump(dataclasses.asdict(config)))
    return root, path


def test_cli_bc_then_ppo_and_resume_skips_bc(tiny_config, monkeypatch, capsys):
    from evar.cli.main import main

    root, path = tiny_config
    out = root / "run"
    adams = []

    def recorded_adam(net, lr, eps):
        adams.append((lr, eps))
        return make_optimizer(net, lr, eps)

    monkeypatch.setattr(imitation, "make_optimizer", recorded_adam)
    assert main(["policy", "train", "--config", str(path), "--init", "bc-fixation",
                 "--out", str(out)]) == 0
    config = PPOConfig(**yaml.safe_load(path.read_text()))
    # cloning, then one DAgger round: BC's lr, the run's Adam eps
    assert adams == [(config.bc_lr, config.adam_eps)] * 2
    meta = read_policy(out / "last.safetensors")[1]
    record = meta["init"]
    assert record["kind"] == "bc-fixation" and record["episodes"] == 14
    assert len(record["dagger"]) == 1 and record["dagger"][0]["episodes"] == 4
    assert 0 <= record["dagger"][0]["agreement_on_own_states"] <= 1
    assert record["after"]["cross_entropy"] < record["before"]["cross_entropy"]
    assert meta["update"] == 1
    clone, clone_meta = read_policy(out / "init.safetensors")  # the clone, kept
    assert clone_meta["update"] == 0 and clone_meta["init"] == record
    trained = read_policy(out / "last.safetensors")[0]
    assert any(not torch.equal(clone[k], trained[k]) for k in clone if k.startswith("model."))

    def no_second_time(*args, **kwargs):
        raise AssertionError("behaviour cloning ran again on resume")

    monkeypatch.setattr(imitation, "clone_teacher", no_second_time)
    assert main(["policy", "train", "--config", str(path), "--out", str(out), "--resume",
                 "--total-env-steps", "36"]) == 0
    meta = read_policy(out / "last.safetensors")[1]
    assert meta["update"] == 2 and meta["init"] == record
    from evar.agents.ppo import load_ppo_config, train_policy

    with pytest.raises(ConfigError, match="init must be one of none, bc-fixation, bc-oracle"):
        train_policy(load_ppo_config(path), out, resume=True, init="bc-fixaton")


def test_ppo_starts_from_a_lookahead_clone(tiny_config):
    from evar.agents.ppo import load_ppo_config, train_policy

    root, path = tiny_config
    train_policy(load_ppo_config(path), root / "confident", init="bc-confident", progress=False)
    record = read_policy(root / "confident" / "last.safetensors")[1]["init"]
    assert record["kind"] == "bc-confident" and record["episodes"] == 14


def test_help_explains_init(capsys):
    from evar.cli.main import main

    with pytest.raises(SystemExit):
        main(["policy", "train", "--help"])
    text = " ".join(capsys.readouterr().out.split())
    from evar.agents.ppo import INITS

    assert f"--init {{{','.join(INITS)}}}" in text and "behaviour-clone a teacher" in text
