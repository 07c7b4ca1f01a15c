"""Sampling episodes as the paper did: random start pose, then a random qualifying target.

A start pose (random navigable position, random heading, level camera) is kept when at least
one object of the 27 categories is 3-6 m away and has >= 300 visible pixels at 640x800; one of
those is chosen uniformly. No re-balancing: category frequencies follow the apartments.
"""

from __future__ import annotations

import math
import multiprocessing
import zlib
from collections.abc import Sequence

import numpy as np
from tqdm import tqdm

from evar.errors import ConfigError
from evar.task import (
    DISTANCE_RANGE,
    GENERATOR_VERSION,
    MIN_VISIBLE_PIXELS,
    REFERENCE_RESOLUTION,
    difficulty_level,
    difficulty_score,
)
from evar.world.episodes.records import Episode
from evar.world.scene.apartment import Apartment, build_apartment
from evar.world.sim.kinematics import AgentConfig, AgentPose
from evar.world.sim.render import Renderer

SPLIT_DEFAULTS: dict[str, tuple[int, int]] = {"test": (90, 30), "val": (50, 20),
                                               "train": (500, 10)}
"""Default (apartments, episodes per apartment) of each split."""


def target_distance(x: float, y: float, center: Sequence[float] | np.ndarray) -> float:
    """Distance from a floor point to a target centre (the released ``euclidean_distance``)."""
    return math.sqrt((center[0] - x) ** 2 + (center[1] - y) ** 2 + center[2] ** 2)


class EpisodeSampler:
    """Samples episodes in one apartment, measuring at the reference resolution."""

    def __init__(self, apartment: Apartment, *, agent: AgentConfig | None = None) -> None:
        self.apartment = apartment
        self.agent = agent or AgentConfig()
        self.renderer = Renderer(apartment, *REFERENCE_RESOLUTION, agent=self.agent)
        self.free = np.argwhere(apartment.grid.navigable(self.agent.radius))
        self.targets = apartment.targets
        self.centers = np.array([o.center for o in self.targets]).reshape(-1, 3)
        half_v = math.radians(self.renderer.vfov_deg) / 2
        self.half_hfov = math.atan(math.tan(half_v) * REFERENCE_RESOLUTION[1]
                                   / REFERENCE_RESOLUTION[0])

    def close(self) -> None:
        """Free the renderer."""
        self.renderer.close()

    def _candidates(self, x: float, y: float, yaw: float) -> list[int]:
        """Targets at 3-6 m whose centre direction is near the horizontal field of view."""
        dx, dy = self.centers[:, 0] - x, self.centers[:, 1] - y
        dist = np.sqrt(dx**2 + dy**2 + self.centers[:, 2] ** 2)
        bearing = np.abs((np.arctan2(dy, dx) - yaw + math.pi) % (2 * math.pi) - math.pi)
        near = (dist >= DISTANCE_RANGE[0]) & (dist <= DISTANCE_RANGE[1])
        return [int(i) for i in np.flatnonzero(near & (bearing <= self.half_hfov + 0.6))]

    def sample(self, rng: np.random.Generator, episode_id: str,
               max_attempts: int = 500) -> Episode | None:
        """One episode, or None after ``max_attempts`` rejected start poses."""
        res = self.apartment.grid.resolution
        for _ in range(max_attempts):
            row, col = self.free[rng.integers(len(self.free))]
            x = float((col + rng.random()) * res)
            y = float((row + rng.random()) * res)
            if not self.apartment.grid.is_navigable(x, y, self.agent.radius):
                continue
            yaw = float(rng.uniform(-math.pi, math.pi))
            candidates = self._candidates(x, y, yaw)
            if not candidates:
                continue
            pose = AgentPose(x, y, yaw, 0.0)
            self.renderer.set_target(None)
            segmentation = self.renderer.render_segmentation(pose)
            counts = np.bincount(segmentation[segmentation >= 0],
                                 minlength=len(self.apartment.objects))
            ok = [i for i in candidates if counts[self.targets[i].index] >= MIN_VISIBLE_PIXELS]
            if not ok:
                continue
            target = self.targets[ok[int(rng.integers(len(ok)))]]
            return self._measure(episode_id, pose, target.index, int(counts[target.index]))
        return None

    def _measure(self, episode_id: str, pose: AgentPose, object_index: int,
                 visible: int) -> Episode:
        target = self.apartment.objects[object_index]
        self.renderer.set_target(object_index)
        in_window = int(self.renderer.render_target_alone(pose).sum())
        amodal = int(self.renderer.render_target_alone(pose, enlarged=True).sum())
        self.renderer.set_target(None)
        in_window, amodal = max(in_window, visible), max(amodal, in_window, visible)
        distance = target_distance(pose.x, pose.y, target.center)
        vis = visible / amodal
        score = difficulty_score(vis, distance, visible)
        category = target.category
        assert category is not None
        return Episode(
            episode_id=episode_id,
            scene_id=f"evar/{self.apartment.apartment_id}",
            split=self.apartment.split,
            apartment_seed=self.apartment.seed,
            start_position=(pose.x, pose.y, 0.0),
            start_yaw=pose.yaw,
            target_id=object_index,
            target_category=category,
            target_center=(float(target.center[0]), float(target.center[1]),
                           float(target.center[2])),
            euclidean_distance=distance,
            unocc_percent=visible / in_window,
            vis_percent=vis,
            obs_pixels_unocc=visible,
            obs_pixels_vis_all=in_window,
            obs_pixels_all=amodal,
            difficulty=difficulty_level(score),
            difficulty_score=score,
            generator=GENERATOR_VERSION,
        )


