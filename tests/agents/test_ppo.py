import dataclasses
import json
import os
import subprocess
import sys
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
import torch
from hypothesis import given, settings
from hypothesis import strategies as st

import evar.agents.ppo as ppo
from evar.agents.policy_net import (
    CHANGE_SCALE,
    PolicyConfig,
    PolicyNetwork,
    frame_changes,
    make_optimizer,
    policy_inputs,
)
from evar.agents.ppo import PPOConfig, compute_gae, read_policy, train_policy, validation
from evar.agents.rewards import RecognitionReward, fused_gain, known_targets, step_reward
from evar.errors import ConfigError, UnknownNameError
from evar.evidence import fuse
from evar.evidence.opinion import Opinion
from evar.fileio import FP16_MAX, file_sha256

REPO = Path(__file__).resolve().parents[2]


def test_best_validation_prefers_top1_then_belief_then_the_earlier_update():
    history = [{"update": 0, "top1": 60.0, "b_y_final": 0.4},  # the initialisation: never
               {"update": 50, "top1": 55.0, "b_y_final": 0.3},
               {"update": 100, "top1": 55.0, "b_y_final": 0.5},
               {"update": 150, "top1": 55.0, "b_y_final": 0.5}]
    assert ppo.best_validation(history)["update"] == 100
    assert ppo.best_validation(history[:2])["update"] == 50
    with pytest.raises(ValueError, match="after update 0"):
        ppo.best_validation(history[:1])


def test_gae_by_hand():
    # one environment, three steps, the episode ends at step 2 (index 1); step 3 starts anew
    rewards = np.array([[1.0], [2.0], [4.0]])
    values = np.array([[0.5], [1.0], [2.0]])
    terminated = np.array([[False], [True], [False]])
    adv, ret = compute_gae(rewards, values, terminated, np.array([3.0]), gamma=0.9, lam=0.5)
    d2 = 4.0 + 0.9 * 3.0 - 2.0              # bootstraps from last_value
    d1 = 2.0 - 1.0                           # the episode's last step: no bootstrap
    d0 = 1.0 + 0.9 * 1.0 - 0.5
    expected = np.array([[d0 + 0.9 * 0.5 * d1], [d1], [d2]])
    np.testing.assert_allclose(adv, expected)
    np.testing.assert_allclose(ret, expected + values)


def test_group_advantages_by_hand():
    # two groups of two plays of one episode each, three steps
    rewards = np.array([[1.0, 0.0, 2.0, 2.0],
                        [0.0, 1.0, 2.0, 2.0],
                        [1.0, 1.0, 0.0, 4.0]])
    adv = ppo.group_advantages(rewards, 2, gamma=0.5)
    # rewards-to-go (r_s + 0.5 r_s+1 + 0.25 r_s+2): [1.25, 0.75, 3, 4], [0.5, 1.5, 2, 4],
    # [1, 1, 0, 4]; each minus its partner's
    np.testing.assert_allclose(adv, np.array([[0.5, -0.5, -1.0, 1.0],
                                              [-1.0, 1.0, -2.0, 2.0],
                                              [0.0, 0.0, -4.0, 4.0]]))
    np.testing.assert_allclose(adv[:, :2].sum(1), 0)  # a pair's advantages cancel
    # three plays: each is compared with the mean of the other two
    three = ppo.group_advantages(np.array([[3.0, 0.0, 6.0]]), 3, 1.0)
    np.testing.assert_allclose(three, [[0.0, -4.5, 4.5]])
    with pytest.raises(ValueError, match="divide"):
        ppo.group_advantages(rewards, 3, 0.5)


def test_group_members_play_the_same_episodes_and_their_advantages_drive_the_update(
        tiny_run, monkeypatch):
    """group_size 2 with 2 envs: both environments walk one episode sequence, so their first
    views are the same and their sampled actions differ; the update uses group_advantages."""
    _, config = tiny_run
    run = dataclasses.replace(config, group_size=2, episodes_per_rollout=2)
    assert ppo.walk_seeds(run, 0) == [0, 0] and ppo.walk_seeds(config, 0) == [0, 1]
    torch.manual_seed(0)
    net = PolicyNetwork(run.policy_config())
    env = ppo.make_training_env(run, rank=0)
    try:
        rollout = ppo.collect(env, net, run, 3, restart=(ppo.walk_seeds(run, 0), 0))
    finally:
        env.close()
    images = rollout.images[0, :, :6]  # first and current view of the first step
    assert torch.equal(images[0], images[1]) and torch.equal(images[2], images[3])
    assert not torch.equal(images[0], images[2])  # the next round is the next episode
    np.testing.assert_allclose(rollout.belief_true[0, 0], rollout.belief_true[0, 1])
    calls = []
    original = ppo.group_advantages

    def spy(*args, **kwargs):
        calls.append(args[1])
        return original(*args, **kwargs)

    monkeypatch.setattr(ppo, "group_advantages", spy)
    ppo.ppo_update(net, make_optimizer(net, run.lr, run.adam_eps), rollout, run, 0, 1)
    assert calls == [2]


def test_rewards_on_hand_made_opinions():
    belief = np.array([[0.6, 0.1, 0.1], [0.05, 0.05, 0.1], [0.2, 0.5, 0.1]])  # u = 0.2, .8, .2
    labels = np.array([0, 2, 0])
    np.testing.assert_allclose(step_reward(belief, labels, "uncertainty"), [0.6, 0.1, 0.2])
    # the second view's top class is right but it is nearly vacuous: binary pays it in full
    np.testing.assert_array_equal(step_reward(belief, labels, "binary"), [1.0, 1.0, 0.0])
    with pytest.raises(UnknownNameError):
        step_reward(belief, labels, "accuracy")
    # a vacuous opinion (an empty query box) names no class, not class 0 ("door")
    vacuous = np.zeros((2, 3))
    np.testing.assert_array_equal(step_reward(vacuous, [0, 1], "binary"), [0.0, 0.0])
    np.testing.assert_array_equal(step_reward(vacuous, [0, 1], "uncertainty"), [0.0, 0.0])


