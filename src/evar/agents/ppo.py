"""Uncertainty-aware PPO: the paper's policy trained with a frozen recognizer's reward.

One readable module, in the spirit of CleanRL's ``ppo_atari_lstm.py``: :class:`PPOConfig`,
the pure :func:`compute_gae`, a rollout of whole episodes from a ``gymnasium`` vector env
wrapped in :class:`~evar.agents.rewards.RecognitionReward`, recurrent minibatches of whole
episodes (each starting from a zero hidden state, as every episode does), atomic safetensors
checkpoints that resume identically, TensorBoard logs, and DD-PPO-style data parallelism
under ``torchrun`` (each rank collects its own rollouts; gradients and BatchNorm statistics
are averaged across ranks, over gloo: the learner runs on the CPU).

Every episode lasts T = 10 observations (9 actions), so the N environments of a rank stay in
lockstep: an update collects ``episodes_per_rollout`` rounds of N episodes. The env
terminates at T, so nothing is bootstrapped past it. The environments' episode walks are
seeded once, at the start of a run (a resumed run fast-forwards them past the episodes
already trained on); each update seeds the action sampler and the minibatch order from
(seed, rank, update). That is what makes a resumed run continue exactly as the
uninterrupted one, on a machine whose policy encoder runs at the same precision: the
checkpoint records it (``bf16`` or ``fp32``, :attr:`PolicyNetwork.precision`) and a resume
at the other one is refused (``$EVAR_BF16`` chooses it).
"""

from __future__ import annotations

import json
import time
import zlib
from collections.abc import Callable
from contextlib import ExitStack
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import torch
import torch.distributed as dist
from torch.utils.tensorboard import SummaryWriter
from tqdm import tqdm

from evar import __version__
from evar.agents.policy_net import (
    START_ACTION,
    PolicyConfig,
    PolicyNetwork,
    make_optimizer,
    policy_inputs,
    pool_views,
)
from evar.agents.rewards import REWARDS, RecognitionReward, known_targets
from evar.configfile import load_yaml_config
from evar.data import recorded_file
from evar.distributed import rank_and_world
from evar.errors import (
    ConfigError,
    DataFileError,
    EvarError,
    check_field_types,
    require_fields,
)
from evar.evidence import answers
from evar.fileio import (
    atomic_write_bytes,
    atomic_write_json,
    file_sha256,
    half_where_it_fits,
    read_safetensors,
    safetensors_bytes,
)
from evar.interrupts import deferred_interrupts
from evar.task import EPISODE_STEPS, GENERATOR_VERSION, TEST_SPLITS

if TYPE_CHECKING:
    from evar.recognition.model import QueryBoxRecognizer
    from evar.world.episodes.records import Episode

FORMAT = "evar-policy-1"
LAST = "last.safetensors"
BEST = "best.safetensors"
"""The checkpoint of PPO's validation with the highest val top-1 so far (ties: the higher
final belief in the true class; the first such). The initialisation's validation (update 0)
is in the history but never the best: a shipped policy is one PPO trained."""
INIT = "init.safetensors"
"""The warm start PPO began from (``bc-*`` or ``init_from``), at update 0 without Adam's
state; it stays after PPO moves on, to evaluate it or to start other runs from it."""
INITS: tuple[str, ...] = ("none", "bc-fixation", "bc-oracle", "bc-confident")
"""How a new run initialises its policy: at random, or by behaviour cloning a teacher
(:mod:`evar.agents.imitation`): the fixation heuristic or a look-ahead teacher
(:mod:`evar.agents.lookahead`)."""


