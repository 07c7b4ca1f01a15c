"""Roll agents over episodes and record, per step, the recognizer's opinion and the view.

Heuristic agents act on observations alone, so an episode is rolled out first
(:func:`observe`) and its ten views are then recognised in one batch (:func:`recognise`),
by as many recognizers as are evaluated: one rollout serves them all. Records are plain
arrays, saved per chunk of episodes (``.npz``), so an interrupted evaluation resumes and
every metric is computed from files.
"""

from __future__ import annotations

import zlib
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from evar.agents.policies import make_agent
from evar.fileio import atomic_write_npz
from evar.recognition.inference import Predictor
from evar.world.env import EPISODE_STEPS, make_env
from evar.world.episodes import Episode

TRACE_FIELDS = ("visible", "pixels", "distance", "actions", "labels", "difficulty")
RECORD_FIELDS = ("belief", "uncertainty", *TRACE_FIELDS)


@dataclass(kw_only=True)
class Trace:
    """What a rollout records regardless of the recognizer: ``visible`` bool[E, T],
    ``pixels`` int32[E, T] (target pixels at the agent's resolution), ``distance``
    float32[E, T] (m), ``actions`` int8[E, T - 1], ``labels`` and ``difficulty`` int64[E]."""

    visible: np.ndarray
    pixels: np.ndarray
    distance: np.ndarray
    actions: np.ndarray
    labels: np.ndarray
    difficulty: np.ndarray

    def trace(self) -> dict[str, np.ndarray]:
        """The :class:`Trace` fields by name."""
        return {name: getattr(self, name) for name in TRACE_FIELDS}


@dataclass(kw_only=True)
class Records(Trace):
    """Per-episode, per-step records of one (agent, seed, recognizer): the recognizer's
    ``belief`` float32[E, T, K] and ``uncertainty`` float32[E, T], and the :class:`Trace`."""

    belief: np.ndarray
    uncertainty: np.ndarray

    def save(self, path: Path) -> None:
        """Write as ``.npz``, atomically."""
        atomic_write_npz(path, {name: getattr(self, name) for name in RECORD_FIELDS})

    @classmethod
    def load(cls, path: Path) -> Records:
        """Read records written by :meth:`save`."""
        with np.load(path) as data:
            return cls(**{name: data[name] for name in RECORD_FIELDS})

    @classmethod
    def concatenate(cls, parts: Sequence[Records]) -> Records:
        """Records of several chunks, in order."""
        return cls(**{name: np.concatenate([getattr(p, name) for p in parts])
                      for name in RECORD_FIELDS})


def agent_rng(agent: str, seed: int, episode_id: str) -> np.random.Generator:
    """The generator of one agent in one episode: independent of chunking and workers."""
    return np.random.default_rng(np.random.SeedSequence(
        [zlib.crc32(agent.encode()), seed, zlib.crc32(episode_id.encode())]))


@dataclass(kw_only=True)
class Views(Trace):
    """What an agent saw in each episode: ``images`` uint8[E, S, H, W, 3] and ``boxes``
    float32[E, S, 4] for its S recognised steps (1 for single-view, else T), and the
    :class:`Trace`."""

    images: np.ndarray
    boxes: np.ndarray


def observe(episodes: Sequence[Episode], agent_name: str, seed: int, height: int, width: int
            ) -> Views:
    """Roll ``agent_name`` over ``episodes`` (grouped by apartment), keeping every view.

    ``single-view`` stops after the first observation; its later steps repeat the first.
    """
    env = make_env(list(episodes), height=height, width=width, cache_apartments=1)
    steps = 1 if agent_name == "single-view" else EPISODE_STEPS
    count = len(episodes)
    images = np.zeros((count, steps, height, width, 3), np.uint8)
    boxes = np.zeros((count, steps, 4), np.float32)
    visible = np.zeros((count, EPISODE_STEPS), bool)
    pixels = np.zeros((count, EPISODE_STEPS), np.int32)
    distance = np.zeros((count, EPISODE_STEPS), np.float32)
    actions = np.zeros((count, EPISODE_STEPS - 1), np.int8)
    order = sorted(range(count), key=lambda i: (episodes[i].split, episodes[i].apartment_seed))
    try:
        for i in order:
            episode = episodes[i]
            agent = make_agent(agent_name, agent_rng(agent_name, seed, episode.episode_id))
            obs, info = env.reset(options={"episode_id": episode.episode_id})
            agent.reset(obs)
            for t in range(steps):
                images[i, t], boxes[i, t] = obs["rgb"], obs["query_box"]
                visible[i, t], pixels[i, t] = bool(obs["target_visible"]), obs["target_mask"].sum()
                distance[i, t] = info["distance"]
                if t < steps - 1:
                    actions[i, t] = agent.act(obs)
                    obs, _, _, _, info = env.step(int(actions[i, t]))
    finally:
        env.close()
    if steps == 1:
        for array in (visible, pixels, distance):
            array[:, 1:] = array[:, :1]
    return Views(images=images, boxes=boxes, visible=visible, pixels=pixels, distance=distance,
                 actions=actions,
                 labels=np.array([e.target_category_index for e in episodes], np.int64),
                 difficulty=np.array([e.difficulty for e in episodes], np.int64))


def recognise(views: Views, predictor: Predictor) -> Records:
    """The recognizer's opinion on every view (a single view stands for all T steps)."""
    count, steps, height, width = views.images.shape[:4]
    out = predictor(views.images.reshape(-1, height, width, 3), views.boxes.reshape(-1, 4))
    belief = out["belief"].reshape(count, steps, -1)
    uncertainty = out["uncertainty"].reshape(count, steps)
    if steps == 1:
        belief = np.repeat(belief, EPISODE_STEPS, axis=1)
        uncertainty = np.repeat(uncertainty, EPISODE_STEPS, axis=1)
    return Records(belief=belief.astype(np.float32), uncertainty=uncertainty.astype(np.float32),
                   **views.trace())


def rollout(episodes: Sequence[Episode], agent_name: str, seed: int, predictor: Predictor,
            height: int, width: int) -> Records:
    """:func:`observe`, then :func:`recognise` with one predictor."""
    return recognise(observe(episodes, agent_name, seed, height, width), predictor)
