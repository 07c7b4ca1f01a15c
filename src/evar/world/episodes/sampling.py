"""Sampling episodes as the paper did: random start pose, then a random qualifying target.

A start pose (random navigable position, random heading, a camera tilt drawn from
``AgentConfig.start_tilts_deg``: level or one look down) is kept when at least
one object of the 27 categories is 3-6 m away and has >= 300 visible pixels at 640x800; one of
those is chosen uniformly, so category frequencies follow the apartments. A split may ask for a
floor of episodes per category (the test split: 40): categories short of it are topped up by
the same sampling restricted to them, in the split's apartments, then in as many new ones; a
category still short after that is named on stderr.
"""

from __future__ import annotations

import math
import sys
import zlib
from collections import Counter
from collections.abc import Collection, Sequence

import numpy as np
from tqdm import tqdm

from evar.errors import ConfigError
from evar.task import (
    CATEGORIES,
    DISTANCE_RANGE,
    GENERATOR_VERSION,
    MIN_VISIBLE_PIXELS,
    OPEN_SET_CATEGORIES,
    REFERENCE_RESOLUTION,
    difficulty_level,
    difficulty_score,
)
from evar.workers import unordered
from evar.world.episodes.records import Episode
from evar.world.scene.apartment import Apartment, build_apartment
from evar.world.sim.kinematics import AgentConfig, AgentPose
from evar.world.sim.render import Renderer

SPLIT_DEFAULTS: dict[str, tuple[int, int]] = {"test": (90, 30), "val": (50, 20),
                                               "train": (500, 10), "test-open": (60, 20),
                                               "val-shift": (50, 20)}
"""Default (apartments, episodes per apartment) of each split."""

CATEGORY_FLOORS: dict[str, int] = {"test": 40, "val": 0, "train": 0, "test-open": 0,
                                   "val-shift": 0}
"""Default minimum of episodes per category of each split (see the module docstring)."""

TOP_UP_PER_APARTMENT = 3
"""At most this many top-up episodes of one category are drawn in one apartment."""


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

    def _candidates(self, x: float, y: float, yaw: float, allowed: np.ndarray) -> list[int]:
        """Allowed targets at 3-6 m whose centre direction is near the horizontal view."""
        dx, dy = self.centers[:, 0] - x, self.centers[:, 1] - y
        dist = np.sqrt(dx**2 + dy**2 + self.centers[:, 2] ** 2)
        bearing = np.abs((np.arctan2(dy, dx) - yaw + math.pi) % (2 * math.pi) - math.pi)
        near = (dist >= DISTANCE_RANGE[0]) & (dist <= DISTANCE_RANGE[1])
        return [int(i) for i in np.flatnonzero(near & allowed
                                               & (bearing <= self.half_hfov + 0.6))]

    def _start_cells(self, allowed: np.ndarray) -> np.ndarray:
        """Navigable cells within reach (6 m on the floor) of an allowed target; all of them
        when every target is allowed. A farther start could never qualify, so restricting
        the draw to these leaves the accepted poses' distribution unchanged."""
        if allowed.all():
            return self.free
        res = self.apartment.grid.resolution
        xy = (self.free[:, ::-1] + 0.5) * res
        reach = np.zeros(len(self.free), bool)
        for cx, cy, _ in self.centers[allowed]:
            reach |= np.hypot(xy[:, 0] - cx, xy[:, 1] - cy) <= DISTANCE_RANGE[1] + res
        return self.free[reach]

    def sample(self, rng: np.random.Generator, episode_id: str, max_attempts: int = 500,
               categories: Collection[str] | None = None) -> Episode | None:
        """One episode, or None after ``max_attempts`` rejected start poses.

        ``categories``: choose the target among these only (a top-up); the acceptance rule
        is the same.
        """
        res = self.apartment.grid.resolution
        allowed = np.array([categories is None or o.category in categories
                            for o in self.targets], bool)
        cells = self._start_cells(allowed)
        if len(cells) == 0:
            return None
        for _ in range(max_attempts):
            row, col = cells[rng.integers(len(cells))]
            x = float((col + rng.random()) * res)
            y = float((row + rng.random()) * res)
            if not self.apartment.grid.is_navigable(x, y, self.agent.radius):
                continue
            yaw = float(rng.uniform(-math.pi, math.pi))
            candidates = self._candidates(x, y, yaw, allowed)
            if not candidates:
                continue
            tilts = self.agent.start_tilts_deg
            tilt = float(tilts[rng.integers(len(tilts))])
            pose = AgentPose(x, y, yaw, math.radians(tilt))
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
            start_tilt_deg=round(math.degrees(pose.tilt), 6),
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
    """``count`` episodes in apartment ``apartment_seed`` of ``split`` (deterministic).

    In ``test-open`` every other episode has an open-set target (an even ``k`` in its id),
    the others a task category's.
    """
    rng = episode_rng(split, seed, apartment_seed)
    sampler = EpisodeSampler(build_apartment(apartment_seed, split), agent=agent)
    episodes = []
    try:
        for k in range(count):
            categories = (None if split != "test-open" else
                          OPEN_SET_CATEGORIES if k % 2 == 0 else CATEGORIES)
            episode = sampler.sample(rng, f"{split}-{apartment_seed:05d}-{k:03d}",
                                     categories=categories)
            if episode is not None:
                episodes.append(episode)
    finally:
        sampler.close()
    return episodes