@dataclass(frozen=True)
class PPOConfig:
    """A policy training run. The paper's settings are the defaults where it gives them.

    Attributes:
        total_env_steps: the budget, in environment steps over all ranks (not minutes, so a
            run on another CPU trains the same amount).
        num_envs: environments per rank (a ``gymnasium`` vector env).
        vector: ``async`` (one subprocess per environment) or ``sync`` (in this process).
        episodes_per_rollout: rounds of ``num_envs`` episodes collected per update.
        epochs: passes over each rollout.
        minibatches: minibatches of whole episodes per epoch.
        lr: Adam learning rate (paper 2.5e-5).
        adam_eps: Adam epsilon (paper 5e-5).
        gamma: discount (paper 0.99).
        gae_lambda: GAE's tau (paper 0.95).
        clip: PPO's ratio clip (0.2).
        policy_coef, value_coef, entropy_coef: loss weights (paper 1 / 0.5 / 0.01).
        max_grad_norm: gradient clipping norm.
        height, width: the environment's render size (the recognizer's resolution).
        policy_height, policy_width, channels, action_embedding, hidden, box_features,
            frame_change: the :class:`~evar.agents.policy_net.PolicyConfig`.
        recognizer: the frozen recognizer's checkpoint (the reward's source).
        reward: ``uncertainty`` (r = b_y of the new view), ``binary`` (1 when its top class
            is right) or ``fused`` (the rise of the ds-fused b_y; not in the paper).
        compile: ``torch.compile`` the recognizer (``auto``, ``on``, ``off``).
        val_episodes: split name or file validated on every ``eval_every`` updates.
        val_limit: validation episodes (N spread evenly over the file, so over its
            apartments: :func:`validation_subset`; never the test split).
        eval_every, checkpoint_every, log_every: in updates.
        seed: the run's seed.
        threads: torch threads per rank (0: torch's default).
        bc_episodes: with ``--init bc-fixation``, training-pool episodes (whole apartments,
            seeded by ``seed``) rolled out by the fixation heuristic for behaviour cloning.
        bc_epochs: passes of behaviour cloning over those episodes.
        bc_batch_episodes: episodes per behaviour-cloning minibatch.
        bc_lr: behaviour cloning's Adam learning rate (its eps is ``adam_eps``; PPO then
            starts a fresh Adam at ``lr``).
        dagger_rounds: DAgger rounds after cloning (0: cloning alone): the clone drives
            ``dagger_episodes`` further training episodes, the heuristic labels the states
            it reached, and ``dagger_epochs`` epochs train on all episodes gathered so far.
        critic_warmup_updates: the first updates of PPO train the critic head alone (value
            loss only, Adam at ``critic_warmup_lr``; the actor and the shared layers stay
            as they are), so that a cloned policy's first advantages do not come from an
            untrained critic (0: none, the paper's).
        critic_warmup_lr: the critic head's learning rate during the warm-up.
        group_size: environments per group (it divides ``num_envs``). A group's environments
            walk the same episodes (one walk seed) and sample their own actions; with more
            than one, each step's advantage is its reward-to-go minus the mean reward-to-go
            of the group's other episodes at the same step (a leave-one-out baseline, as in
            RLOO and GRPO; :func:`group_advantages`) instead of GAE, so that how hard an
            episode is cancels out of the gradient. These advantages are not standardised
            per minibatch (that would blow the small differences between near-identical
            plays up to full-size steps). The critic still trains. 1: GAE, the paper's.
        refresh_batchnorm: move the encoder's BatchNorm statistics once per update from the
            rollout's views (the default). Off, PPO keeps the initialisation's (a clone's,
            fitted on all its cloning episodes): a rollout holds a few apartments' views, and
            each refresh changes the policy by an amount no clip bounds.
    """

    total_env_steps: int = 40_000
    num_envs: int = 4
    vector: str = "async"
    episodes_per_rollout: int = 2
    epochs: int = 4
    minibatches: int = 2
    lr: float = 2.5e-5
    adam_eps: float = 5e-5
    gamma: float = 0.99
    gae_lambda: float = 0.95
    clip: float = 0.2
    policy_coef: float = 1.0
    value_coef: float = 0.5
    entropy_coef: float = 0.01
    max_grad_norm: float = 0.5
    height: int = 256
    width: int = 320
    policy_height: int = 64
    policy_width: int = 80
    channels: int = 32
    action_embedding: int = 16
    hidden: int = 256
    box_features: bool = False
    frame_change: bool = False
    recognizer: str = "checkpoints/recognizer-evidential.safetensors"
    reward: str = "uncertainty"
    compile: str = "auto"
    val_episodes: str = "val"
    val_limit: int = 100
    eval_every: int = 50
    checkpoint_every: int = 5
    log_every: int = 1
    seed: int = 0
    threads: int = 0
    bc_episodes: int = 1000
    bc_epochs: int = 10
    bc_batch_episodes: int = 16
    bc_lr: float = 3e-4
    dagger_rounds: int = 0
    dagger_episodes: int = 500
    dagger_epochs: int = 3
    critic_warmup_updates: int = 0
    critic_warmup_lr: float = 1e-3
    group_size: int = 1
    refresh_batchnorm: bool = True

    def __post_init__(self) -> None:
        check_field_types(self)
        require_fields(self, ("total_env_steps", "num_envs", "episodes_per_rollout", "epochs",
                              "minibatches", "height", "width", "val_limit", "eval_every",
                              "checkpoint_every", "log_every", "bc_episodes", "bc_epochs",
                              "bc_batch_episodes", "dagger_episodes", "dagger_epochs",
                              "group_size"),
                       at_least=1)
        require_fields(self, ("lr", "adam_eps", "clip", "max_grad_norm", "bc_lr",
                              "critic_warmup_lr"))
        require_fields(self, ("policy_coef", "value_coef", "entropy_coef", "seed", "threads",
                              "dagger_rounds", "critic_warmup_updates"), at_least=0)
        if not (0 <= self.gamma <= 1 and 0 <= self.gae_lambda <= 1):
            raise ConfigError("gamma and gae_lambda must be in [0, 1]")
        if self.vector not in ("async", "sync"):
            raise ConfigError(f"vector must be async or sync, got {self.vector!r}")
        if self.reward not in REWARDS:
            raise ConfigError(f"reward must be one of {', '.join(REWARDS)}, got "
                              f"{self.reward!r}")
        if self.minibatches > self.num_envs * self.episodes_per_rollout:
            raise ConfigError("minibatches must not exceed the episodes per rollout "
                              f"({self.num_envs * self.episodes_per_rollout})")
        if self.num_envs % self.group_size:
            raise ConfigError(f"group_size ({self.group_size}) must divide num_envs "
                              f"({self.num_envs})")
        self.policy_config()  # validates the architecture
        for frame, pooled in (("height", "policy_height"), ("width", "policy_width")):
            if getattr(self, frame) % getattr(self, pooled):
                raise ConfigError(f"{frame} {getattr(self, frame)} must be a whole multiple of "
                                  f"{pooled} {getattr(self, pooled)} (the policy's views are "
                                  "block averages of the frame)")

    def policy_config(self) -> PolicyConfig:
        """The network's architecture."""
        return PolicyConfig(self.policy_height, self.policy_width, self.channels,
                            self.action_embedding, self.hidden, self.box_features,
                            self.frame_change)

    @property
    def steps_per_update(self) -> int:
        """Environment steps one rank collects per update."""
        return self.num_envs * self.episodes_per_rollout * (EPISODE_STEPS - 1)


def load_ppo_config(path: str | Path, **overrides: Any) -> PPOConfig:
    """Read a YAML file into a :class:`PPOConfig` (see :func:`load_yaml_config`)."""
    return load_yaml_config(path, PPOConfig, **overrides)


