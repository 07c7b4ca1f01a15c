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
from dataclasses import dataclass, fields
from typing import Any

import numpy as np
from tqdm import tqdm

from evar.agents.base import Agent
from evar.errors import ConfigError
from evar.task import EPISODE_STEPS
from evar.world.env import ActiveRecognitionEnv, make_env
from evar.world.episodes.records import Episode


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

    @property
    def views(self) -> int:
        """S, the number of recorded views per episode."""
        return self.boxes.shape[1]

    def select(self, index: int | slice | Sequence[int] | np.ndarray) -> Rollout:
        """The rollout of a subset of its episodes."""
        rows = np.arange(len(self.episode_ids))[index]
        rows = np.atleast_1d(rows)
        values: dict[str, Any] = {}
        for item in fields(self):
            value = getattr(self, item.name)
            if item.name == "episode_ids":
                values[item.name] = [value[i] for i in rows]
            else:
                values[item.name] = None if value is None else value[rows]
        return Rollout(**values)


def _stack(observations: Sequence[dict[str, np.ndarray]]) -> dict[str, np.ndarray]:
    return {key: np.stack([o[key] for o in observations]) for key in observations[0]}


def apartment_order(episodes: Sequence[Episode]) -> list[int]:
    """Episode indices grouped by apartment (split, seed), in file order within one."""
    return sorted(range(len(episodes)), key=lambda i: (episodes[i].split,
                                                        episodes[i].apartment_seed))


class _Recorder:
    """The arrays of a :class:`Rollout`, filled step by step."""

    def __init__(self, episodes: Sequence[Episode], steps: int, height: int, width: int, *,
                 images: bool, masks: bool) -> None:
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
                       difficulty=np.array([e.difficulty for e in episodes], np.int64))


def run_episodes(episodes: Sequence[Episode], agent: Agent, *, height: int, width: int,
                 seed: int = 0, rngs: Sequence[np.random.Generator] | None = None,
                 batch: int = 1, record_images: bool = True, record_masks: bool = False,
                 envs: Sequence[ActiveRecognitionEnv] | None = None,
                 progress: bool = False) -> Rollout:
    """Roll ``agent`` over ``episodes`` for T steps each (one step for a passive agent).

    Args:
        episodes: the episodes to replay.
        agent: any :class:`~evar.agents.base.Agent`.
        height, width: the render size.
        seed: the seed of each episode's generator (:func:`episode_rng`).
        rngs: instead, one generator per episode (the same object may repeat: its draws
            are then taken in apartment order, episode after episode, with ``batch`` 1).
        batch: B, environments run in lockstep in this process.
        record_images, record_masks: keep every view's RGB / target mask.
        envs: B environments to use instead of new ones (they must hold the episodes;
            they are not closed).
        progress: show a progress bar over episodes.

    Returns:
        The :class:`Rollout`, episodes in the given order.
    """
    if batch < 1:
        raise ConfigError(f"batch must be >= 1, got {batch}")
    count = len(episodes)
    if rngs is not None and len(rngs) != count:
        raise ConfigError(f"expected one generator per episode ({count}), got {len(rngs)}")
    steps = 1 if agent.passive else EPISODE_STEPS
    order = apartment_order(episodes)
    batch = min(batch, max(count, 1))
    slices = [order[k * count // batch:(k + 1) * count // batch] for k in range(batch)]
    own = envs is None
    if envs is None:
        envs = [make_env(list(episodes), height=height, width=width, cache_apartments=1)
                for _ in range(batch)]
    elif len(envs) < batch:
        raise ConfigError(f"expected {batch} environments, got {len(envs)}")
    record = _Recorder(episodes, steps, height, width, images=record_images,
                       masks=record_masks)
    bar = tqdm(total=count, desc=f"{agent.name or 'agent'} episodes", unit="ep",
               disable=not progress)
    try:
        for round_ in range(max((len(s) for s in slices), default=0)):
            rows = [s[round_] for s in slices if round_ < len(s)]
            active = [env for s, env in zip(slices, envs, strict=False) if round_ < len(s)]
            generators = ([rngs[i] for i in rows] if rngs is not None else
                          [episode_rng(agent.name, seed, episodes[i].episode_id) for i in rows])
            _run_round(agent, [episodes[i] for i in rows], rows, active, generators, steps,
                       record)
            bar.update(len(rows))
    finally:
        bar.close()
        if own:
            for env in envs:
                env.close()
    return record.rollout()


def _run_round(agent: Agent, episodes: Sequence[Episode], rows: Sequence[int],
               envs: Sequence[ActiveRecognitionEnv], rngs: Sequence[np.random.Generator],
               steps: int, record: _Recorder) -> None:
    """One episode in each of the environments, in lockstep."""
    resets = [env.reset(options={"episode_id": episode.episode_id})
              for episode, env in zip(episodes, envs, strict=True)]
    observations = [obs for obs, _ in resets]
    infos = [info for _, info in resets]
    state = agent.initial_state(len(rows), rngs)
    done = np.ones(len(rows), bool)
    for t in range(steps):
        for j, i in enumerate(rows):
            record.view(i, t, observations[j], infos[j])
        if t == steps - 1:
            return
        chosen, state = agent.act(_stack(observations), state, done)
        done = np.zeros(len(rows), bool)
        for j, (i, env) in enumerate(zip(rows, envs, strict=True)):
            record.actions[i, t] = chosen[j]
            observations[j], _, _, _, infos[j] = env.step(int(chosen[j]))