def sample_top_ups(split: str, apartment_seed: int, needs: dict[str, int], seed: int,
                   agent: AgentConfig | None = None) -> list[Episode]:
    """Up to ``min(need, TOP_UP_PER_APARTMENT)`` episodes of each category of ``needs``
    present in apartment ``apartment_seed`` (ids ``{split}-{apartment}-t{k}``)."""
    rng = np.random.default_rng(np.random.SeedSequence(
        [zlib.crc32(b"top-up"), zlib.crc32(split.encode()), seed, apartment_seed]))
    apartment = build_apartment(apartment_seed, split)
    present = {o.category for o in apartment.targets}
    wanted = [c for c in needs if c in present]
    episodes: list[Episode] = []
    if not wanted:
        return episodes
    sampler = EpisodeSampler(apartment, agent=agent)
    try:
        for category in wanted:
            for _ in range(min(needs[category], TOP_UP_PER_APARTMENT)):
                episode = sampler.sample(rng, f"{split}-{apartment_seed:05d}-t{len(episodes):02d}",
                                         categories=(category,))
                if episode is None:
                    break
                episodes.append(episode)
    finally:
        sampler.close()
    return episodes


Job = tuple[str, int, int | dict[str, int], int, AgentConfig | None]


def _work(job: Job) -> tuple[int, list[Episode]]:
    split, apartment_seed, count, seed, agent = job
    if isinstance(count, dict):
        return apartment_seed, sample_top_ups(split, apartment_seed, count, seed, agent)
    return apartment_seed, sample_apartment_episodes(split, apartment_seed, count, seed, agent)


def _run_jobs(jobs: list[Job], workers: int, desc: str, total: int, progress: bool
              ) -> dict[int, list[Episode]]:
    """Run sampling jobs (in ``workers`` processes), results keyed by apartment."""
    results: dict[int, list[Episode]] = {}
    bar = tqdm(total=total, desc=desc, unit="ep", disable=not progress)
    for index, episodes in unordered(_work, jobs, workers):
        results[index] = episodes
        bar.update(len(episodes))
    bar.close()
    return results


