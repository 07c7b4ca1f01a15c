"""``evar bench policy``: env-steps per second of PPO training, and of its learner alone next
to sb3-contrib's RecurrentPPO on the same environment.

(a) The whole training loop (collection, the recognizer's reward and PPO updates) with 1 and 2
processes (DD-PPO over gloo), its environments as the config runs them (by default one
subprocess each, the recognizer scoring one step's views while the next step renders).
(b) The learner alone: the same environments, in-process, and policy input with a zero reward
instead of the recognizer, beside sb3-contrib's ``RecurrentPPO`` (``MultiInputLstmPolicy``,
in-process ``DummyVecEnv``) given the same observation (the policy's 7-channel 64x80 input as
an image, and its frame change where the policy has one), the same number of environments,
rollout length and number of steps; and once more with sb3's policy shaped like ours (the
paper's encoder as its features extractor, one recurrent layer shared by actor and critic),
so that the learners are compared on the same network. sb3-contrib is a development
dependency (the ``dev`` extra); the library never imports it.
"""

from __future__ import annotations

import dataclasses
import os
import time
from queue import Empty
from typing import Any

import gymnasium as gym
import numpy as np
import torch

from evar.agents.policy_net import frame_changes, make_optimizer, policy_inputs
from evar.agents.ppo import (
    PPOConfig,
    collect,
    make_training_env,
    ppo_update,
    walk_seeds,
)
from evar.agents.rewards import RecognitionReward
from evar.bench.machine import cpu_model
from evar.errors import EvarError
from evar.recognition.precision import native_bf16


class _ZeroPredictor:
    """A recognizer stand-in: vacuous opinions (reward 0), at no cost."""

    def __init__(self, num_classes: int = 27) -> None:
        self.num_classes = num_classes

    def __call__(self, images: np.ndarray, boxes: np.ndarray) -> dict[str, np.ndarray]:
        count = len(images)
        return {"belief": np.zeros((count, self.num_classes), np.float32),
                "uncertainty": np.ones(count, np.float32)}


def learner(config: PPOConfig, rank: int = 0, *, learner_only: bool = False
            ) -> tuple[Any, Any, torch.optim.Optimizer]:
    """A fresh (environment, policy, optimizer) as training starts them for ``rank``; with
    ``learner_only`` the environment's reward is :class:`_ZeroPredictor`'s, not the
    recognizer's. The caller closes the environment."""
    from evar.agents.policy_net import PolicyNetwork

    env = make_training_env(config, rank)
    if learner_only:
        env = RecognitionReward(env.env, _ZeroPredictor(), config.reward)  # type: ignore
    net = PolicyNetwork(config.policy_config())
    return env, net, make_optimizer(net, config.lr, config.adam_eps)


def _loop_rate(config: PPOConfig, updates: int, rank: int = 0, world: int = 1, *,
               learner_only: bool = False) -> float:
    """Env-steps per second (this rank's) of ``updates`` collect + update rounds, after a
    warm-up round (recognizer compilation, apartment builds)."""
    env, net, optimizer = learner(config, rank, learner_only=learner_only)
    try:
        for update in range(updates + 1):
            if update == 1:
                start = time.perf_counter()
            restart = (walk_seeds(config, rank), 0) if update == 0 else None
            rollout = collect(env, net, config, seed=update, restart=restart)
            ppo_update(net, optimizer, rollout, config, update, world)
        elapsed = time.perf_counter() - start
    finally:
        env.close()
    return updates * config.steps_per_update / elapsed


def _rank(rank: int, port: int, config: PPOConfig, updates: int, queue: Any) -> None:
    os.environ.update(MASTER_ADDR="127.0.0.1", MASTER_PORT=str(port), RANK=str(rank),
                      WORLD_SIZE="2")
    torch.set_num_threads(1)
    torch.distributed.init_process_group("gloo")
    try:
        queue.put(_loop_rate(config, updates, rank, 2))
    finally:
        torch.distributed.destroy_process_group()


def _two_processes(config: PPOConfig, updates: int) -> float:
    """Env-steps per second of the training loop over 2 DD-PPO processes (all ranks)."""
    import multiprocessing
    import socket

    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        port = probe.getsockname()[1]
    context = multiprocessing.get_context("spawn")
    queue = context.Queue()
    procs = [context.Process(target=_rank, args=(r, port, config, updates, queue))
             for r in range(2)]
    for proc in procs:
        proc.start()
    rates: list[float] = []
    try:
        while len(rates) < len(procs):
            try:
                rates.append(queue.get(timeout=5))
            except Empty:  # a rank that died never reports: stop waiting for it
                failed = [proc.exitcode for proc in procs if proc.exitcode not in (None, 0)]
                if failed:
                    raise EvarError(f"a rank of the 2-process measurement exited with code "
                                    f"{failed[0]}") from None
    finally:
        for proc in procs:
            if proc.is_alive() and len(rates) < len(procs):
                proc.terminate()
            proc.join()
    return float(sum(rates))