@pytest.mark.parametrize("kind", ["uncertainty", "binary"])
def test_rewards_refuse_an_open_set_target(kind):
    belief = np.array([[0.6, 0.1, 0.1], [0.1, 0.1, 0.7]])
    with pytest.raises(ConfigError, match=r"open-set target.*known target class.*test-open "
                                          r"is for evaluation"):
        step_reward(belief, np.array([0, -1]), kind)  # -1 would read the last class's 0.7
    assert known_targets([0, 2]).dtype == np.int64


def test_collect_refuses_an_open_set_target(tiny_run):
    """The first opinion's b_y is read at reset, before any reward: it refuses too."""

    class OpenSetEnv:
        num_envs = 2

        def reset(self, **kwargs):
            return {}, {"target_category_index": np.array([3, -1]),
                        "belief": np.full((2, 27), 1 / 27)}

    _, config = tiny_run
    with pytest.raises(ConfigError, match="open-set target"):
        ppo.collect(OpenSetEnv(), PolicyNetwork(config.policy_config()), config, 0)


def test_collect_scores_views_while_async_envs_render_and_matches_sync(tiny_run):
    """The overlapped step (step_async, score the last views, step_wait) rewards each step
    for the view its action led to, exactly as the in-process vector env does."""
    _, config = tiny_run
    rollouts = []
    for vector in ("sync", "async"):
        run = dataclasses.replace(config, vector=vector)
        env = ppo.make_training_env(run, rank=0)
        try:
            torch.manual_seed(0)
            rollouts.append(ppo.collect(env, PolicyNetwork(run.policy_config()), run, 5))
        finally:
            env.close()
    sync, overlapped = rollouts
    assert torch.equal(sync.actions, overlapped.actions)
    np.testing.assert_allclose(overlapped.rewards, sync.rewards, rtol=1e-6)
    np.testing.assert_allclose(overlapped.belief_true, sync.belief_true, rtol=1e-6)
    # the uncertainty reward of step t is the belief in the true class of view t + 1
    np.testing.assert_array_equal(sync.rewards, sync.belief_true[1:])
    assert sync.terminated[-1].all() and not sync.terminated[:-1].any()


def test_critic_warmup_trains_the_critic_head_alone_then_everything(tiny_run):
    """During the warm-up only the critic head moves, at critic_warmup_lr, and Adam keeps no
    state for the rest; the update after it trains the actor and the shared layers at lr."""
    _, config = tiny_run
    run = dataclasses.replace(config, critic_warmup_updates=1, critic_warmup_lr=1e-2)
    torch.manual_seed(0)
    net = PolicyNetwork(run.policy_config())
    optimizer = make_optimizer(net, run.lr, run.adam_eps)
    # checkpoints store Adam's state by parameter index: the groups keep the network's order
    assert [p for g in optimizer.param_groups for p in g["params"]] == list(net.parameters())

    def parameters() -> dict[str, torch.Tensor]:
        return {k: v.detach().clone() for k, v in net.named_parameters()}

    env = ppo.make_training_env(run, rank=0)
    try:
        before = parameters()
        assert ppo.warming_critic(optimizer, run, 0)
        assert optimizer.param_groups[1]["lr"] == 1e-2
        statistics = {k: v.clone() for k, v in net.named_buffers()}
        ppo.ppo_update(net, optimizer, ppo.collect(env, net, run, 0), run, 0, 1,
                       critic_only=True)
        after = parameters()
        # the actor is as it was: BatchNorm's statistics stay during the warm-up too
        assert all(torch.equal(v, statistics[k]) for k, v in net.named_buffers())
        assert {k for k in before if not torch.equal(before[k], after[k])} == {
            "critic.weight", "critic.bias"}
        assert len(optimizer.state) == 2 and all(p in optimizer.state
                                                 for p in net.critic.parameters())
        assert not ppo.warming_critic(optimizer, run, 1)
        assert optimizer.param_groups[1]["lr"] == run.lr
        ppo.ppo_update(net, optimizer, ppo.collect(env, net, run, 1), run, 1, 1)
        # BatchNorm's statistics move once per update, whatever the epochs and minibatches
        assert int(net.encoder[1].num_batches_tracked) == 1
        moved = {k for k, v in parameters().items() if not torch.equal(after[k], v)}
        assert {"actor.weight", "critic.weight"} <= moved
        assert any(k.startswith("encoder.") for k in moved)
    finally:
        env.close()


def test_update_starts_from_the_collecting_policy_and_refreshes_batchnorm_after(tiny_run):
    """The epochs see BatchNorm's statistics the rollout was collected with (with a zero
    learning rate nothing else moves, so every ratio is 1: no KL, nothing clipped); the
    statistics then move once, and the next rollout acts with them."""
    _, config = tiny_run
    run = dataclasses.replace(config, epochs=2)
    torch.manual_seed(0)
    net = PolicyNetwork(run.policy_config())
    frozen = make_optimizer(net, 0.0, run.adam_eps)
    env = ppo.make_training_env(run, rank=0)
    try:
        rollout = ppo.collect(env, net, run, 0)
        before = net.encoder[1].running_mean.clone()
        stats = ppo.ppo_update(net, frozen, rollout, run, 0, 1)
        assert stats["approx_kl"] == pytest.approx(0.0, abs=1e-7)
        assert stats["clip_fraction"] == 0.0
        assert not torch.equal(net.encoder[1].running_mean, before)
        assert not net.training
        rollout = ppo.collect(env, net, run, 1)
    finally:
        env.close()
    start = torch.zeros(rollout.actions.shape, dtype=torch.bool)
    start[0] = True
    with torch.no_grad():
        logits, _, _ = net(rollout.images, rollout.previous,
                           net.initial_hidden(rollout.actions.shape[1]), start)
    logp = torch.distributions.Categorical(logits=logits).log_prob(rollout.actions)
    torch.testing.assert_close(logp, rollout.logprobs, atol=1e-5, rtol=1e-5)


def test_update_keeps_batchnorm_statistics_when_told(tiny_run):
    """refresh_batchnorm: false leaves every buffer as the initialisation had it, while the
    weights still learn."""
    _, config = tiny_run
    run = dataclasses.replace(config, refresh_batchnorm=False)
    torch.manual_seed(0)
    net = PolicyNetwork(run.policy_config())
    env = ppo.make_training_env(run, rank=0)
    try:
        rollout = ppo.collect(env, net, run, 0)
    finally:
        env.close()
    buffers = {k: v.clone() for k, v in net.named_buffers()}
    weights = net.encoder[0].weight.detach().clone()
    ppo.ppo_update(net, make_optimizer(net, 1e-2, run.adam_eps), rollout, run, 0, 1)
    assert all(torch.equal(v, buffers[k]) for k, v in net.named_buffers())
    assert not torch.equal(net.encoder[0].weight, weights)