def compute_gae(rewards: np.ndarray, values: np.ndarray, terminated: np.ndarray,
                last_value: np.ndarray, gamma: float, lam: float
                ) -> tuple[np.ndarray, np.ndarray]:
    """Generalised advantage estimates and returns of a rollout.

    Args:
        rewards, values: [S, N], the reward of step s and the critic's value of its state.
        terminated: [S, N], True where step s ended its episode (no bootstrap past it).
        last_value: [N], the value of the state after the last step (bootstrap when that
            step did not end its episode).
        gamma, lam: discount and GAE's lambda.

    Returns:
        ``(advantages, returns)``, both [S, N]; returns = advantages + values.
    """
    steps = len(rewards)
    advantages = np.zeros_like(values, dtype=np.float64)
    running = np.zeros(values.shape[1:], np.float64)
    for s in reversed(range(steps)):
        following = last_value if s == steps - 1 else values[s + 1]
        alive = 1.0 - terminated[s].astype(np.float64)
        delta = rewards[s] + gamma * following * alive - values[s]
        running = delta + gamma * lam * alive * running
        advantages[s] = running
    return advantages, advantages + values


def group_advantages(rewards: np.ndarray, group_size: int, gamma: float) -> np.ndarray:
    """Leave-one-out advantages of whole episodes played in groups.

    Args:
        rewards: [S, E], one whole episode per column; columns ``g * group_size`` to
            ``(g + 1) * group_size - 1`` are the same episode played ``group_size`` times.
        group_size: episodes per group (at least 2; it divides E).
        gamma: discount of the reward-to-go.

    Returns:
        [S, E]: the reward-to-go of step s minus the mean reward-to-go at step s of the
        group's other episodes.
    """
    if group_size < 2 or rewards.shape[1] % group_size:
        raise ValueError(f"group_size {group_size} must be at least 2 and divide the "
                         f"{rewards.shape[1]} episodes")
    episodes = rewards.shape[1]  # GAE with no critic and lambda 1 is the reward-to-go
    to_go, _ = compute_gae(rewards, np.zeros(rewards.shape), np.zeros(rewards.shape, bool),
                           np.zeros(episodes), gamma, 1.0)
    grouped = to_go.reshape(len(rewards), -1, group_size)
    others = (grouped.sum(-1, keepdims=True) - grouped) / (group_size - 1)
    return (grouped - others).reshape(to_go.shape)


@dataclass
class Rollout:
    """One update's experience of one rank, episodes on the second axis: ``images``
    [9, E, 7, h, w], ``previous``, ``actions`` [9, E] int64, ``logprobs``, ``values``,
    ``rewards`` [9, E] float32, ``terminated`` [9, E] bool, ``belief_true`` [10, E] (the
    recognizer's belief in the true class at each observation)."""

    images: torch.Tensor
    previous: torch.Tensor
    actions: torch.Tensor
    logprobs: torch.Tensor
    values: torch.Tensor
    rewards: np.ndarray
    terminated: np.ndarray
    belief_true: np.ndarray


def _update_seed(config: PPOConfig, rank: int, update: int) -> int:
    return int(np.random.SeedSequence([zlib.crc32(b"ppo"), config.seed, rank, update])
               .generate_state(1)[0])


def _score(env: RecognitionReward, views: dict[str, np.ndarray], labels: np.ndarray
           ) -> tuple[np.ndarray, np.ndarray]:
    """The rewards of the step that led to ``views`` and the belief in the true class."""
    rewards, opinion = env.score(views, labels)
    return rewards, opinion["belief"][np.arange(len(labels)), labels]


def collect(env: RecognitionReward, net: PolicyNetwork, config: PPOConfig, seed: int, *,
            restart: tuple[list[int], int] | None = None) -> Rollout:
    """``episodes_per_rollout`` rounds of episodes in every environment, actions sampled
    from the policy (BatchNorm on its running statistics) with a generator seeded by
    ``seed``.

    The environments' episode walks continue where the last rollout left them; with
    ``restart=(seeds, skip)`` they start anew from ``seeds`` (one per environment) and
    first skip ``skip`` episodes each (where a resumed run stopped). Each step's views are
    scored by the recognizer while the environments render the next step's.
    """
    net.eval()
    generator = torch.Generator().manual_seed(seed)
    policy = net.config
    rounds, n, steps = config.episodes_per_rollout, env.num_envs, EPISODE_STEPS - 1
    rewards = np.zeros((steps, rounds * n), np.float32)
    terminated = np.zeros((steps, rounds * n), bool)
    belief_true = np.zeros((EPISODE_STEPS, rounds * n), np.float32)
    keys = ("images", "previous", "actions", "logprobs", "values")
    buffers: dict[str, list[torch.Tensor]] = {key: [] for key in keys}
    for k in range(rounds):
        if k == 0 and restart is not None:
            obs, info = env.reset(seed=restart[0], options={"skip_episodes": restart[1]})
        else:
            obs, info = env.reset()
        labels = known_targets(info["target_category_index"])
        columns = slice(k * n, (k + 1) * n)
        belief_true[0, columns] = info["belief"][np.arange(n), labels]
        first = pool_views(obs["rgb"], policy)
        hidden = net.initial_hidden(n)
        prev = torch.full((n,), START_ACTION, dtype=torch.long)
        done = torch.ones(n, dtype=torch.bool)
        last_view: torch.Tensor | None = None  # the view before step t (frame_change)
        steps_of: dict[str, list[torch.Tensor]] = {key: [] for key in keys}
        for t in range(steps):
            x = policy_inputs(first, obs["rgb"], obs["query_box"], policy)
            with torch.no_grad():
                logits, value, hidden = net(x[None], prev[None], hidden, done[None],
                                            last_view)
            last_view = x[:, 3:6]
            dist_t = torch.distributions.Categorical(logits=logits[0])
            action = torch.multinomial(dist_t.probs, 1, generator=generator)[:, 0]
            for key, item in zip(keys, (x, prev, action, dist_t.log_prob(action), value[0]),
                                 strict=True):
                steps_of[key].append(item)
            env.step_async(action.numpy())
            if t > 0:  # the last views are scored while the environments render the next
                rewards[t - 1, columns], belief_true[t, columns] = _score(env, obs, labels)
            obs, _, term, _, _ = env.step_wait()
            terminated[t, columns] = term
            prev, done = action, torch.zeros(n, dtype=torch.bool)
        rewards[steps - 1, columns], belief_true[steps, columns] = _score(env, obs, labels)
        for key in keys:
            buffers[key].append(torch.stack(steps_of[key]))
    stacked = {key: torch.cat(buffers[key], dim=1) for key in keys}
    return Rollout(**stacked, rewards=rewards, terminated=terminated, belief_true=belief_true)


