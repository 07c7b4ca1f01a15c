"""The episode loop: one agent over a list of episodes in B environments, recording per step
what evaluation and data collection need.

This is the only loop that runs episodes for evaluation (``evar eval``), the recognizer's
training frames, first views, filmstrips and the demo. Every episode has exactly T steps,
so B environments run in lockstep: episodes are ordered by apartment (each environment
builds an apartment once), the ordered list is cut into B contiguous slices, and round r
runs episode r of every slice. A trainer's own rollout buffer (PPO) is not this loop.

Each episode's agent randomness comes from its own generator (:func:`episode_rng` of the
agent name, the seed and the episode id), so results do not depend on B, chunking or
workers.
"""

from __future__ import annotations

import zlib
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import gymnasium as gym
import numpy as np
from tqdm import tqdm

from evar.agents.base import Agent
from evar.errors import ConfigError
from evar.task import ACTIONS, EPISODE_STEPS
from evar.world.env import ActiveRecognitionEnv, make_env
from evar.world.episodes.records import Episode
from evar.world.sim.kinematics import AgentConfig

VectorEnvs = gym.vector.SyncVectorEnv | gym.vector.AsyncVectorEnv
"""The vector envs the loop accepts."""


def episode_rng(agent: str, seed: int, episode_id: str) -> np.random.Generator:
    """The generator of ``agent`` in one episode under ``seed``: independent of batching,
    chunking and workers."""
    return np.random.default_rng(np.random.SeedSequence(
        [zlib.crc32(agent.encode()), seed, zlib.crc32(episode_id.encode())]))


@dataclass(kw_only=True)
class Rollout:
    """What one agent saw and did in E episodes, in the order the episodes were given.

    S is the number of recorded views: 1 for a passive agent (its later steps repeat the
    first in the per-step trace), else T.

    Attributes:
        episode_ids: the E episode ids.
        images: uint8[E, S, H, W, 3] (empty [E, 0, ...] when images were not recorded).
        boxes: float32[E, S, 4], the query box of each view.
        masks: uint8[E, S, H, W] target masks, or None when not recorded.
        visible: bool[E, T], whether any target pixel is in view.
        pixels: int32[E, T], target pixels at the agent's resolution.
        distance: float32[E, T], agent floor position to the target centre (m).
        poses: float64[E, T, 4], (x, y, yaw, tilt).
        collided: bool[E, T], whether the action before step t was blocked (False at t = 0).
        actions: int8[E, T - 1].
        labels, difficulty: int64[E], the target's class index and difficulty level.
        previews, preview_boxes: with ``record_previews``, what each of the five actions
            would have shown at every step that chooses one (uint8[E, T - 1, 5, H, W, 3] and
            float32[E, T - 1, 5, 4]; ``ActiveRecognitionEnv.preview``): a look-ahead for
            privileged teachers; else None.
    """

    episode_ids: list[str]
    images: np.ndarray
    boxes: np.ndarray
    masks: np.ndarray | None
    visible: np.ndarray
    pixels: np.ndarray
    distance: np.ndarray
    poses: np.ndarray
    collided: np.ndarray
    actions: np.ndarray
    labels: np.ndarray
    difficulty: np.ndarray
    previews: np.ndarray | None = None
    preview_boxes: np.ndarray | None = None

    @property
    def views(self) -> int:
        """S, the number of recorded views per episode."""
        return self.boxes.shape[1]


def _stack(observations: Sequence[dict[str, np.ndarray]]) -> dict[str, np.ndarray]:
    return {key: np.stack([o[key] for o in observations]) for key in observations[0]}


def apartment_order(episodes: Sequence[Episode]) -> list[int]:
    """Episode indices grouped by apartment (split, seed), in file order within one."""
    return sorted(range(len(episodes)), key=lambda i: (episodes[i].split,
                                                        episodes[i].apartment_seed))