def test_policy_agent_acts_on_running_statistics():
    """A network handed to the agent (validation during training) is switched to eval mode:
    acting neither uses nor changes batch statistics."""
    from evar.agents.learned import OursAgent

    net = PolicyNetwork(PolicyConfig(16, 16, channels=4, hidden=8)).train()
    OursAgent(None, network=net)
    assert not net.training and not net.encoder.training


def test_policy_inputs_pool_and_rasterise():
    frames = np.zeros((1, 32, 32, 3), np.uint8)
    frames[0, :16] = 255
    x = policy_inputs(frames, frames, np.array([[8.0, 0.0, 24.0, 16.0]]), PolicyConfig(16, 16))
    assert x.shape == (1, 7, 16, 16)
    assert x[0, 0, :8].eq(1).all() and x[0, 0, 8:].eq(0).all()  # exact 2x2 averages
    mask = x[0, 6]
    assert mask[:8, 4:12].eq(1).all() and mask.sum() == 64


def test_mask_extent_by_hand():
    from evar.agents.policy_net import mask_extent

    masks = torch.zeros(3, 4, 8)
    masks[0, 1:3, 2:6] = 1  # columns 2-5 of 8, rows 1-2 of 4
    masks[1, :, :] = 1
    extent = mask_extent(masks)
    # centre x: mean of (c + 0.5) / 8 - 0.5 over c = 2..5 = 0; centre y: rows 1-2 -> 0
    torch.testing.assert_close(extent[0], torch.tensor([0.0, 0.0, 0.5, 0.5]))
    torch.testing.assert_close(extent[1], torch.tensor([0.0, 0.0, 1.0, 1.0]))
    torch.testing.assert_close(extent[2], torch.zeros(4))  # empty
    masks[0] = 0
    masks[0, 0, 7] = 1  # the top-right pixel
    torch.testing.assert_close(mask_extent(masks[:1])[0],
                               torch.tensor([7.5 / 8 - 0.5, 0.5 / 4 - 0.5, 1 / 8, 1 / 4]))


def test_box_features_reach_the_actor_and_old_checkpoints_load_without_them(tmp_path):
    torch.manual_seed(0)
    config = PolicyConfig(height=16, width=16, channels=4, hidden=8, box_features=True)
    net = PolicyNetwork(config).eval()
    plain = PolicyNetwork(PolicyConfig(height=16, width=16, channels=4, hidden=8))
    assert net.gru.input_size == plain.gru.input_size + 4
    images = torch.zeros(1, 2, 7, 16, 16)
    images[0, 0, 6, 4:8, 0:4] = 1  # box on the left, then on the right
    images[0, 1, 6, 4:8, 12:16] = 1
    features = net.encode(images[0])
    torch.testing.assert_close(features[:, -4:], torch.tensor(
        [[2 / 16 - 0.5, 6 / 16 - 0.5, 0.25, 0.25], [14 / 16 - 0.5, 6 / 16 - 0.5, 0.25, 0.25]]))
    # a checkpoint's policy_config without the field is the paper's network
    assert PPOConfig().policy_config().box_features is False


def test_frame_changes_by_hand():
    views = torch.zeros(3, 2, 3, 2, 2)
    views[1, 0] = 0.5            # env 0: the view changes by 0.5 everywhere at step 1
    views[2, 0] = 0.5            # ... and not at step 2
    views[2, 1, 0, 0, 0] = 1.0   # env 1: one of 12 values changes by 1 at step 2
    done = torch.tensor([[True, True], [False, False], [False, False]])
    change = frame_changes(views, done)
    torch.testing.assert_close(change, torch.tensor(
        [[0.0, 0.0], [0.5 * CHANGE_SCALE, 0.0], [0.0, CHANGE_SCALE / 12]]))
    done[1, 0] = True  # a new episode starts: its first step has no change
    assert frame_changes(views, done)[1, 0] == 0
    last = torch.full((2, 3, 2, 2), 0.25)
    continued = frame_changes(views[1:], done[1:] & False, last)
    torch.testing.assert_close(continued[0], torch.tensor([0.25, 0.25]) * CHANGE_SCALE)
    with pytest.raises(ValueError, match="needs last_view"):
        frame_changes(views[1:], done[1:] & False)


def test_frame_change_acting_step_by_step_matches_the_learner_and_matters():
    """The acting path (one step at a time, the last view carried over) computes what the
    learner computes on the whole episode; a view that stopped changing changes the logits."""
    torch.manual_seed(0)
    config = PolicyConfig(16, 16, channels=4, hidden=8, frame_change=True)
    net = PolicyNetwork(config).eval()
    assert net.gru.input_size == PolicyNetwork(
        PolicyConfig(16, 16, channels=4, hidden=8)).gru.input_size + 1
    images = torch.rand(4, 2, 7, 16, 16)
    previous = torch.randint(0, 6, (4, 2))
    done = torch.zeros(4, 2, dtype=torch.bool)
    done[0] = True
    logits, _, _ = net(images, previous, net.initial_hidden(2), done)
    h, last, steps = net.initial_hidden(2), None, []
    for t in range(4):
        out, _, h = net(images[t:t + 1], previous[t:t + 1], h, done[t:t + 1], last)
        last = images[t, :, 3:6]
        steps.append(out)
    torch.testing.assert_close(logits, torch.cat(steps))
    # the same step after a move that changed nothing: only the frame change differs
    moved, _, _ = net(images[3:4], previous[3:4], h, done[3:4], images[2, :, 3:6])
    unmoved, _, _ = net(images[3:4], previous[3:4], h, done[3:4], images[3, :, 3:6])
    assert not torch.allclose(moved, unmoved)