def warming_critic(optimizer: torch.optim.Optimizer, config: PPOConfig, update: int) -> bool:
    """Whether ``update`` (0-based) is one of the critic's warm-up updates; sets the critic
    head's learning rate (the second group of :func:`make_optimizer`) to match."""
    warming = update < config.critic_warmup_updates
    optimizer.param_groups[1]["lr"] = config.critic_warmup_lr if warming else config.lr
    return warming


def ppo_update(net: PolicyNetwork, optimizer: torch.optim.Optimizer, rollout: Rollout,
               config: PPOConfig, seed: int, world: int, *, critic_only: bool = False
               ) -> dict[str, float]:
    """Epochs of clipped-PPO minibatch updates over whole episodes, then BatchNorm's
    statistics refreshed from the rollout; returns the last minibatch's losses and the last
    epoch's diagnostics (approx-KL, clip fraction). ``critic_only``: the value loss alone,
    only the critic head (the optimizer's second group) steps, and the statistics stay."""
    advantages, returns = compute_gae(rollout.rewards, rollout.values.numpy(),
                                      rollout.terminated,
                                      np.zeros(rollout.values.shape[1], np.float32),
                                      config.gamma, config.gae_lambda)
    if config.group_size > 1:  # each round's columns are its environments, in group order
        advantages = group_advantages(rollout.rewards, config.group_size, config.gamma)
    adv = torch.from_numpy(advantages).float()
    ret = torch.from_numpy(returns).float()
    episodes = rollout.actions.shape[1]
    rng = np.random.default_rng(seed)
    stats: dict[str, float] = {}
    steps = rollout.actions.shape[0]
    start = torch.zeros(steps, episodes, dtype=torch.bool)
    start[0] = True
    net.eval()  # BatchNorm on the statistics the rollout was collected with
    for _ in range(config.epochs):
        clipped, kls = [], []
        for mb in np.array_split(rng.permutation(episodes), config.minibatches):
            index = torch.from_numpy(mb)
            logits, values, _ = net(rollout.images[:, index], rollout.previous[:, index],
                                    net.initial_hidden(len(mb)), start[:, index])
            dist_t = torch.distributions.Categorical(logits=logits)
            logp = dist_t.log_prob(rollout.actions[:, index])
            ratio = (logp - rollout.logprobs[:, index]).exp()
            a = adv[:, index]
            if config.group_size == 1 and a.numel() > 1:  # GAE's, standardised as CleanRL's
                a = (a - a.mean()) / (a.std() + 1e-8)
            policy_loss = torch.max(-a * ratio,
                                    -a * ratio.clamp(1 - config.clip, 1 + config.clip)).mean()
            value_loss = 0.5 * ((values - ret[:, index]) ** 2).mean()
            entropy = dist_t.entropy().mean()
            loss = config.value_coef * value_loss if critic_only else (
                config.policy_coef * policy_loss + config.value_coef * value_loss
                - config.entropy_coef * entropy)
            optimizer.zero_grad(set_to_none=True)
            loss.backward()
            if critic_only:  # Adam skips (and keeps no state for) parameters without grads
                for parameter in optimizer.param_groups[0]["params"]:
                    parameter.grad = None
            _average_gradients(net, world)
            torch.nn.utils.clip_grad_norm_(net.parameters(), config.max_grad_norm)
            optimizer.step()
            with torch.no_grad():
                log_ratio = logp - rollout.logprobs[:, index]
                kls.append(float(((ratio - 1) - log_ratio).mean()))
                clipped.append(float(((ratio - 1).abs() > config.clip).float().mean()))
        stats = {"policy_loss": policy_loss.item(), "value_loss": value_loss.item(),
                 "entropy": entropy.item(), "approx_kl": float(np.mean(kls)),
                 "clip_fraction": float(np.mean(clipped))}
    if not critic_only and config.refresh_batchnorm:
        # BatchNorm's statistics move once per update, after the epochs, from the rollout's
        # views through the updated weights: the next rollout and its epochs then share them,
        # so every ratio starts at 1 (the critic's warm-up leaves the actor as it was)
        net.refresh_batchnorm(rollout.images.flatten(0, 1))
        _average_buffers(net, world)
    return stats


def _all_reduce_mean(tensors: list[torch.Tensor], world: int) -> None:
    """Average ``tensors`` in place over the ranks, in one all-reduce."""
    flat = torch.cat([t.reshape(-1) for t in tensors])
    dist.all_reduce(flat)
    flat /= world
    for tensor, part in zip(tensors, flat.split([t.numel() for t in tensors]), strict=True):
        tensor.copy_(part.view(tensor.shape))


def _average_gradients(net: torch.nn.Module, world: int) -> None:
    if world > 1:
        _all_reduce_mean([p.grad for p in net.parameters() if p.grad is not None], world)


