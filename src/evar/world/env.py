"""The Gymnasium environment of active recognition.

Registered as ``evar/ActiveRecognition-v0`` for ``gymnasium.make`` by :func:`register_envs`
(called explicitly: importing evar registers nothing).
"""

from __future__ import annotations

import dataclasses
import math
import os
import signal
from collections import OrderedDict
from collections.abc import Iterator, Sequence
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from evar.data import split_file
from evar.errors import ConfigError, DataFileError, EvarError
from evar.task import ACTIONS, EPISODE_STEPS, GENERATOR_VERSION, SPLITS
from evar.world.episodes.records import Episode, load_episodes
from evar.world.episodes.sampling import EpisodeSampler, target_distance
from evar.world.scene.apartment import Apartment, build_apartment
from evar.world.sim.kinematics import AgentConfig, AgentPose, action_index, step_pose
from evar.world.sim.render import Renderer

ENV_ID = "evar/ActiveRecognition-v0"
TRAIN_APARTMENTS = 100_000


class UnknownEpisodeError(EvarError, KeyError):
    """``reset(options={"episode_id": ...})`` named an episode not in the file."""

    def __str__(self) -> str:
        return str(self.args[0])


def box_from_mask(mask: np.ndarray) -> np.ndarray | None:
    """``[x0, y0, x1, y1]`` (pixels, x1/y1 exclusive) around a mask's pixels, or None."""
    rows = np.flatnonzero(mask.any(axis=1))
    if rows.size == 0:
        return None
    cols = np.flatnonzero(mask.any(axis=0))
    return np.array([cols[0], rows[0], cols[-1] + 1, rows[-1] + 1], dtype=np.float32)


def _resolve_episodes(episodes: str | os.PathLike[str] | Sequence[Episode] | None,
                      split: str | None, train_pool: bool) -> list[Episode] | None:
    """The episode list, or None to sample training episodes online."""
    if episodes is not None and split is not None:
        raise ConfigError("give make_env either episodes=... or split=..., not both")
    if episodes is None:
        if split is None:
            return None
        if split not in SPLITS:
            raise ConfigError(f"unknown split {split!r}; valid: {', '.join(SPLITS)}")
        if split == "train":
            if not train_pool:
                return None
            try:
                episodes = split_file("train")
            except DataFileError:
                return None  # no pool shipped: sample online
        else:
            episodes = split_file(split)
    if isinstance(episodes, str | os.PathLike):
        return load_episodes(episodes)
    return list(episodes)


def apartment_groups(episodes: Sequence[Episode], rng: np.random.Generator
                     ) -> Iterator[Episode]:
    """Endless episodes, apartment by apartment: the apartments in a random order, each
    apartment's episodes shuffled, then a new order (as Habitat's scene-grouped episode
    iterator), so that consecutive resets rarely build a new apartment."""
    groups: dict[tuple[str, int], list[Episode]] = {}
    for episode in episodes:
        groups.setdefault((episode.split, episode.apartment_seed), []).append(episode)
    keys = list(groups)
    while True:
        for k in rng.permutation(len(keys)):
            group = groups[keys[int(k)]]
            for i in rng.permutation(len(group)):
                yield group[int(i)]