def test_frame_change_agent_acts_as_its_network_on_the_whole_episode(episodes):
    """The agent's step-by-step memory (first view, last view, hidden state) gives the
    actions the network picks from the recorded episode in one pass, with two episodes in
    lockstep so that a reset happens mid-batch."""
    from evar.agents.learned import OursAgent
    from evar.agents.loop import run_episodes
    from evar.agents.policy_net import START_ACTION

    torch.manual_seed(0)
    net = PolicyNetwork(PolicyConfig(16, 16, channels=4, hidden=8, frame_change=True)).eval()
    rollout = run_episodes(episodes[:4], OursAgent(None, network=net), height=64, width=80,
                           batch=2)
    count, steps = rollout.actions.shape
    images = torch.stack([policy_inputs(rollout.images[:, 0], rollout.images[:, t],
                                        rollout.boxes[:, t], net.config)
                          for t in range(steps)])
    actions = torch.from_numpy(rollout.actions.astype(np.int64)).T
    previous = torch.cat([torch.full((1, count), START_ACTION), actions[:-1]])
    done = torch.zeros(steps, count, dtype=torch.bool)
    done[0] = True
    with torch.no_grad():
        logits, _, _ = net(images, previous, net.initial_hidden(count), done)
    assert torch.equal(logits.argmax(-1), actions)


def test_network_resets_memory_at_episode_starts():
    torch.manual_seed(0)
    net = PolicyNetwork(PolicyConfig(16, 16, channels=4, hidden=8)).eval()
    images = torch.rand(3, 2, 7, 16, 16)
    previous = torch.randint(0, 6, (3, 2))
    hidden = torch.randn(2, 8)
    done = torch.tensor([[True, False], [False, False], [False, False]])
    logits, values, _ = net(images, previous, hidden, done)
    fresh, _, _ = net(images[:, :1], previous[:, :1], torch.zeros(1, 8), done[:, :1])
    torch.testing.assert_close(logits[:, 0], fresh[:, 0])  # env 0 started anew
    assert logits.shape == (3, 2, 5) and values.shape == (3, 2)
    done[1, 1] = True  # env 1 starts a new episode at step 2
    logits, _, _ = net(images, previous, hidden, done)
    fresh, _, _ = net(images[1:, 1:], previous[1:, 1:], torch.zeros(1, 8), done[1:, 1:])
    torch.testing.assert_close(logits[1:, 1], fresh[:, 0])
    h, steps = hidden, []
    for t in range(3):  # one step at a time, as when acting
        out, _, h = net(images[t:t + 1], previous[t:t + 1], h, done[t:t + 1])
        steps.append(out)
    torch.testing.assert_close(logits, torch.cat(steps))


def test_eval_encoder_folds_batchnorm_into_the_same_function_and_gradients():
    """In eval mode the encoder folds each BatchNorm into its convolution: features and
    gradients equal those of the modules applied one by one in the paper's order (conv,
    BatchNorm, ReLU, max-pool)."""
    torch.manual_seed(0)
    net = PolicyNetwork(PolicyConfig(16, 32, channels=4, hidden=8), bf16=False)
    for module in net.encoder:
        if isinstance(module, torch.nn.BatchNorm2d):  # statistics and affine far from 0 / 1
            module.running_mean.uniform_(-0.5, 0.5)
            module.running_var.uniform_(0.2, 3.0)
            module.weight.data.uniform_(-1.5, 1.5)
            module.bias.data.uniform_(-0.3, 0.3)
    net.eval()
    x = torch.rand(5, 7, 16, 32)

    def by_modules() -> torch.Tensor:
        h = x
        for block in range(4):
            conv, norm = net.encoder[4 * block], net.encoder[4 * block + 1]
            h = torch.nn.functional.max_pool2d(torch.relu(norm(conv(h))), 2)
        return h.flatten(1)

    def gradients(features: torch.Tensor) -> list[torch.Tensor]:
        net.zero_grad()
        (features * torch.linspace(-1, 1, features.shape[1])).sum().backward()
        return [p.grad.clone() for p in net.encoder.parameters()]

    reference = by_modules()
    assert reference.abs().max() > 0.1
    torch.testing.assert_close(net.encode(x), reference, atol=1e-5, rtol=1e-5)
    for folded, plain in zip(gradients(net.encode(x)), gradients(by_modules()), strict=True):
        torch.testing.assert_close(folded, plain, atol=1e-5, rtol=1e-4)


def test_encoder_runs_channels_last_and_bf16_where_asked():
    net = PolicyNetwork(PolicyConfig(16, 16, channels=4, hidden=8), bf16=True)
    assert net.encoder[0].weight.is_contiguous(memory_format=torch.channels_last)
    features = net.encode(torch.rand(3, 7, 16, 16))
    assert features.dtype == torch.float32 and features.shape == (3, 4)
    fp32 = PolicyNetwork(PolicyConfig(16, 16, channels=4, hidden=8), bf16=False)
    fp32.load_state_dict(net.state_dict())
    x = torch.rand(3, 7, 16, 16)
    torch.testing.assert_close(net.encode(x), fp32.encode(x), atol=0.05, rtol=0.05)


@pytest.fixture(scope="module")
def tiny_run(tmp_path_factory, tiny_recognizer):
    root = tmp_path_factory.mktemp("ppo")
    config = PPOConfig(total_env_steps=54, num_envs=2, vector="sync", episodes_per_rollout=1,
                       epochs=2, minibatches=2, height=64, width=80, policy_height=16,
                       policy_width=16, channels=4, hidden=16, recognizer=str(tiny_recognizer),
                       compile="off", val_limit=2, eval_every=2, checkpoint_every=1,
                       lr=1e-3)
    return root, config