def _average_buffers(net: torch.nn.Module, world: int) -> None:
    """BatchNorm statistics averaged over ranks, so that every rank acts alike."""
    if world == 1:
        return
    # num_batches_tracked counts alike on every rank (and momentum is fixed): left as it is
    _all_reduce_mean([b for b in net.buffers() if b.is_floating_point()], world)


# -- checkpoints ------------------------------------------------------------------------------


def save_policy(path: Path, net: PolicyNetwork, *, config: PPOConfig, update: int,
                env_steps: int, history: list[dict[str, Any]], recognizer_sha256: str,
                optimizer: torch.optim.Optimizer | None = None, half: bool = False,
                init: dict[str, Any] | None = None,
                returns: list[list[float]] | None = None, world: int = 1) -> Path:
    """One ``.safetensors`` file: the network (``model.``), Adam's state (``optim.``) and
    JSON metadata (config, recognizer sha256, versions, progress, the val history,
    ``returns``: ``[env steps, mean episode return]`` of every update's rollouts so far, the
    encoder's ``precision``, the number of DD-PPO processes ``world``, and how the policy was
    initialised: ``init``, e.g. the behaviour-cloning stage's record); atomic."""
    tensors = {f"model.{k}": (half_where_it_fits(v) if half else v).contiguous()
               for k, v in net.state_dict().items()}
    steps = {}
    if optimizer is not None:
        params = [p for group in optimizer.param_groups for p in group["params"]]
        for i, parameter in enumerate(params):
            state = optimizer.state.get(parameter, {})
            for key in ("exp_avg", "exp_avg_sq"):
                if key in state:
                    tensors[f"optim.{i}.{key}"] = state[key].contiguous()
            if "step" in state:
                steps[str(i)] = float(state["step"])
    metadata = {"format": FORMAT, "config": json.dumps(asdict(config)),
                "policy_config": json.dumps(asdict(net.config)),
                "recognizer_sha256": recognizer_sha256, "update": str(update),
                "env_steps": str(env_steps), "history": json.dumps(history),
                "returns": json.dumps(returns or []),
                "optimizer_steps": json.dumps(steps), "precision": net.precision,
                "world": str(world),
                "init": json.dumps(init or {"kind": "none"}),
                "versions": json.dumps({"evar": __version__, "torch": torch.__version__,
                                        "world": GENERATOR_VERSION})}
    return atomic_write_bytes(path, safetensors_bytes(tensors, metadata))


def read_policy(path: str | Path) -> tuple[dict[str, torch.Tensor], dict[str, Any]]:
    """Tensors and decoded metadata of a policy checkpoint; one :class:`DataFileError` for a
    file that is not one. ``precision`` and ``world`` are None in a file written before they
    were recorded."""
    path = Path(path)
    tensors, meta = read_safetensors(path, "policy checkpoint")
    try:
        if meta.get("format") != FORMAT:
            raise ValueError(f"format {meta.get('format')!r}")
        decoded = {k: json.loads(v) for k, v in meta.items()
                   if k in ("config", "policy_config", "history", "optimizer_steps",
                            "versions", "init", "returns")}
        decoded.setdefault("init", {"kind": "none"})
        decoded.setdefault("returns", [])
        decoded |= {"update": int(meta["update"]), "env_steps": int(meta["env_steps"]),
                    "recognizer_sha256": meta["recognizer_sha256"],
                    "precision": meta.get("precision"),
                    "world": int(meta["world"]) if "world" in meta else None}
    except Exception as error:  # any unreadable file is the user's input
        raise DataFileError(f"{path}: not an evar policy checkpoint ({error})") from None
    return tensors, decoded


def load_policy(path: str | Path) -> tuple[PolicyNetwork, dict[str, Any]]:
    """The network a policy checkpoint holds (fp32 weights, eval mode) and its metadata. Its
    encoder runs at this machine's precision (:func:`~evar.recognition.precision.default_bf16`,
    as the recognizer's does), which may differ from the recorded ``meta["precision"]``."""
    tensors, meta = read_policy(path)
    try:
        net = PolicyNetwork(PolicyConfig(**meta["policy_config"]))
        net.load_state_dict({k.removeprefix("model."): v.float() if v.is_floating_point()
                             else v for k, v in tensors.items() if k.startswith("model.")})
    except (TypeError, RuntimeError, ConfigError) as error:
        raise DataFileError(f"{path}: weights do not fit the policy it describes "
                            f"({str(error).splitlines()[0]})") from None
    return net.eval(), meta


def export_policy(source: str | Path, out: str | Path, *, half: bool = True) -> Path:
    """A shippable copy of a policy checkpoint: the network (fp16 unless ``half`` is false)
    and every piece of metadata (config, recognizer sha256, progress, history, returns, init,
    precision), without Adam's state; atomic."""
    net, meta = load_policy(source)
    config = PPOConfig(**meta["config"])
    if meta["precision"] is not None:  # the training precision, not this machine's
        net.bf16 = meta["precision"] == "bf16"
    return save_policy(Path(out), net, config=config, update=meta["update"],
                       env_steps=meta["env_steps"], history=meta["history"],
                       recognizer_sha256=meta["recognizer_sha256"], half=half,
                       init=meta["init"], returns=meta["returns"], world=meta["world"] or 1)