def episode_rng(split: str, seed: int, apartment_seed: int) -> np.random.Generator:
    """Generator for the episodes of one apartment of a split file with sampling ``seed``."""
    return np.random.default_rng(np.random.SeedSequence(
        [zlib.crc32(b"episodes"), zlib.crc32(split.encode()), seed, apartment_seed]))


def sample_apartment_episodes(split: str, apartment_seed: int, count: int, seed: int,
                              agent: AgentConfig | None = None) -> list[Episode]:
    """``count`` episodes in apartment ``apartment_seed`` of ``split`` (deterministic)."""
    rng = episode_rng(split, seed, apartment_seed)
    sampler = EpisodeSampler(build_apartment(apartment_seed, split), agent=agent)
    episodes = []
    try:
        for k in range(count):
            episode = sampler.sample(rng, f"{split}-{apartment_seed:05d}-{k:03d}")
            if episode is not None:
                episodes.append(episode)
    finally:
        sampler.close()
    return episodes


def _work(job: tuple[str, int, int, int, AgentConfig | None]) -> tuple[int, list[Episode]]:
    split, apartment_seed, count, seed, agent = job
    return apartment_seed, sample_apartment_episodes(split, apartment_seed, count, seed, agent)


def make_episodes(split: str, *, count: int | None = None, apartments: int | None = None,
                  seed: int = 0, workers: int = 1, agent: AgentConfig | None = None,
                  progress: bool = True) -> list[Episode]:
    """Sample a split's episodes: ``count`` spread evenly over ``apartments`` apartments.

    Defaults come from :data:`SPLIT_DEFAULTS` (test: 90 x 30, val: 50 x 20). Apartments are
    seeds ``0 .. apartments - 1`` of the split's own stream; the result is ordered by
    apartment and does not depend on ``workers``. ``agent`` is the body and camera the
    start poses are checked with (default ``AgentConfig()``).
    """
    if split not in SPLIT_DEFAULTS:
        raise ConfigError(f"unknown split {split!r}; valid: {', '.join(SPLIT_DEFAULTS)}")
    default_apartments, per = SPLIT_DEFAULTS[split]
    apartments = apartments or (default_apartments if count is None else
                                max(1, min(default_apartments, math.ceil(count / per))))
    count = default_apartments * per if count is None else count
    if count < 1 or apartments < 1 or workers < 1:
        raise ConfigError("count, apartments and workers must be >= 1")
    shares = [count // apartments + (1 if i < count % apartments else 0)
              for i in range(apartments)]
    jobs = [(split, i, n, seed, agent) for i, n in enumerate(shares) if n > 0]
    results: dict[int, list[Episode]] = {}
    bar = tqdm(total=count, desc=f"episodes ({split})", unit="ep", disable=not progress)
    if workers == 1:
        for job in jobs:
            index, episodes = _work(job)
            results[index] = episodes
            bar.update(len(episodes))
    else:
        with multiprocessing.get_context("spawn").Pool(workers) as pool:
            for index, episodes in pool.imap_unordered(_work, jobs):
                results[index] = episodes
                bar.update(len(episodes))
    bar.close()
    return [e for index in sorted(results) for e in results[index]]