def test_training_resumes_identically_after_a_kill(tiny_run, monkeypatch):
    root, config = tiny_run
    full = root / "full"
    result = train_policy(config, full, validate=validation(config), progress=False)
    assert result["updates"] == 3 and result["env_steps"] == 54
    history = json.loads((full / "history.json").read_text())
    assert [h["update"] for h in history] == [0, 2, 3]  # update 0: the initialisation
    assert all(0 <= h["top1"] <= 100 for h in history)
    best = read_policy(full / ppo.BEST)[1]
    assert best["update"] == ppo.best_validation(history)["update"]
    assert best["returns"] == result["returns"][:best["update"]]  # the curve up to it
    assert best["history"] == history[:[h["update"] for h in history].index(best["update"]) + 1]
    assert any((full / "tensorboard").iterdir())
    killed = root / "killed"
    original = ppo.ppo_update
    calls = {"n": 0}

    def dies_in_update_three(*args, **kwargs):
        calls["n"] += 1
        if calls["n"] == 3:
            raise KeyboardInterrupt  # as a kill -9 after update 2's checkpoint
        return original(*args, **kwargs)

    monkeypatch.setattr(ppo, "ppo_update", dies_in_update_three)
    with pytest.raises(KeyboardInterrupt):
        train_policy(config, killed, validate=validation(config), progress=False)
    monkeypatch.setattr(ppo, "ppo_update", original)
    assert read_policy(killed / "last.safetensors")[1]["update"] == 2
    with pytest.raises(ConfigError, match="--resume"):
        train_policy(config, killed, progress=False)
    train_policy(config, killed, validate=validation(config), resume=True, progress=False)
    a, meta_a = read_policy(full / "last.safetensors")
    b, meta_b = read_policy(killed / "last.safetensors")
    assert a.keys() == b.keys() and all(torch.equal(a[k], b[k]) for k in a)  # Adam's too
    assert meta_a["history"] == meta_b["history"] and meta_b["env_steps"] == 54
    # one [env steps, mean episode return] per update, kept across the kill; b_y is in [0, 1]
    # and an episode has T - 1 = 9 rewarded steps
    assert meta_a["returns"] == meta_b["returns"] == result["returns"]
    assert [steps for steps, _ in meta_a["returns"]] == [18, 36, 54]
    assert all(0 <= ret <= 9 for _, ret in meta_a["returns"])
    assert meta_a["precision"] == PolicyNetwork(config.policy_config()).precision
    assert meta_a["world"] == 1
    monkeypatch.setattr(ppo, "rank_and_world", lambda: (0, 2))  # as under 2 torchrun ranks
    with pytest.raises(ConfigError, match=r"trained by 1 process.*this run has 2"):
        train_policy(config, killed, resume=True, progress=False)
    monkeypatch.undo()
    import dataclasses

    with pytest.raises(ConfigError, match="differs in lr"):
        train_policy(dataclasses.replace(config, lr=0.5), killed, resume=True, progress=False)


def test_sigterm_stops_training_after_the_update_under_way_checkpointed(
        tiny_run, tmp_path, monkeypatch, sigterm_terminates):
    """SIGTERM during an update lets it finish, checkpoints it (between the config's
    checkpoints) and stops; the next update never starts, and the run resumes from there."""
    import signal

    from evar.interrupts import Terminated

    _, config = tiny_run
    run = dataclasses.replace(config, checkpoint_every=100)
    original = ppo.ppo_update
    calls = {"n": 0}

    def terminated_in_update_two(*args, **kwargs):
        calls["n"] += 1
        if calls["n"] == 2:
            os.kill(os.getpid(), signal.SIGTERM)  # as `timeout` or a scheduler would
        return original(*args, **kwargs)

    monkeypatch.setattr(ppo, "ppo_update", terminated_in_update_two)
    with pytest.raises(Terminated):
        train_policy(run, tmp_path / "run", progress=False)
    assert calls["n"] == 2
    assert read_policy(tmp_path / "run" / ppo.LAST)[1]["update"] == 2
    monkeypatch.setattr(ppo, "ppo_update", original)
    assert train_policy(run, tmp_path / "run", resume=True, progress=False)["updates"] == 3


def test_validation_refuses_open_set_targets(tiny_run, episodes, tmp_path):
    import dataclasses

    from evar.world.episodes.records import save_episodes

    _, config = tiny_run
    path = save_episodes(tmp_path / "open.json.gz",
                         [episodes[0], dataclasses.replace(episodes[1], target_category="piano")])
    with pytest.raises(ConfigError, match="open-set target"):
        validation(dataclasses.replace(config, val_episodes=str(path)))


def test_validation_refuses_test_episodes_and_another_resolution(tiny_run, episodes,
                                                                  tmp_path):
    import dataclasses

    from evar.world.episodes.records import save_episodes

    _, config = tiny_run
    path = save_episodes(tmp_path / "test.json.gz",
                         [dataclasses.replace(e, split="test") for e in episodes[:2]])
    with pytest.raises(ConfigError, match="holds test episodes"):
        validation(dataclasses.replace(config, val_episodes=str(path)))
    # before any cloning or training: the CLI builds the validation first
    with pytest.raises(ConfigError, match="set height and width to match"):
        validation(dataclasses.replace(config, height=config.height * 2))


@pytest.mark.parametrize("trained,resumed", [("on", "off"), ("off", "on")])
def test_resume_refuses_another_precision(tiny_run, tmp_path, monkeypatch, trained, resumed):
    """A run checkpointed with the encoder in one precision (forced with EVAR_BF16) is not
    resumed in the other: the continuation would not be identical."""
    _, config = tiny_run
    monkeypatch.setenv("EVAR_BF16", trained)
    net = PolicyNetwork(config.policy_config())
    assert net.precision == ("bf16" if trained == "on" else "fp32")
    ppo.save_policy(tmp_path / ppo.LAST, net, config=config, update=1, env_steps=18,
                    history=[], recognizer_sha256=file_sha256(config.recognizer))
    assert read_policy(tmp_path / ppo.LAST)[1]["precision"] == net.precision
    monkeypatch.setenv("EVAR_BF16", resumed)
    with pytest.raises(ConfigError, match=f"policy encoder in {net.precision}.*resume with "
                                          f"EVAR_BF16={trained} to continue identically"):
        train_policy(config, tmp_path, resume=True, progress=False)


def test_validation_subset_spreads_over_the_file():
    episodes = list(range(1000))  # stand-ins, in file (apartment) order
    assert ppo.validation_subset(episodes, 100) == list(range(0, 1000, 10))
    assert ppo.validation_subset(episodes, 300) == list(range(0, 900, 3))
    assert ppo.validation_subset(episodes[:7], 100) == list(range(7))


def test_walk_continues_and_fast_forwards(tiny_run):
    """The episode walks are seeded once: a second rollout continues them, and a new env
    restarted with the same seeds skipping one round's episodes gives that second rollout."""
    _, config = tiny_run
    net = PolicyNetwork(config.policy_config()).eval()
    seeds = ppo.walk_seeds(config, 0)
    env = ppo.make_training_env(config, 0)
    try:
        first = ppo.collect(env, net, config, 1, restart=(seeds, 0))
        second = ppo.collect(env, net, config, 2)
    finally:
        env.close()
    env = ppo.make_training_env(config, 0)
    try:
        resumed = ppo.collect(env, net, config, 2, restart=(seeds, 1))
    finally:
        env.close()
    assert not torch.equal(first.images[0], second.images[0])  # new episodes, not a restart
    assert torch.equal(second.images, resumed.images)
    assert torch.equal(second.actions, resumed.actions)