def _restore(out: Path, config: PPOConfig, net: PolicyNetwork,
             optimizer: torch.optim.Optimizer, recognizer_sha256: str, resume: bool,
             world: int = 1) -> tuple[int, int, list[dict[str, Any]], list[list[float]],
                                      dict[str, Any] | None]:
    """(update, env steps, history, returns, init record) of the run in ``out`` (zeros,
    empty lists and None for a new run), its network and Adam state loaded. Refuses another
    config (except ``total_env_steps``), another recognizer, an encoder precision other
    than the recorded one, or another number of processes ``world`` (each rank walks its
    own episodes: another count would not continue the run)."""
    if not (out / LAST).exists():
        return 0, 0, [], [], None
    if not resume:
        raise ConfigError(f"{out} already holds a run; pass --resume or use a new --out")
    tensors, meta = read_policy(out / LAST)
    saved = asdict(PPOConfig()) | meta["config"] | {"total_env_steps": config.total_env_steps}
    now = asdict(config)
    if saved != now:
        changed = sorted(k for k in now if saved.get(k) != now[k])
        raise ConfigError(f"{out / LAST} was trained with another config (differs in "
                          f"{', '.join(changed)}); resume needs the same one, except "
                          "total_env_steps, or a new --out")
    if meta["recognizer_sha256"] != recognizer_sha256:
        raise ConfigError(f"{out / LAST} was trained with another recognizer; resume needs "
                          "the same checkpoint contents")
    if (meta["world"] or 1) != world:
        raise ConfigError(f"{out / LAST} was trained by {meta['world'] or 1} process(es), this "
                          f"run has {world}; resume with the same torchrun --nproc_per_node "
                          "(and nodes), or use a new --out")
    saved_precision = meta["precision"]
    if saved_precision not in (None, net.precision):
        switch = "on" if saved_precision == "bf16" else "off"
        raise ConfigError(f"{out / LAST} was trained with the policy encoder in "
                          f"{saved_precision}, this process runs it in {net.precision}; resume "
                          f"with EVAR_BF16={switch} to continue identically, or use a new --out")
    net.load_state_dict({k.removeprefix("model."): v for k, v in tensors.items()
                         if k.startswith("model.")})
    params = [p for group in optimizer.param_groups for p in group["params"]]
    for i, parameter in enumerate(params):
        if f"optim.{i}.exp_avg" in tensors:
            optimizer.state[parameter] = {
                "step": torch.tensor(meta["optimizer_steps"][str(i)]),
                "exp_avg": tensors[f"optim.{i}.exp_avg"].clone(),
                "exp_avg_sq": tensors[f"optim.{i}.exp_avg_sq"].clone()}
    return (meta["update"], meta["env_steps"], list(meta["history"]), list(meta["returns"]),
            meta["init"])


# -- the run ----------------------------------------------------------------------------------


Validate = Callable[[PolicyNetwork], dict[str, Any]]
"""``net -> metrics`` (e.g. top-1 of the ds-fused answer on a fixed val subset)."""


def validation(config: PPOConfig, *, greedy: bool = True) -> Validate:
    """Top-1 of the ds-fused answer at T (and of the first view alone) and the last view's
    belief in the true class (``b_y_final``, not fused), with the network acting (greedily,
    or sampling with ``greedy=False``) on ``val_limit`` episodes of ``val_episodes``
    (:func:`validation_subset`; seed 0, the training recognizer)."""
    from evar.agents.learned import OursAgent
    from evar.agents.loop import run_episodes
    from evar.data import episodes_path
    from evar.evidence import fuse
    from evar.recognition.inference import Predictor
    from evar.world.episodes.records import load_episodes

    episodes = validation_subset(load_episodes(episodes_path(config.val_episodes)),
                                 config.val_limit)
    if any(episode.split in TEST_SPLITS for episode in episodes):
        raise ConfigError(f"val_episodes {config.val_episodes!r} holds test episodes; "
                          "training is validated on val episodes only")
    known_targets([episode.target_category_index for episode in episodes])
    predictor = Predictor(training_recognizer(config), compile=config.compile)

    def validate(net: PolicyNetwork) -> dict[str, Any]:
        agent = OursAgent(None, network=net, greedy=greedy)
        rollout = run_episodes(episodes, agent, height=config.height, width=config.width,
                               seed=0)
        count, steps = rollout.boxes.shape[:2]
        out = predictor(rollout.images.reshape(-1, config.height, config.width, 3),
                        rollout.boxes.reshape(-1, 4))
        belief = torch.from_numpy(out["belief"].reshape(count, steps, -1)).double()
        unc = torch.from_numpy(out["uncertainty"].reshape(count, steps)).double()
        fused = fuse(belief.transpose(0, 1), unc.transpose(0, 1), "ds")
        labels = torch.from_numpy(rollout.labels)
        return {"top1": _top1(fused.belief, labels), "top1_first_view": _top1(belief[:, 0], labels),
                "b_y_final": float(belief[torch.arange(count), -1, labels].mean())}

    return validate


def _top1(belief: torch.Tensor, labels: torch.Tensor) -> float:
    """Top-1 (%) of beliefs [N, K]; a vacuous opinion (all beliefs 0) names no class."""
    return float((answers(belief.numpy()) == labels.numpy()).mean() * 100)