class PolicyObservation(gym.ObservationWrapper):
    """The policy's own input as observations for another library's learner: ``image``
    uint8[h, w, 7] (first view, current view, query mask) and, where the policy has
    ``frame_change``, ``change`` float32[1] (:func:`~evar.agents.policy_net.frame_changes`)."""

    def __init__(self, env: gym.Env, config: PPOConfig) -> None:
        super().__init__(env)
        self.policy = config.policy_config()
        self.first: np.ndarray | None = None
        self.last_view: torch.Tensor | None = None
        spaces: dict[str, gym.Space] = {"image": gym.spaces.Box(
            0, 255, (self.policy.height, self.policy.width, 7), np.uint8)}
        if self.policy.frame_change:
            spaces["change"] = gym.spaces.Box(0, np.inf, (1,), np.float32)
        self.observation_space = gym.spaces.Dict(spaces)

    def reset(self, **kwargs: Any) -> tuple[Any, dict[str, Any]]:
        """Remember the first view."""
        obs, info = self.env.reset(**kwargs)
        self.first, self.last_view = obs["rgb"].copy(), None
        return self.observation(obs), info

    def observation(self, observation: dict[str, Any]) -> dict[str, np.ndarray]:
        """The 7 channels, scaled back to uint8 (and the frame change)."""
        assert self.first is not None
        x = policy_inputs(self.first[None], observation["rgb"][None],
                          observation["query_box"][None], self.policy)
        out = {"image": (x[0].permute(1, 2, 0).numpy() * 255).round().astype(np.uint8)}
        if self.policy.frame_change:
            view = x[:, 3:6]
            start = torch.tensor([[self.last_view is None]])
            out["change"] = frame_changes(view[None], start, self.last_view)[0].numpy()
            self.last_view = view
        return out