def test_init_from_starts_a_run_from_a_checkpoints_network(tiny_run, tmp_path):
    root, config = tiny_run
    source = root / "full" / "last.safetensors"
    run = dataclasses.replace(config, total_env_steps=18, group_size=2)
    result = train_policy(run, tmp_path / "run", progress=False, init_from=source)
    assert result["init"] == {"kind": "checkpoint", "path": str(source),
                              "sha256": file_sha256(source), "update": 3,
                              "source_init": {"kind": "none"}}
    trained, meta = read_policy(tmp_path / "run" / "last.safetensors")
    assert meta["init"] == result["init"] and meta["update"] == 1
    start = read_policy(source)[0]
    assert any(not torch.equal(start[k], trained[k]) for k in start if k.startswith("model."))
    # the warm start stays beside the trained policy: the source's network at update 0
    kept, kept_meta = read_policy(tmp_path / "run" / "init.safetensors")
    assert kept_meta["update"] == 0 and kept_meta["init"] == result["init"]
    assert all(torch.equal(start[k], kept[k]) for k in start if k.startswith("model."))
    assert not any(k.startswith("optim.") for k in kept)
    assert not (root / "full" / "init.safetensors").exists()  # no warm start, no init file
    with pytest.raises(ConfigError, match="started with --init checkpoint"):
        train_policy(run, tmp_path / "run", resume=True, progress=False, init="bc-fixation")
    with pytest.raises(ConfigError, match="another architecture"):
        train_policy(dataclasses.replace(run, hidden=8), tmp_path / "other", progress=False,
                     init_from=source)
    with pytest.raises(ConfigError, match="cannot be combined"):
        train_policy(run, tmp_path / "other", progress=False, init="bc-fixation",
                     init_from=source)


def test_init_from_loads_the_source_weights_at_update_zero(tiny_run, tmp_path, monkeypatch):
    root, config = tiny_run
    source = root / "full" / "last.safetensors"

    def stop(*args, **kwargs):
        raise KeyboardInterrupt  # after the update-0 checkpoint, before PPO moves anything

    monkeypatch.setattr(ppo, "ppo_update", stop)
    with pytest.raises(KeyboardInterrupt):
        train_policy(config, tmp_path / "run", progress=False, init_from=source)
    start, _ = read_policy(source)
    saved, meta = read_policy(tmp_path / "run" / "last.safetensors")
    assert meta["update"] == 0
    assert all(torch.equal(start[k], saved[k]) for k in start if k.startswith("model."))


def test_trained_policy_is_an_agent(tiny_run):
    from evar.agents import make_agent, run_episodes
    from evar.agents.learned import OursAgent
    from evar.world.episodes.sampling import make_episodes

    root, _ = tiny_run
    checkpoint = root / "full" / "last.safetensors"
    agent = make_agent("ours", checkpoint=checkpoint)
    assert not agent.stochastic  # greedy by default: one rollout stands for every seed
    episodes = make_episodes("val", count=2, apartments=1, seed=1, progress=False)
    rollout = run_episodes(episodes, agent, height=64, width=80, seed=3)
    other_seed = run_episodes(episodes, agent, height=64, width=80, seed=4)
    assert np.array_equal(rollout.actions, other_seed.actions)
    assert ((rollout.actions >= 0) & (rollout.actions < 5)).all()
    sampled = OursAgent(checkpoint, greedy=False)
    assert sampled.stochastic
    draws = run_episodes(episodes, sampled, height=64, width=80, seed=3)
    again = run_episodes(episodes, sampled, height=64, width=80, seed=3)
    assert np.array_equal(draws.actions, again.actions)
    assert not np.array_equal(draws.actions, run_episodes(episodes, sampled, height=64,
                                                          width=80, seed=4).actions)


@pytest.mark.parametrize("change,message", [
    ({"reward": "accuracy"}, "reward must be one of uncertainty, binary"),
    ({"vector": "threads"}, "vector must be async or sync"),
    ({"minibatches": 9}, "minibatches must not exceed"),
    ({"policy_width": 70}, "multiples of 16"),
    ({"policy_height": 48}, "height 256 must be a whole multiple of policy_height 48"),
    ({"lr": float("inf")}, "PPOConfig.lr must be float"),
    ({"critic_warmup_updates": -1}, "critic_warmup_updates"),
    ({"group_size": 3}, "group_size \\(3\\) must divide num_envs"),
    ({"group_size": 0}, "group_size"),
])
def test_bad_config(change, message):
    with pytest.raises(ConfigError, match=message):
        PPOConfig(**({"num_envs": 2, "episodes_per_rollout": 2} | change))


def test_two_ranks_end_identical(tiny_run, tmp_path):
    """torchrun with 2 processes (gloo) for 2 updates: the run checks that the ranks'
    parameters and BatchNorm statistics agree at the end, and exits 0."""
    from dataclasses import asdict

    import yaml

    _, config = tiny_run
    path = tmp_path / "c.yaml"
    path.write_text(yaml.safe_dump(asdict(config) | {"total_env_steps": 72}))
    env = os.environ | {"OMP_NUM_THREADS": "1", "EVAR_COMPILE": "off"}
    result = subprocess.run([sys.executable, "-m", "torch.distributed.run", "--nproc_per_node",
                             "2", "-m", "evar.cli.main", "policy", "train", "--config",
                             str(path), "--out", str(tmp_path / "run")], cwd=REPO, env=env,
                            capture_output=True, text=True, timeout=600)
    assert result.returncode == 0, result.stderr[-2000:]
    meta = read_policy(tmp_path / "run" / "last.safetensors")[1]
    assert meta["update"] == 2 and meta["env_steps"] == 72  # 2 ranks x 2 envs x 9 steps x 2