def top_up(split: str, episodes: list[Episode], floor: int, *, apartments: int, seed: int,
           workers: int, agent: AgentConfig | None, progress: bool) -> list[Episode]:
    """Episodes that bring each category of ``episodes`` to ``floor``, drawn in apartments
    ``0 .. 2 * apartments - 1`` in order, at most :data:`TOP_UP_PER_APARTMENT` per category
    and apartment; the first ones found (in apartment order) are kept."""
    counts = Counter(e.target_category for e in episodes)
    needs = {c: floor - counts[c] for c in CATEGORIES if counts[c] < floor}
    extra: list[Episode] = []
    for first in (0, apartments):  # the split's apartments, then as many new ones
        if not needs:
            break
        jobs: list[Job] = [(split, i, needs, seed, agent)
                           for i in range(first, first + apartments)]
        found = _run_jobs(jobs, workers, f"top-up ({split})", 0, progress)
        for index in sorted(found):
            for episode in found[index]:
                category = episode.target_category
                if needs.get(category, 0) > 0:
                    extra.append(episode)
                    needs[category] -= 1
        needs = {c: n for c, n in needs.items() if n > 0}
    if needs:
        short = ", ".join(f"{c} ({floor - n})" for c, n in sorted(needs.items()))
        print(f"evar: {split}: the category floor of {floor} was not reached in "
              f"{2 * apartments} apartments for {short}", file=sys.stderr)
    return extra


def balance_known_unknown(episodes: list[Episode]) -> list[Episode]:
    """As many known-category as open-set targets: the larger group loses its last ones."""
    unknown = [e for e in episodes if e.target_category in OPEN_SET_CATEGORIES]
    known = [e for e in episodes if e.target_category not in OPEN_SET_CATEGORIES]
    keep = min(len(known), len(unknown))
    kept = {id(e) for e in known[:keep] + unknown[:keep]}
    return [e for e in episodes if id(e) in kept]


def make_episodes(split: str, *, count: int | None = None, apartments: int | None = None,
                  seed: int = 0, workers: int = 1, agent: AgentConfig | None = None,
                  category_floor: int | None = None, progress: bool = True) -> list[Episode]:
    """Sample a split's episodes: ``count`` spread evenly over ``apartments`` apartments,
    then top-ups to ``category_floor`` episodes per category (:func:`top_up`).

    Defaults come from :data:`SPLIT_DEFAULTS` (test: 90 x 30, val: 50 x 20) and
    :data:`CATEGORY_FLOORS` (test: 40). Apartments are seeds ``0 .. apartments - 1`` of the
    split's own stream; the result is ordered by apartment and does not depend on
    ``workers``. ``agent`` is the body and camera the start poses are checked with (default
    ``AgentConfig()``).
    """
    if split not in SPLIT_DEFAULTS:
        raise ConfigError(f"unknown split {split!r}; valid: {', '.join(SPLIT_DEFAULTS)}")
    default_apartments, per = SPLIT_DEFAULTS[split]
    if apartments is None:
        apartments = (default_apartments if count is None else
                      max(1, min(default_apartments, math.ceil(count / per))))
    count = default_apartments * per if count is None else count
    if count < 1 or apartments < 1 or workers < 1:
        raise ConfigError("count, apartments and workers must be >= 1")
    shares = [count // apartments + (1 if i < count % apartments else 0)
              for i in range(apartments)]
    floor = CATEGORY_FLOORS[split] if category_floor is None else category_floor
    if floor < 0:
        raise ConfigError(f"category_floor must be >= 0, got {floor}")
    if floor and split == "test-open":
        raise ConfigError("test-open takes no category floor: top-ups would upset its equal "
                          "numbers of known and open-set targets")
    jobs: list[Job] = [(split, i, n, seed, agent) for i, n in enumerate(shares) if n > 0]
    results = _run_jobs(jobs, workers, f"episodes ({split})", count, progress)
    episodes = [e for index in sorted(results) for e in results[index]]
    if split == "test-open":
        episodes = balance_known_unknown(episodes)
    if floor:
        episodes += top_up(split, episodes, floor, apartments=apartments, seed=seed,
                           workers=workers, agent=agent, progress=progress)
        episodes.sort(key=lambda e: (e.apartment_seed, e.episode_id))
    return episodes