class _Recorder:
    """The arrays of a :class:`Rollout`, filled step by step."""

    def __init__(self, episodes: Sequence[Episode], steps: int, height: int, width: int, *,
                 images: bool, masks: bool, previews: bool = False) -> None:
        count = len(episodes)
        self.episodes = episodes
        self.images = np.zeros((count, steps if images else 0, height, width, 3), np.uint8)
        self.masks = np.zeros((count, steps, height, width), np.uint8) if masks else None
        self.boxes = np.zeros((count, steps, 4), np.float32)
        self.visible = np.zeros((count, EPISODE_STEPS), bool)
        self.pixels = np.zeros((count, EPISODE_STEPS), np.int32)
        self.distance = np.zeros((count, EPISODE_STEPS), np.float32)
        self.poses = np.zeros((count, EPISODE_STEPS, 4), np.float64)
        self.collided = np.zeros((count, EPISODE_STEPS), bool)
        self.actions = np.zeros((count, EPISODE_STEPS - 1), np.int8)
        choices = (count, EPISODE_STEPS - 1, len(ACTIONS))
        self.previews = np.zeros((*choices, height, width, 3), np.uint8) if previews else None
        self.preview_boxes = np.zeros((*choices, 4), np.float32) if previews else None

    def view(self, i: int, t: int, obs: dict[str, Any], info: dict[str, Any]) -> None:
        """Record episode ``i``'s observation at step ``t``."""
        if self.images.shape[1]:
            self.images[i, t] = obs["rgb"]
        if self.masks is not None:
            self.masks[i, t] = obs["target_mask"]
        self.boxes[i, t] = obs["query_box"]
        self.visible[i, t] = bool(obs["target_visible"])
        self.pixels[i, t] = obs["target_mask"].sum()
        self.distance[i, t] = info["distance"]
        self.poses[i, t] = info["pose"]
        self.collided[i, t] = info["collided"]

    def preview(self, i: int, t: int, observations: Sequence[dict[str, Any]]) -> None:
        """Record what each action would show episode ``i`` at step ``t``."""
        assert self.previews is not None and self.preview_boxes is not None
        for a, obs in enumerate(observations):
            self.previews[i, t, a] = obs["rgb"]
            self.preview_boxes[i, t, a] = obs["query_box"]

    def rollout(self) -> Rollout:
        """The finished rollout; a passive agent's trace repeats its first step."""
        if self.boxes.shape[1] == 1:
            for array in (self.visible, self.pixels, self.distance, self.poses):
                array[:, 1:] = array[:, :1]
        episodes = self.episodes
        return Rollout(episode_ids=[e.episode_id for e in episodes], images=self.images,
                       boxes=self.boxes, masks=self.masks, visible=self.visible,
                       pixels=self.pixels, distance=self.distance, poses=self.poses,
                       collided=self.collided, actions=self.actions,
                       labels=np.array([e.target_category_index for e in episodes], np.int64),
                       difficulty=np.array([e.difficulty for e in episodes], np.int64),
                       previews=self.previews, preview_boxes=self.preview_boxes)


class _InProcess:
    """B environments in this process."""

    def __init__(self, envs: Sequence[ActiveRecognitionEnv]) -> None:
        self.envs = envs

    def reset(self, episode_ids: Sequence[str | None]) -> list[tuple[Any, Any]]:
        """Reset the environments given an id (None: idle this round)."""
        return [env.reset(options={"episode_id": i}) if i is not None else (None, None)
                for i, env in zip(episode_ids, self.envs, strict=False)]

    def step(self, actions: Sequence[int | None]) -> list[tuple[Any, Any]]:
        """Step the active environments."""
        out: list[tuple[Any, Any]] = []
        for action, env in zip(actions, self.envs, strict=False):
            if action is None:
                out.append((None, None))
            else:
                obs, _, _, _, info = env.step(action)
                out.append((obs, info))
        return out

    def preview(self, active: Sequence[bool]) -> list[list[dict[str, Any]]]:
        """Per active environment, the observation each action would give ([] when idle)."""
        return [[env.preview(a) for a in range(len(ACTIONS))] if on else []
                for on, env in zip(active, self.envs, strict=False)]


class _Vector:
    """A ``gymnasium`` vector env of :class:`ActiveRecognitionEnv` (``make_vector_env``);
    idle sub-environments replay any episode and are ignored."""

    def __init__(self, vec: VectorEnvs) -> None:
        self.vec = vec

    def _split(self, obs: dict[str, np.ndarray], info: dict[str, Any], active: Sequence[bool]
               ) -> list[tuple[Any, Any]]:
        keys = [k for k in info if not k.startswith("_")]
        return [({k: v[j] for k, v in obs.items()}, {k: info[k][j] for k in keys})
                if on else (None, None) for j, on in enumerate(active)]

    def reset(self, episode_ids: Sequence[str | None]) -> list[tuple[Any, Any]]:
        ids = list(episode_ids) + [None] * (self.vec.num_envs - len(episode_ids))
        self.vec.set_attr("next_episode_id", ids)
        obs, info = self.vec.reset()
        return self._split(obs, info, [i is not None for i in ids])

    def step(self, actions: Sequence[int | None]) -> list[tuple[Any, Any]]:
        padded = list(actions) + [None] * (self.vec.num_envs - len(actions))
        obs, _, _, _, info = self.vec.step(np.array([a or 0 for a in padded], np.int64))
        return self._split(obs, info, [a is not None for a in padded])

    def preview(self, active: Sequence[bool]) -> list[list[dict[str, Any]]]:
        """Per sub-environment, the observation each action would give (idle ones replay an
        episode of their own, so every one can answer; theirs are ignored)."""
        per_action = [self.vec.call("preview", a) for a in range(len(ACTIONS))]
        return [[per_action[a][j] for a in range(len(ACTIONS))]
                for j in range(self.vec.num_envs)]