def test_curves_plots_runs_and_prints_their_last_validation(tiny_run, tmp_path, capsys):
    from evar.cli.main import main

    root, config = tiny_run
    full = root / "full"
    if not (full / "last.safetensors").exists():
        train_policy(config, full, validate=validation(config), progress=False)
    png = tmp_path / "curves.png"
    assert main(["policy", "curves", str(full), str(full / "last.safetensors"),
                 "--out", str(png)]) == 0
    assert png.read_bytes().startswith(b"\x89PNG")
    history = read_policy(full / "last.safetensors")[1]["history"]
    best = ppo.best_validation(history)
    rows = [line for line in capsys.readouterr().out.splitlines() if line.startswith("| full")]
    assert len(rows) == 1 and f"| 54 (update 3) | none | {history[-1]['top1']:.1f} |" in rows[0]
    assert rows[0].endswith(f"| {best['top1']:.1f} ({best['update']}) |")
    assert main(["policy", "curves", str(tmp_path / "nothing"), "--out", str(png)]) != 0
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "nothing" in err[0]


def test_export_keeps_the_policy_and_its_record_without_adam(tiny_run, tmp_path, capsys):
    from evar.agents.ppo import load_policy
    from evar.cli.main import main

    root, config = tiny_run
    full = root / "full"
    if not (full / "last.safetensors").exists():
        train_policy(config, full, validate=validation(config), progress=False)
    source, meta = read_policy(full / "last.safetensors")
    half, exact = tmp_path / "half.safetensors", tmp_path / "fp32.safetensors"
    assert main(["policy", "export", "--checkpoint", str(full / "last.safetensors"),
                 "--out", str(half)]) == 0
    assert main(["policy", "export", "--checkpoint", str(full / "last.safetensors"),
                 "--out", str(exact), "--fp32"]) == 0
    for path in (half, exact):
        tensors, exported = read_policy(path)
        assert not any(k.startswith("optim.") for k in tensors)
        assert {k: exported[k] for k in ("config", "history", "returns", "init", "update",
                                         "env_steps", "recognizer_sha256", "precision")} \
            == {k: meta[k] for k in ("config", "history", "returns", "init", "update",
                                     "env_steps", "recognizer_sha256", "precision")}
    weights = {k: v for k, v in source.items() if k.startswith("model.")}
    exact_tensors = read_policy(exact)[0]
    assert all(torch.equal(exact_tensors[k], v) for k, v in weights.items())
    half_tensors = read_policy(half)[0]
    assert all(half_tensors[k].dtype == torch.float16 for k, v in weights.items()
               if v.is_floating_point() and v.abs().max() <= FP16_MAX)
    assert half.stat().st_size < exact.stat().st_size
    net = load_policy(half)[0]  # loads back as fp32 weights within fp16 rounding
    for name, value in net.state_dict().items():
        expected = weights[f"model.{name}"]
        torch.testing.assert_close(value, expected.float() if value.is_floating_point()
                                   else expected, atol=1e-2, rtol=1e-3)
    capsys.readouterr()
    assert main(["policy", "export", "--checkpoint", str(tmp_path / "none.safetensors"),
                 "--out", str(tmp_path / "x.safetensors")]) != 0
    assert capsys.readouterr().err.count("\n") == 1
    assert not (tmp_path / "x.safetensors").exists()


def test_export_keeps_a_batchnorm_variance_beyond_fp16_at_fp32(tiny_run, tmp_path):
    """A running variance above fp16's largest value (65504) would become inf and silence
    its channel: the export keeps that tensor at fp32, so the policy acts as trained."""
    _, config = tiny_run
    torch.manual_seed(0)
    net = PolicyNetwork(config.policy_config())
    bn = net.encoder[1]
    with torch.no_grad():
        bn.running_var.fill_(1e5)
        bn.running_mean.fill_(50.0)
    path = ppo.save_policy(tmp_path / "p.safetensors", net, config=config, update=0,
                           env_steps=0, history=[], recognizer_sha256="", half=True)
    tensors = read_policy(path)[0]
    assert tensors["model.encoder.1.running_var"].dtype == torch.float32
    assert tensors["model.encoder.1.running_mean"].dtype == torch.float16
    assert all(torch.isfinite(v).all() for v in tensors.values() if v.is_floating_point())
    loaded = ppo.load_policy(path)[0]
    images = torch.rand(4, 7, config.policy_height, config.policy_width) * 255
    net.eval()
    with torch.no_grad():  # an inf variance would leave only BatchNorm's bias
        torch.testing.assert_close(loaded.encode(images), net.encode(images), atol=2e-2,
                                   rtol=2e-2)


def test_the_shipped_config_is_bc_fit_with_only_its_documented_changes():
    from dataclasses import asdict

    from evar.data import shipped_file

    bc_fit = asdict(ppo.load_ppo_config(shipped_file("configs/policy/bc-fit.yaml")))
    shipped = asdict(ppo.load_ppo_config(shipped_file("configs/policy/default.yaml")))
    assert {k: v for k, v in shipped.items() if bc_fit[k] != v} == {
        "refresh_batchnorm": False, "entropy_coef": 0.0, "critic_warmup_updates": 25,
        "total_env_steps": 14400}


def test_shipped_policies_share_the_committed_config_and_the_shipped_recognizer():
    from dataclasses import asdict

    from evar.agents import make_agent, run_episodes
    from evar.data import recognizer_checkpoint, shipped_file, split_file
    from evar.world.episodes.records import load_episodes

    committed = asdict(ppo.load_ppo_config(shipped_file("configs/policy/default.yaml")))
    recognizer = file_sha256(recognizer_checkpoint("evidential"))
    for agent, reward in (("ours", "uncertainty"), ("ours-binary", "binary")):
        tensors, meta = read_policy(shipped_file(f"checkpoints/policy-{reward}.safetensors"))
        shipped = asdict(ppo.PPOConfig(**meta["config"]))
        assert shipped | {"reward": committed["reward"]} == committed  # only --reward
        assert meta["config"]["reward"] == reward
        assert meta["recognizer_sha256"] == recognizer
        # the policy stage ships each run's best validation (100 val episodes in training)
        assert 0 < meta["update"] == ppo.best_validation(meta["history"])["update"]
        assert meta["env_steps"] <= committed["total_env_steps"]
        assert meta["init"]["kind"] == "bc-fixation"  # the arm chosen on val
        # fp16, except a tensor beyond fp16's range (kept fp32 so that it stays finite)
        assert all(t.dtype == torch.int64 or t.dtype == torch.float16
                   or (t.dtype == torch.float32 and t.abs().max() > FP16_MAX)
                   for t in tensors.values())
        assert all(torch.isfinite(t).all() for t in tensors.values())
        policy = make_agent(agent)
        assert not policy.stochastic
        episodes = load_episodes(split_file("val"))[:1]
        rollout = run_episodes(episodes, policy, height=256, width=320, seed=0)
        assert rollout.actions.shape == (1, 9)