class ActiveRecognitionEnv(gym.Env[dict[str, Any], np.int64]):
    """Name the object in the query box after moving for up to 9 actions.

    Action space:
        ``Discrete(5)``: 0 ``move_forward`` (0.25 m, blocked by collisions), 1 ``turn_left``,
        2 ``turn_right`` (10 deg), 3 ``look_up``, 4 ``look_down`` (10 deg, tilt within
        +-30 deg).

    Observation space (``Dict``):
        ``rgb``: ``uint8[H, W, 3]``. ``target_mask``: ``uint8[H, W]``, 1 on the target's
        visible pixels. ``query_box``: ``float32[4]`` xyxy in pixels (x1, y1 exclusive) around
        the visible pixels; when the target is out of sight, the last box seen is held (as a
        tracker would). ``target_visible``: 0 or 1.

    Rewards:
        Always 0.0: rewards that need the recognizer live in ``evar.agents``.

    Episode end:
        An episode has T = 10 observations: ``reset`` gives the first, and the 9th ``step``
        returns ``terminated=True`` (the answer is due; there is nothing to bootstrap past
        T). ``truncated`` is always False.

    ``info`` holds ``episode_id``, ``target_category``, ``target_category_index`` (-1 for
    an open-set target),
    ``difficulty``, ``distance`` (m, agent floor position to target centre), ``pose``
    (x, y, yaw, tilt), ``step`` and ``collided``; with ``measure=True`` also the target's
    ``visible_pixels``, ``amodal_pixels`` and ``visibility`` at the agent's resolution.

    Args:
        episodes: an episodes file or a list of :class:`Episode`; or ``split`` instead:
            a shipped split (``val``, ``val-shift``, ``test``, ``test-open``) or ``train``
            (the shipped pool of pre-sampled training episodes,
            ``data/episodes/train.json.gz``; sampled online
            from the training apartments, measured at 640x800, where it is missing or with
            ``train_pool=False``). ``reset()`` without an episode id walks the episodes
            apartment by apartment in a seeded random order (:func:`apartment_groups`).
        height, width: image size (default 256x320).
        seed: seeds ``reset``'s episode choice (as ``reset(seed=...)`` does).
        measure: add per-step visibility and pixel counts to ``info``.
        cache_apartments: how many built apartments (with their renderers) to keep.
        agent: the body and action magnitudes.
        render_mode: None or ``rgb_array`` (:meth:`render` returns the last RGB view).
        train_pool: with ``split="train"``, draw from the shipped pool (default) or sample
            online.
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 4}  # noqa: RUF012 (gymnasium API)

    def __init__(self, episodes: str | os.PathLike[str] | Sequence[Episode] | None = None, *,
                 split: str | None = None, height: int = 256, width: int = 320,
                 seed: int | None = None, measure: bool = False, cache_apartments: int = 2,
                 agent: AgentConfig | None = None, render_mode: str | None = None,
                 train_pool: bool = True) -> None:
        if render_mode not in (None, "rgb_array"):
            raise ConfigError(f"render_mode must be None or 'rgb_array', got {render_mode!r}")
        if cache_apartments < 1:
            raise ConfigError(f"cache_apartments must be >= 1, got {cache_apartments}")
        self.episodes = _resolve_episodes(episodes, split, train_pool)
        if self.episodes is not None and not self.episodes:
            raise ConfigError("the episode list is empty")
        self._by_id = {e.episode_id: e for e in self.episodes or []}
        self.height, self.width = int(height), int(width)
        self.measure = measure
        self.render_mode = render_mode
        self.agent = agent or AgentConfig()
        self._cache: OrderedDict[tuple[str, int], tuple[Apartment, Renderer]] = OrderedDict()
        self._cache_size = cache_apartments
        self._samplers: OrderedDict[int, EpisodeSampler] = OrderedDict()
        self._online_sampled = 0  # numbers the walk's online episodes: ids unique in it
        self._order: Iterator[Episode] | None = None
        self.next_episode_id: str | None = None
        """The episode the next ``reset()`` replays (set per sub-environment of a vector env
        with ``set_attr("next_episode_id", ids)``); ``options={"episode_id": ...}`` wins."""
        self.observation_space = spaces.Dict({
            "rgb": spaces.Box(0, 255, (self.height, self.width, 3), dtype=np.uint8),
            "target_mask": spaces.Box(0, 1, (self.height, self.width), dtype=np.uint8),
            "query_box": spaces.Box(0.0, np.array([width, height, width, height], np.float32),
                                    (4,), dtype=np.float32),
            "target_visible": spaces.Discrete(2),
        })
        self.action_space = spaces.Discrete(len(ACTIONS))
        self.episode: Episode | None = None
        self._scene: tuple[Apartment, Renderer] | None = None
        self._pose = AgentPose(0.0, 0.0, 0.0)
        self._step = 0
        self._box = np.zeros(4, dtype=np.float32)
        self._rgb: np.ndarray | None = None
        self._seed = seed
        self._seeded = False

    # -- apartments and episodes ------------------------------------------------------------

    def _apartment(self, split: str, seed: int) -> tuple[Apartment, Renderer]:
        key = (split, seed)
        if key in self._cache:
            self._cache.move_to_end(key)
            return self._cache[key]
        apartment = build_apartment(seed, split)
        renderer = Renderer(apartment, self.height, self.width, agent=self.agent)
        self._cache[key] = (apartment, renderer)
        while len(self._cache) > self._cache_size:
            _, (_, old) = self._cache.popitem(last=False)
            old.close()
        return apartment, renderer

    def _next_episode(self, options: dict[str, Any] | None) -> Episode:
        queued, self.next_episode_id = self.next_episode_id, None
        if (options and "episode_id" in options) or queued is not None:
            episode_id = str(options["episode_id"] if options and "episode_id" in options
                             else queued)
            if episode_id not in self._by_id:
                raise UnknownEpisodeError(f"unknown episode id {episode_id!r}"
                                          + (" (training episodes are sampled online)"
                                             if self.episodes is None else ""))
            return self._by_id[episode_id]
        if options and "episode" in options:
            return options["episode"]
        skip = (options or {}).get("skip_episodes", 0)
        if isinstance(skip, bool) or not isinstance(skip, int | np.integer) or skip < 0:
            raise ConfigError(f"skip_episodes must be a whole number >= 0, got {skip!r}")
        for _ in range(int(skip)):
            self._draw_episode()  # fast-forward the walk (a resumed trainer)
        return self._draw_episode()

    def _draw_episode(self) -> Episode:
        """The next episode of the seeded walk (or sampled online)."""
        if self.episodes is not None:
            if self._order is None:
                self._order = apartment_groups(self.episodes, self.np_random)
            return next(self._order)
        return self._sample_train_episode()

    def _sample_train_episode(self) -> Episode:
        for _ in range(20):
            seed = int(self.np_random.integers(TRAIN_APARTMENTS))
            if seed not in self._samplers:
                apartment, _ = self._apartment("train", seed)  # built once, for both
                self._samplers[seed] = EpisodeSampler(apartment, agent=self.agent)
                while len(self._samplers) > self._cache_size:
                    self._samplers.popitem(last=False)[1].close()
            episode = self._samplers[seed].sample(
                self.np_random, f"train-{seed:05d}-online-{self._online_sampled:06d}")
            if episode is not None:
                self._online_sampled += 1
                return episode
        raise EvarError("could not sample a training episode in 20 apartments")

    # -- gymnasium API ----------------------------------------------------------------------

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None
              ) -> tuple[dict[str, Any], dict[str, Any]]:
        """Start an episode: ``options={"episode_id": ID}`` (or :attr:`next_episode_id`)
        replays one, ``options={"episode": Episode}`` plays that one (any episode, e.g. one
        made or edited in code, checked as a file's would be), else the next is drawn;
        ``options={"skip_episodes": n}`` first draws and discards n (a resumed trainer
        continuing its walk without replaying it)."""
        if seed is None and not self._seeded:
            seed = self._seed
        super().reset(seed=seed)
        if seed is not None:
            self._order = None  # a new seed starts a new walk
            self._online_sampled = 0  # ... and its online episodes' numbering
        self._seeded = True
        self.episode, self._scene = None, None  # a failed reset leaves no stale episode
        episode = self._next_episode(options)
        if episode.apartment_seed < 0:
            raise EvarError(f"episode {episode.episode_id} has no evar apartment "
                            f"(scene {episode.scene_id}); released MP3D episodes need Habitat")
        if abs(episode.start_tilt_deg) > self.agent.max_tilt_deg + 1e-9:
            raise EvarError(f"episode {episode.episode_id} starts at a tilt of "
                            f"{episode.start_tilt_deg} deg, beyond the agent's "
                            f"{self.agent.max_tilt_deg} deg")
        if episode.generator != GENERATOR_VERSION:
            raise EvarError(f"episode {episode.episode_id} was made by {episode.generator}, "
                            f"this evar builds {GENERATOR_VERSION} apartments; remake the "
                            "episodes with `evar episodes make`")
        apartment, renderer = self._apartment(episode.split, episode.apartment_seed)
        if not 0 <= episode.target_id < len(apartment.objects) or (
                apartment.objects[episode.target_id].category != episode.target_category):
            raise EvarError(f"episode {episode.episode_id}: target {episode.target_id} is not "
                            f"a {episode.target_category} in {apartment.apartment_id}; the "
                            "file was made by another generator version")
        self.episode = episode
        renderer.set_target(episode.target_id)
        self._scene = (apartment, renderer)  # fixed for the episode: no lookup per step
        x, y, _ = episode.start_position
        self._pose = AgentPose(x, y, episode.start_yaw,
                               math.radians(episode.start_tilt_deg))
        self._step = 0
        self._box = np.zeros(4, dtype=np.float32)
        return self._observe(renderer, apartment, collided=False)

    def step(self, action: Any) -> tuple[dict[str, Any], float, bool, bool, dict[str, Any]]:
        """Apply one action; the 9th returns ``terminated=True``."""
        if self.episode is None:
            raise EvarError("step() called before reset()")
        if self._step >= EPISODE_STEPS - 1:
            raise EvarError("step() called after the episode terminated; call reset()")
        index = action_index(action.item() if isinstance(action, np.ndarray) else action)
        assert self._scene is not None
        apartment, renderer = self._scene
        self._pose, collided = step_pose(self._pose, index, apartment.grid, self.agent)
        self._step += 1
        observation, info = self._observe(renderer, apartment, collided=collided)
        return observation, 0.0, self._step == EPISODE_STEPS - 1, False, info

    def preview(self, action: Any) -> dict[str, Any]:
        """The observation ``step(action)`` would return, without taking the step: a look
        ahead in the simulator for privileged teachers and oracles (an agent never sees it).
        The episode, pose and held box stay as they were."""
        if self.episode is None or self._scene is None:
            raise EvarError("preview() called before reset()")
        if self._step >= EPISODE_STEPS - 1:
            raise EvarError("preview() called after the episode terminated; call reset()")
        index = action_index(action.item() if isinstance(action, np.ndarray) else action)
        apartment, renderer = self._scene
        pose, _ = step_pose(self._pose, index, apartment.grid, self.agent)
        return self._view(renderer, pose, self._box)

    @staticmethod
    def _view(renderer: Renderer, pose: AgentPose, held_box: np.ndarray) -> dict[str, Any]:
        """The observation from ``pose`` (``held_box`` where the target is out of sight)."""
        frame = renderer.render(pose, target_mask=True)
        mask = frame.target_mask
        assert mask is not None
        box = box_from_mask(mask)
        return {"rgb": frame.rgb, "target_mask": mask,
                "query_box": (held_box if box is None else box).copy(),
                "target_visible": np.int64(box is not None)}

    def _observe(self, renderer: Renderer, apartment: Apartment, *, collided: bool
                 ) -> tuple[dict[str, Any], dict[str, Any]]:
        assert self.episode is not None
        observation = self._view(renderer, self._pose, self._box)
        self._box = observation["query_box"].copy()
        self._rgb = observation["rgb"]
        mask = observation["target_mask"]
        target = apartment.objects[self.episode.target_id]
        info: dict[str, Any] = {
            "episode_id": self.episode.episode_id,
            "target_category": self.episode.target_category,
            "target_category_index": self.episode.target_category_index,
            "difficulty": self.episode.difficulty,
            "distance": target_distance(self._pose.x, self._pose.y, target.center),
            "pose": (self._pose.x, self._pose.y, self._pose.yaw, self._pose.tilt),
            "step": self._step,
            "collided": collided,
        }
        if self.measure:
            visible = int(mask.sum())
            amodal = int(renderer.render_target_alone(self._pose, enlarged=True).sum())
            info.update(visible_pixels=visible, amodal_pixels=amodal,
                        visibility=visible / amodal if amodal else 0.0)
        return observation, info

    def render(self) -> np.ndarray | None:
        """The last RGB observation (``render_mode="rgb_array"``)."""
        return self._rgb if self.render_mode == "rgb_array" else None

    def close(self) -> None:
        """Free every renderer; the next call must be :meth:`reset`."""
        self.episode, self._scene = None, None
        for _, renderer in self._cache.values():
            renderer.close()
        self._cache.clear()
        for sampler in self._samplers.values():
            sampler.close()
        self._samplers.clear()


def make_env(episodes: str | os.PathLike[str] | Sequence[Episode] | None = None, *,
             split: str | None = None, height: int = 256, width: int = 320,
             seed: int | None = None, **options: Any) -> ActiveRecognitionEnv:
    """Create the environment; see :class:`ActiveRecognitionEnv` for the arguments."""
    return ActiveRecognitionEnv(episodes, split=split, height=height, width=width, seed=seed,
                                **options)


@dataclasses.dataclass(frozen=True)
class _WorkerEnv:
    """Makes one environment of a vector env. In its subprocess it first ignores SIGINT and
    SIGTERM: Ctrl-C reaches the terminal's whole process group, and a job scheduler or ``kill
    -TERM -PGID`` signals every process of the job, but the parent decides when to stop (e.g.
    after a training update's checkpoint); the worker ends when the parent closes it or its
    pipe (also when the parent dies), or on SIGKILL. The parent (``parent``, its pid), which
    makes one to read the spaces, keeps its own handlers."""

    kwargs: dict[str, Any]
    parent: int

    def __call__(self) -> ActiveRecognitionEnv:
        if os.getpid() != self.parent:
            for signum in (signal.SIGINT, signal.SIGTERM):
                signal.signal(signum, signal.SIG_IGN)
        return make_env(**self.kwargs)


def make_vector_env(num_envs: int, **kwargs: Any) -> gym.vector.AsyncVectorEnv:
    """``num_envs`` environments in subprocesses (``forkserver``: MuJoCo rendering hangs
    under ``fork``; SIGINT and SIGTERM are left to the parent process). Environment ``i`` is
    seeded with ``seed + i`` when ``seed`` is given."""
    seed = kwargs.pop("seed", None)

    def factory(i: int) -> Any:
        return _WorkerEnv(kwargs | {"seed": None if seed is None else seed + i}, os.getpid())

    return gym.vector.AsyncVectorEnv([factory(i) for i in range(num_envs)],
                                     context="forkserver")


def register_envs() -> None:
    """Register ``evar/ActiveRecognition-v0`` with gymnasium (idempotent)."""
    if ENV_ID not in gym.registry:
        gym.register(id=ENV_ID, entry_point="evar.world.env:make_env",
                     max_episode_steps=None, disable_env_checker=False)