def run_episodes(episodes: Sequence[Episode], agent: Agent, *, height: int, width: int,
                 seed: int = 0, rngs: Sequence[np.random.Generator] | None = None,
                 batch: int = 1, record_images: bool = True, record_masks: bool = False,
                 record_previews: bool = False,
                 envs: Sequence[ActiveRecognitionEnv] | VectorEnvs | None = None,
                 body: AgentConfig | None = None, progress: bool = False) -> Rollout:
    """Roll ``agent`` over ``episodes`` for T steps each (one step for a passive agent).

    Args:
        episodes: the episodes to replay.
        agent: any :class:`~evar.agents.base.Agent`.
        height, width: the render size.
        seed: the seed of each episode's generator (:func:`episode_rng`).
        rngs: instead, one generator per episode (the same object may repeat: its draws
            are then taken in apartment order, episode after episode, with ``batch`` 1).
        batch: B, environments run in lockstep (new ones, in this process, unless ``envs``).
        record_images, record_masks: keep every view's RGB / target mask.
        record_previews: keep what every action would have shown at every step
            (:attr:`Rollout.previews`; five more renders per step).
        envs: environments to use instead of new ones, holding the episodes (not closed):
            a list of B :class:`ActiveRecognitionEnv` or a ``gymnasium`` vector env of them
            (B is then its ``num_envs``).
        body: the agent's body and camera for new environments (default ``AgentConfig()``).
        progress: show a progress bar over episodes.

    Returns:
        The :class:`Rollout`, episodes in the given order; the same whatever B and whether
        the environments are in-process or a vector env.
    """
    count = len(episodes)
    if isinstance(envs, VectorEnvs):
        batch = envs.num_envs
    if batch < 1:
        raise ConfigError(f"batch must be >= 1, got {batch}")
    if rngs is not None and len(rngs) != count:
        raise ConfigError(f"expected one generator per episode ({count}), got {len(rngs)}")
    steps = 1 if agent.passive else EPISODE_STEPS
    order = apartment_order(episodes)
    batch = min(batch, max(count, 1))
    slices = [order[k * count // batch:(k + 1) * count // batch] for k in range(batch)]
    owned: list[ActiveRecognitionEnv] = []
    if envs is None:
        owned = [make_env(list(episodes), height=height, width=width, cache_apartments=1,
                          agent=body)
                 for _ in range(batch)]
        envs = owned
    elif not isinstance(envs, VectorEnvs) and len(envs) < batch:
        raise ConfigError(f"expected {batch} environments, got {len(envs)}")
    runner = _Vector(envs) if isinstance(envs, VectorEnvs) else _InProcess(envs)
    if record_previews and agent.passive:
        raise ConfigError(f"{agent.name} is passive: it takes no step to preview")
    record = _Recorder(episodes, steps, height, width, images=record_images,
                       masks=record_masks, previews=record_previews)
    bar = tqdm(total=count, desc=f"{agent.name or 'agent'} episodes", unit="ep",
               disable=not progress)
    try:
        for round_ in range(max((len(s) for s in slices), default=0)):
            rows = [s[round_] if round_ < len(s) else None for s in slices]
            active = [i for i in rows if i is not None]
            generators = ([rngs[i] for i in active] if rngs is not None else
                          [episode_rng(agent.name, seed, episodes[i].episode_id)
                           for i in active])
            _run_round(agent, episodes, rows, runner, generators, steps, record)
            bar.update(len(active))
    finally:
        bar.close()
        for env in owned:
            env.close()
    return record.rollout()


def _run_round(agent: Agent, episodes: Sequence[Episode], rows: Sequence[int | None],
               runner: _InProcess | _Vector, rngs: Sequence[np.random.Generator], steps: int,
               record: _Recorder) -> None:
    """One episode in each environment that has one left (``rows``), in lockstep."""
    active = [j for j, i in enumerate(rows) if i is not None]
    results = runner.reset([episodes[i].episode_id if i is not None else None for i in rows])
    state = agent.initial_state(len(active), rngs)
    done = np.ones(len(active), bool)
    for t in range(steps):
        for j in active:
            obs, info = results[j]
            record.view(int(rows[j]), t, obs, info)  # type: ignore[arg-type]
        if t == steps - 1:
            return
        if record.previews is not None:
            previews = runner.preview([i is not None for i in rows])
            for j in active:
                record.preview(int(rows[j]), t, previews[j])  # type: ignore[arg-type]
        chosen, state = agent.act(_stack([results[j][0] for j in active]), state, done)
        done = np.zeros(len(active), bool)
        actions: list[int | None] = [None] * len(rows)
        for k, j in enumerate(active):
            actions[j] = int(chosen[k])
            record.actions[int(rows[j]), t] = chosen[k]  # type: ignore[arg-type]
        results = runner.step(actions)