def validation_subset(episodes: list[Episode], limit: int) -> list[Episode]:
    """``limit`` episodes spread evenly over ``episodes`` (every ``len // limit``-th, from
    the first; all of them where there are no more than ``limit``): a file ordered by
    apartment is sampled across its apartments and categories, not in its first few."""
    stride = max(1, len(episodes) // limit)
    return episodes[::stride][:limit]


def walk_seeds(config: PPOConfig, rank: int) -> list[int]:
    """The seeds of this rank's environments' episode walks: consecutive, one per group of
    ``group_size`` environments (one per environment by default)."""
    first = config.seed * 1000 + rank * config.num_envs
    return [first + i // config.group_size for i in range(config.num_envs)]


def training_recognizer(config: PPOConfig) -> QueryBoxRecognizer:
    """The frozen recognizer of ``config``, checked against the task's classes and the
    config's resolution.

    Raises:
        ConfigError: for a recognizer trained at another resolution; CheckpointError: for
            another class count or a bad file.
    """
    from evar.recognition.checkpoint import check_task_classes, load_recognizer

    path = recorded_file(config.recognizer)  # a repository path also finds the shipped copy
    model, meta = load_recognizer(path)
    check_task_classes(path, meta)
    if tuple(meta["resolution"]) != (config.height, config.width):
        raise ConfigError(f"{config.recognizer} was trained at {meta['resolution'][0]}x"
                          f"{meta['resolution'][1]}; set height and width to match")
    return model


def make_training_env(config: PPOConfig, rank: int) -> RecognitionReward:
    """This rank's vector env of training episodes with the recognizer's reward."""
    import gymnasium as gym

    from evar.recognition.inference import Predictor
    from evar.world.env import make_env, make_vector_env

    model = training_recognizer(config)
    seeds = walk_seeds(config, rank)
    if config.vector == "async":
        vec: Any = make_vector_env(config.num_envs, split="train", height=config.height,
                                   width=config.width, seed=seeds[0])
    else:
        def factory(i: int) -> Callable[[], Any]:
            return lambda: make_env(split="train", height=config.height, width=config.width,
                                    seed=seeds[i])

        vec = gym.vector.SyncVectorEnv([factory(i) for i in range(config.num_envs)])
    # one static batch of num_envs views per step: a compiled graph padded to a larger batch
    # would spend its time on the padding (at 4 views, 20 img/s instead of 188 on AMX)
    predictor = Predictor(model, compile=config.compile, batch_size=config.num_envs)
    return RecognitionReward(vec, predictor, config.reward)


def _initialise(init: str, record: dict[str, Any] | None, out: Path, config: PPOConfig,
                net: PolicyNetwork, optimizer: torch.optim.Optimizer, recognizer_sha256: str,
                lead: bool, progress: bool, init_from: Path | None, world: int = 1
                ) -> dict[str, Any]:
    """The run's init record: a resumed run's own (``init`` and ``init_from`` must agree
    with it, or be left out); for a new one with ``bc-fixation``, behaviour cloning on the
    lead rank, or with ``init_from`` that policy checkpoint's network, checkpointed at
    update 0."""
    kind = "checkpoint" if init_from is not None else init
    if record is not None:
        if kind not in ("none", record["kind"]):
            raise ConfigError(f"{out / LAST} was started with --init {record['kind']}; "
                              "resume it without --init or --init-from, or with the same one")
        return record
    if not lead:
        return {"kind": kind}
    if init_from is not None:
        record = _load_initial_policy(net, config, init_from)
    elif init.startswith("bc-"):
        from evar.agents.imitation import clone_teacher

        record = clone_teacher(net, config, init.removeprefix("bc-"), progress=progress)
    else:
        return {"kind": init}
    for name, adam in ((INIT, None), (LAST, optimizer)):
        save_policy(out / name, net, config=config, update=0, env_steps=0, history=[],
                    recognizer_sha256=recognizer_sha256, optimizer=adam, init=record,
                    world=world)
    return record


def _load_initial_policy(net: PolicyNetwork, config: PPOConfig, path: Path
                         ) -> dict[str, Any]:
    """Load a policy checkpoint's network into ``net``; the init record names the file, its
    sha256, its update and its own init record.

    Raises:
        ConfigError: for a network of another architecture than ``config``'s.
    """
    source, meta = load_policy(path)
    if source.config != config.policy_config():
        raise ConfigError(f"{path} holds a policy of another architecture than the config's "
                          f"({source.config} against {config.policy_config()})")
    net.load_state_dict(source.state_dict())
    return {"kind": "checkpoint", "path": str(path), "sha256": file_sha256(path),
            "update": meta["update"], "source_init": meta["init"]}


def train_policy(config: PPOConfig, out: str | Path, *, validate: Validate | None = None,
                 resume: bool = False, progress: bool = True, init: str = "none",
                 init_from: str | Path | None = None) -> dict[str, Any]:
    """Train (or resume) a policy; the checkpoint is ``out/last.safetensors``, and with
    ``validate`` (run before the first update too) the best validation's is
    ``out/best.safetensors`` (:data:`BEST`).

    ``init="bc-TEACHER"`` (:data:`INITS`) starts a new run by behaviour cloning a teacher
    (:func:`evar.agents.imitation.clone_teacher`, on rank 0; the other ranks receive its
    parameters), checkpointed with its record before PPO's first update, so a resumed run
    never repeats it. ``init_from`` (a policy checkpoint, e.g. a shipped policy, of the
    config's architecture) starts a new run from that network instead. Either warm start is
    also kept as ``out/init.safetensors`` (:data:`INIT`, update 0): to evaluate it, or to
    start other runs from it with ``init_from`` without cloning again.

    Returns the updates, env steps, val history, returns (rank 0's rollouts: env steps and
    mean episode return per update) and init record of the run.
    """
    if init not in INITS:
        raise ConfigError(f"init must be one of {', '.join(INITS)}, got {init!r}")
    if init_from is not None and init != "none":
        raise ConfigError("init_from starts from a checkpoint; it cannot be combined with "
                          f"init {init!r}")
    out = Path(out)
    rank, world = rank_and_world()
    if config.threads:
        torch.set_num_threads(config.threads)
    torch.manual_seed(config.seed)
    recognizer = recorded_file(config.recognizer)
    recognizer_sha256 = file_sha256(recognizer) if recognizer.is_file() else ""
    net = PolicyNetwork(config.policy_config())
    optimizer = make_optimizer(net, config.lr, config.adam_eps)
    update, env_steps, history, returns, record = _restore(out, config, net, optimizer,
                                                           recognizer_sha256, resume, world)
    if world > 1:  # every rank has seen whether the run is new before rank 0 writes to it
        dist.barrier()
    record = _initialise(init, record, out, config, net, optimizer, recognizer_sha256,
                         rank == 0, progress, None if init_from is None else Path(init_from),
                         world)
    if world > 1:  # every rank starts from rank 0's parameters
        for tensor in net.state_dict().values():
            dist.broadcast(tensor, 0)
    net.eval()  # it acts (validation, collection) and learns on its running statistics
    env = make_training_env(config, rank)
    per_update = config.steps_per_update * world
    total_updates = -(-config.total_env_steps // per_update)
    writer = SummaryWriter(str(out / "tensorboard")) if rank == 0 else None
    bar = tqdm(total=total_updates * per_update, initial=update * per_update,
               desc="policy env-steps", unit="step", disable=not progress or rank != 0)
    began, first_steps = time.perf_counter(), env_steps
    # the walks start once, past the episodes of the updates already done
    restart: tuple[list[int], int] | None = (walk_seeds(config, rank),
                                             update * config.episodes_per_rollout)
    # a SIGINT or SIGTERM waits for the end of the update under way, which is checkpointed
    with deferred_interrupts(enabled=world == 1) as interrupt, ExitStack() as closing:
        closing.callback(env.close)  # last: it may raise where an environment's process died
        if writer is not None:
            closing.callback(writer.close)
        closing.callback(bar.close)
        if rank == 0 and writer is not None and validate is not None and not history:
            _validate(validate, net, writer, out, history, update=update, env_steps=env_steps,
                      config=config, record=record, recognizer_sha256=recognizer_sha256,
                      returns=returns, world=world)
        while update < total_updates:
            seed = _update_seed(config, rank, update)
            rollout = collect(env, net, config, seed, restart=restart)
            restart = None
            stats = ppo_update(net, optimizer, rollout, config, seed, world,
                               critic_only=warming_critic(optimizer, config, update))
            update += 1
            env_steps += per_update
            returns.append([env_steps, float(rollout.rewards.sum(0).mean())])
            bar.update(per_update)
            if rank == 0 and writer is not None:
                rate = (env_steps - first_steps) / max(time.perf_counter() - began, 1e-9)
                _log(writer, rollout, returns[-1][1], stats | {"env_steps_per_s": rate},
                     env_steps, update, config)
                if validate is not None and (update % config.eval_every == 0
                                             or update == total_updates):
                    _validate(validate, net, writer, out, history, update=update,
                              env_steps=env_steps, config=config, record=record,
                              recognizer_sha256=recognizer_sha256, returns=returns,
                              world=world)
                if (update % config.checkpoint_every == 0 or update == total_updates
                        or interrupt.pending):
                    save_policy(out / LAST, net, config=config, update=update,
                                env_steps=env_steps, history=history,
                                recognizer_sha256=recognizer_sha256, optimizer=optimizer,
                                init=record, returns=returns, world=world)
            if update < total_updates:  # a finished run ends normally
                interrupt.raise_if_pending()
    if world > 1:
        _check_ranks_agree(net)
    return {"updates": update, "env_steps": env_steps, "history": history, "returns": returns,
            "init": record}


def _validate(validate: Validate, net: PolicyNetwork, writer: SummaryWriter, out: Path,
              history: list[dict[str, Any]], *, update: int, env_steps: int,
              config: PPOConfig, record: dict[str, Any] | None, recognizer_sha256: str,
              returns: list[list[float]], world: int) -> None:
    """Validate ``net``, append the metrics to ``history`` (TensorBoard, ``history.json``)
    and, where they are the best so far, write :data:`BEST` (with the returns so far)."""
    metrics = validate(net) | {"update": update, "env_steps": env_steps}
    history.append(metrics)
    for key, value in metrics.items():
        if isinstance(value, float):
            writer.add_scalar(f"val/{key}", value, env_steps)
    atomic_write_json(out / "history.json", history)
    if update > 0 and best_validation(history) is metrics:
        save_policy(out / BEST, net, config=config, update=update, env_steps=env_steps,
                    history=history, recognizer_sha256=recognizer_sha256, init=record,
                    returns=returns, world=world)


def best_validation(history: list[dict[str, Any]]) -> dict[str, Any]:
    """The entry of ``history`` after update 0 with the highest val top-1, ties broken by the
    higher final belief in the true class, then by the earlier update."""
    trained = [h for h in history if h["update"] > 0]
    if not trained:
        raise ValueError("no validation after update 0")
    return max(trained, key=lambda h: (h["top1"], h["b_y_final"], -h["update"]))


def _check_ranks_agree(net: PolicyNetwork) -> None:
    """Every rank must end with the same parameters and statistics (DD-PPO's invariant)."""
    digest = torch.stack([t.double().sum() for t in net.state_dict().values()])
    gathered = [torch.zeros_like(digest) for _ in range(dist.get_world_size())]
    dist.all_gather(gathered, digest)
    if any(not torch.equal(g, gathered[0]) for g in gathered):
        raise EvarError("the ranks' policies diverged (gradients or statistics were not "
                        "averaged alike)")


def _log(writer: SummaryWriter, rollout: Rollout, episode_return: float,
         stats: dict[str, float], env_steps: int, update: int, config: PPOConfig) -> None:
    """Return, b_y by step, the losses, entropy, approx-KL, clip fraction and speed."""
    if update % config.log_every:
        return
    writer.add_scalar("train/return", episode_return, env_steps)
    for t, value in enumerate(rollout.belief_true.mean(1), start=1):
        writer.add_scalar(f"train/b_y_step{t:02d}", float(value), env_steps)
    for key, value in stats.items():
        writer.add_scalar(f"losses/{key}", value, env_steps)