def test_fused_reward_by_hand():
    """ds of (0.6, 0.2 | u 0.2) and (0.5, 0.1 | u 0.4): numerators 0.64, 0.12, u 0.08 of a
    mass 0.84, so b = (0.7619, 0.1429), and the reward is the true class's rise."""
    fused = Opinion(torch.tensor([[0.6, 0.2], [0.6, 0.2]], dtype=torch.float64),
                    torch.tensor([0.2, 0.2], dtype=torch.float64))
    view = Opinion(torch.tensor([[0.5, 0.1], [0.5, 0.1]], dtype=torch.float64),
                   torch.tensor([0.4, 0.4], dtype=torch.float64))
    gain, new = fused_gain(fused, view, np.array([0, 1]))
    np.testing.assert_allclose(new.belief[0].numpy(), [0.64 / 0.84, 0.12 / 0.84])
    np.testing.assert_allclose(new.uncertainty.numpy(), [0.08 / 0.84] * 2)
    np.testing.assert_allclose(gain, [0.64 / 0.84 - 0.6, 0.12 / 0.84 - 0.2], rtol=1e-6)
    assert gain.dtype == np.float32
    with pytest.raises(ValueError, match="fused_gain"):
        step_reward(view.belief.numpy(), np.array([0, 1]), "fused")


@settings(max_examples=30)
@given(st.integers(0, 2**31 - 1), st.integers(2, 10))
def test_fused_rewards_sum_to_the_final_fused_belief_less_the_first_views(seed, steps):
    """Telescoping: an episode's fused rewards add up to fuse(views, "ds")'s b_y at T minus
    the first view's, which no action changes."""
    torch.manual_seed(seed)
    masses = torch.distributions.Dirichlet(torch.ones(5)).sample((steps, 3)).double()
    belief, unc = masses[..., :4], masses[..., 4]
    labels = np.array([0, 2, 3])
    fused, total = Opinion(belief[0], unc[0]), np.zeros(3)
    for t in range(1, steps):
        gain, fused = fused_gain(fused, Opinion(belief[t], unc[t]), labels)
        total += gain
    final = fuse(belief, unc, "ds").belief[np.arange(3), labels].numpy()
    np.testing.assert_allclose(total, final - belief[0].numpy()[np.arange(3), labels],
                               atol=1e-5)


class _ScriptedVectorEnv(gym.vector.VectorEnv):
    """Two environments whose views carry the step number; both end after step 2 and are
    reset by the next step (gymnasium's next-step autoreset)."""

    def __init__(self) -> None:
        self.num_envs, self._t = 2, 0

    def _obs(self) -> dict[str, np.ndarray]:
        return {"rgb": np.full((2, 1, 1, 3), self._t), "query_box": np.zeros((2, 4))}

    def reset(self, **kwargs):
        self._t = 0
        return self._obs(), {"target_category_index": np.array([0, 1])}

    def step(self, actions):
        self._t += 1
        ended = np.full(2, self._t == 2)
        return (self._obs(), np.zeros(2), ended, np.zeros(2, bool),
                {"target_category_index": np.array([0, 1])})


class _ScriptedPredictor:
    """View t's opinion: (0.5, 0.1 | u 0.4) after the first view's (0.6, 0.2 | u 0.2)."""

    def __call__(self, images, boxes):
        first = images[0, 0, 0, 0] in (0, 3)  # step 3 is the new episode's first view
        belief = [0.6, 0.2] if first else [0.5, 0.1]
        return {"belief": np.array([belief] * 2, np.float32),
                "uncertainty": np.full(2, 0.2 if first else 0.4, np.float32)}


def test_fused_reward_restarts_with_each_episode():
    env = RecognitionReward(_ScriptedVectorEnv(), _ScriptedPredictor(), "fused")
    env.reset()
    _, second, *_ = env.step(np.zeros(2))
    np.testing.assert_allclose(second, [0.64 / 0.84 - 0.6, 0.12 / 0.84 - 0.2], rtol=1e-6)
    env.step(np.zeros(2))  # the last step of the episode
    _, reset_step, *_ = env.step(np.zeros(2))  # only resets: no reward, the new first view
    np.testing.assert_array_equal(reset_step, [0.0, 0.0])
    np.testing.assert_allclose(env._fused.belief.numpy(), [[0.6, 0.2]] * 2, rtol=1e-6)


def test_the_cli_offers_every_reward(capsys):
    """`evar policy train --reward` takes each of REWARDS (its choices are spelled out so
    that --help does not import the trainer) and nothing else."""
    from evar.agents.rewards import REWARDS
    from evar.cli.main import build_parser

    def parse(reward: str):
        return build_parser().parse_args(["policy", "train", "--config", "c.yaml", "--out",
                                          "run", "--reward", reward])

    assert [parse(reward).reward for reward in REWARDS] == list(REWARDS)
    with pytest.raises(SystemExit):
        parse("accuracy")
    assert "'uncertainty', 'binary', 'fused'" in capsys.readouterr().err


def test_collect_with_the_fused_reward(tiny_run):
    """The same walk as the per-view reward (rewards do not steer sampling here), paid by
    the fused belief's rise: each episode's return lies in [-1, 1] and differs from the
    per-view one."""
    _, config = tiny_run
    rollouts = {}
    for reward in ("uncertainty", "fused"):
        run = dataclasses.replace(config, reward=reward)
        env = ppo.make_training_env(run, rank=0)
        try:
            torch.manual_seed(0)
            rollouts[reward] = ppo.collect(env, PolicyNetwork(run.policy_config()), run, 5)
        finally:
            env.close()
    per_view, fused = rollouts["uncertainty"], rollouts["fused"]
    assert torch.equal(per_view.actions, fused.actions)
    np.testing.assert_array_equal(per_view.belief_true, fused.belief_true)
    returns = fused.rewards.sum(axis=0)
    assert np.all(np.abs(returns) <= 1 + 1e-6) and not np.allclose(fused.rewards,
                                                                    per_view.rewards)