def _paper_encoder_kwargs(config: PPOConfig) -> dict[str, Any]:
    """sb3 ``policy_kwargs`` that give RecurrentPPO our network's shape: the paper's encoder
    (:class:`~evar.agents.policy_net.PolicyEncoder`, at our precision) as its features
    extractor with our extra features appended, one recurrent layer of our hidden size shared
    by actor and critic (sb3's LSTM where ours is a GRU; sb3 detaches the critic's gradient
    from it), and linear heads. sb3 trains the encoder in train mode (BatchNorm on batch
    statistics, which include its recurrent minibatches' padding), where ours learns on the
    running statistics it acts with."""
    from stable_baselines3.common.torch_layers import BaseFeaturesExtractor

    from evar.agents.policy_net import PolicyEncoder, mask_extent
    from evar.recognition.precision import default_bf16

    policy = config.policy_config()
    bf16 = default_bf16()

    class PaperEncoder(BaseFeaturesExtractor):
        """The paper's encoder on sb3's (normalised, channels-first) ``image``."""

        def __init__(self, observation_space: gym.spaces.Dict) -> None:
            size = policy.channels * (policy.height // 16) * (policy.width // 16)
            super().__init__(observation_space,
                             size + 4 * policy.box_features + policy.frame_change)
            # plain-layout weights: sb3's orthogonal initialisation needs them
            self.encoder = PolicyEncoder(policy.channels).to(
                memory_format=torch.contiguous_format)

        def forward(self, observations: dict[str, torch.Tensor]) -> torch.Tensor:
            image = observations["image"]
            with torch.autocast("cpu", dtype=torch.bfloat16, enabled=bf16):
                features = self.encoder(image.contiguous(memory_format=torch.channels_last))
            parts = [features.float()]
            if policy.box_features:
                parts.append(mask_extent(image[:, 6]))
            if policy.frame_change:
                parts.append(observations["change"])
            return torch.cat(parts, dim=-1)

    return {"features_extractor_class": PaperEncoder, "lstm_hidden_size": policy.hidden,
            "shared_lstm": True, "enable_critic_lstm": False,
            "net_arch": {"pi": [], "vf": []}}


def _sb3_rate(config: PPOConfig, updates: int, *, paper_encoder: bool = False) -> float:
    """Env-steps per second of sb3-contrib's RecurrentPPO on the same env and input: its
    default ``MultiInputLstmPolicy`` (NatureCNN, separate actor and critic LSTMs), or with
    ``paper_encoder`` the same policy shaped like ours (:func:`_paper_encoder_kwargs`)."""
    from sb3_contrib import RecurrentPPO
    from stable_baselines3.common.logger import Logger
    from stable_baselines3.common.vec_env import DummyVecEnv

    from evar.world.env import make_env

    seed = config.seed * 1000

    def factory(i: int) -> Any:
        return lambda: PolicyObservation(make_env(split="train", height=config.height,
                                                  width=config.width, seed=seed + i), config)

    vec = DummyVecEnv([factory(i) for i in range(config.num_envs)])
    steps = config.episodes_per_rollout * 9
    model = RecurrentPPO("MultiInputLstmPolicy", vec, n_steps=steps,
                         batch_size=steps * config.num_envs // config.minibatches,
                         n_epochs=config.epochs, learning_rate=config.lr, gamma=config.gamma,
                         gae_lambda=config.gae_lambda, clip_range=config.clip,
                         ent_coef=config.entropy_coef, vf_coef=config.value_coef,
                         policy_kwargs=_paper_encoder_kwargs(config) if paper_encoder else None,
                         device="cpu", seed=config.seed, verbose=0)
    model.set_logger(Logger(folder=None, output_formats=[]))  # no /tmp/SB3-<date> folder
    model.learn(steps * config.num_envs)  # warm-up
    start = time.perf_counter()
    model.learn(steps * config.num_envs * updates, reset_num_timesteps=False)
    elapsed = time.perf_counter() - start
    vec.close()
    return updates * steps * config.num_envs / elapsed


def bench_policy(config: PPOConfig, *, updates: int = 8, two_processes: bool = True
                 ) -> dict[str, Any]:
    """The rates of the module docstring for ``config``: the training loop with the config's
    environments (``vector``: by default one subprocess per environment, as training runs);
    the learner alone and sb3-contrib with in-process environments (sb3's ``DummyVecEnv``),
    so that both learners step the same environments the same way. Every timed update is a
    full PPO update (a config's critic warm-up belongs to training's loop, not to
    :func:`ppo_update`)."""
    in_process = dataclasses.replace(config, vector="sync")
    result: dict[str, Any] = {
        "benchmark": "policy", "cpu": cpu_model(), "bf16_native": native_bf16(),
        "num_envs": config.num_envs, "vector": config.vector,
        "rollout_steps": config.episodes_per_rollout * 9,
        "height": config.height, "width": config.width,
        "policy_input": [config.policy_height, config.policy_width], "updates": updates,
        "env_steps_per_s": _loop_rate(config, updates),
    }
    if two_processes:
        result["env_steps_per_s_2proc"] = _two_processes(config, updates)
    result["learner_steps_per_s"] = _loop_rate(in_process, updates, learner_only=True)
    result["sb3_env_steps_per_s"] = _sb3_rate(in_process, updates)
    result["sb3_paper_encoder_env_steps_per_s"] = _sb3_rate(in_process, updates,
                                                            paper_encoder=True)
    for key, sb3 in (("learner_ratio_to_sb3", "sb3_env_steps_per_s"),
                     ("learner_ratio_to_sb3_paper_encoder", "sb3_paper_encoder_env_steps_per_s")):
        result[key] = result["learner_steps_per_s"] / result[sb3]
    return result


def format_policy(result: dict[str, Any]) -> str:
    """Text summary of :func:`bench_policy`."""
    lines = [f"policy bench, {result['cpu']}, native bf16: "
             f"{'yes' if result['bf16_native'] else 'no'}; {result['num_envs']} envs, "
             f"{result['rollout_steps']} steps per rollout, {result['height']}x"
             f"{result['width']} frames, policy input {result['policy_input'][0]}x"
             f"{result['policy_input'][1]}",
             f"  training loop ({result['vector']} envs; collection + recognizer reward + "
             "updates): "
             f"{result['env_steps_per_s']:.1f} env-steps/s in 1 process"
             + (f", {result['env_steps_per_s_2proc']:.1f} in 2"
                if "env_steps_per_s_2proc" in result else ""),
             f"  learner alone (zero reward, in-process envs): "
             f"{result['learner_steps_per_s']:.1f} /s; "
             f"sb3-contrib RecurrentPPO on the same env: {result['sb3_env_steps_per_s']:.1f} /s "
             f"(ratio {result['learner_ratio_to_sb3']:.2f}); with the paper's encoder "
             f"and one shared recurrent layer: "
             f"{result['sb3_paper_encoder_env_steps_per_s']:.1f} /s "
             f"(ratio {result['learner_ratio_to_sb3_paper_encoder']:.2f})"]
    return "\n".join(lines)
