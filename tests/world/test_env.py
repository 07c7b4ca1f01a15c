import dataclasses

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env
from gymnasium.wrappers import PassiveEnvChecker

from evar.errors import ConfigError, EvarError
from evar.task import ACTIONS, GENERATOR_VERSION
from evar.world.env import (
    ENV_ID,
    UnknownEpisodeError,
    box_from_mask,
    make_env,
    make_vector_env,
    register_envs,
)
from evar.world.episodes.sampling import make_episodes
from evar.world.sim.kinematics import InvalidActionError


@pytest.fixture(scope="module")
def episodes():
    return make_episodes("val", count=6, apartments=1, seed=5, progress=False)


@pytest.fixture(scope="module")
def env(episodes):
    environment = make_env(episodes, height=64, width=80, seed=0)
    yield environment
    environment.close()


def test_box_from_mask():
    mask = np.zeros((5, 6), np.uint8)
    mask[1:3, 2:5] = 1
    assert box_from_mask(mask).tolist() == [2, 1, 5, 3]
    assert box_from_mask(np.zeros((5, 6), np.uint8)) is None


def test_check_env(env):
    check_env(env, skip_render_check=True)


def test_episode_has_ten_observations(env, episodes):
    obs, info = env.reset(options={"episode_id": episodes[0].episode_id})
    assert obs["rgb"].shape == (64, 80, 3) and obs["target_mask"].shape == (64, 80)
    assert obs["rgb"].flags.c_contiguous  # torch.from_numpy(obs["rgb"]) works as it is
    assert obs["target_visible"] == 1 and info["step"] == 0
    assert info["target_category"] == episodes[0].target_category
    assert info["distance"] == pytest.approx(episodes[0].euclidean_distance)
    flags = []
    for _ in range(9):
        obs, reward, terminated, truncated, info = env.step(1)
        assert reward == 0.0 and isinstance(reward, float)
        assert isinstance(terminated, bool) and truncated is False
        flags.append(terminated)
    assert flags == [False] * 8 + [True]
    with pytest.raises(Exception, match="terminated"):
        env.step(0)


def test_reset_starts_at_the_episode_tilt(env, episodes):
    for episode in episodes:
        _, info = env.reset(options={"episode_id": episode.episode_id})
        assert info["pose"][3] == pytest.approx(np.radians(episode.start_tilt_deg))
    assert {e.start_tilt_deg for e in episodes} == {-10.0, 0.0}  # both drawn in 6 episodes


def test_box_is_held_when_target_leaves_view(env, episodes):
    obs, _ = env.reset(options={"episode_id": episodes[1].episode_id})
    assert obs["target_visible"] == 1
    last_seen, left = obs["query_box"], 0
    for _ in range(9):
        obs, *_ = env.step(2)  # keep turning right: 90 deg, the target leaves the view
        if obs["target_visible"]:
            last_seen = obs["query_box"]
        else:
            left += 1
            assert np.array_equal(obs["query_box"], last_seen)
            assert obs["target_mask"].sum() == 0
    assert left > 0  # the target did leave the view


def test_replay_is_identical(env, episodes):
    runs = []
    for _ in range(2):
        obs, _ = env.reset(options={"episode_id": episodes[2].episode_id})
        frames = [obs["rgb"]]
        for action in [0, 1, 3, 0, 2, 4, 0, 0, 1]:
            obs, *_ = env.step(action)
            frames.append(obs["rgb"])
        runs.append(np.stack(frames))
    assert np.array_equal(runs[0], runs[1])


def test_preview_shows_the_step_without_taking_it(env, episodes):
    with pytest.raises(EvarError, match="before reset"):
        make_env(episodes, height=64, width=80).preview(0)
    env.reset(options={"episode_id": episodes[1].episode_id})
    for action in [0, 1, 4, 0, 2, 3, 0, 1, 0]:
        previews = [env.preview(a) for a in range(5)]
        assert not np.array_equal(previews[1]["rgb"], previews[2]["rgb"])  # turns differ
        obs, *_ = env.step(action)
        for key in obs:
            assert np.array_equal(previews[action][key], obs[key]), key
    with pytest.raises(EvarError, match="terminated"):
        env.preview(0)


def test_measure_info(episodes):
    environment = make_env(episodes, height=64, width=80, measure=True)
    _, info = environment.reset(options={"episode_id": episodes[0].episode_id})
    assert 0 < info["visibility"] <= 1 and info["visible_pixels"] <= info["amodal_pixels"]
    environment.close()
    with pytest.raises(EvarError, match="before reset"):  # its renderers are freed
        environment.step(0)


def test_failed_reset_leaves_no_stale_episode(episodes):
    wrong = dataclasses.replace(episodes[1], episode_id="wrong-target", target_id=10_000)
    environment = make_env([episodes[0], wrong], height=64, width=80, cache_apartments=1)
    environment.reset(options={"episode_id": episodes[0].episode_id})
    with pytest.raises(EvarError, match="made by another generator version"):
        environment.reset(options={"episode_id": "wrong-target"})
    with pytest.raises(EvarError, match="before reset"):
        environment.step(0)
    environment.close()


def test_bad_input(env, episodes, tmp_path):
    env.reset(options={"episode_id": episodes[0].episode_id})
    with pytest.raises(InvalidActionError):
        env.step(7)
    with pytest.raises(UnknownEpisodeError, match="unknown episode id 'nope'"):
        env.reset(options={"episode_id": "nope"})
    with pytest.raises(ConfigError):
        make_env(episodes, split="val")
    with pytest.raises(Exception, match="does not exist"):
        make_env(tmp_path / "none.json.gz")
    for skip in (-1, "2", 2.5, True):
        with pytest.raises(ConfigError, match="skip_episodes must be a whole number"):
            env.reset(options={"skip_episodes": skip})
    tilted = dataclasses.replace(episodes[0], start_tilt_deg=60.0)
    with pytest.raises(EvarError, match=r"starts at a tilt of 60\.0 deg, beyond the agent's 30"):
        env.reset(options={"episode": tilted})
    # an episode of another world
    older = dataclasses.replace(episodes[0], generator="evar-apartments-3")
    with pytest.raises(EvarError, match=f"made by evar-apartments-3, this evar builds "
                                        f"{GENERATOR_VERSION}"):
        env.reset(options={"episode": older})


def test_registered_with_gymnasium_and_its_checker(episodes):
    register_envs()
    environment = gym.make(ENV_ID, episodes=episodes, height=32, width=40)
    assert any(isinstance(w, PassiveEnvChecker) for w in _wrappers(environment))
    obs, _ = environment.reset(seed=0)
    assert obs["rgb"].shape == (32, 40, 3)
    environment.close()


def _wrappers(environment):
    while isinstance(environment, gym.Wrapper):
        yield environment
        environment = environment.env


def test_docstring_states_the_spaces(env):
    """The class docstring's space description matches the spaces themselves."""
    doc = " ".join(type(env).__doc__.split())
    assert f"``Discrete({env.action_space.n})``" in doc
    for key, space in env.observation_space.spaces.items():
        assert f"``{key}``" in doc, key
        if isinstance(space, gym.spaces.Box):
            shape = {3: "[H, W, 3]", 2: "[H, W]", 1: f"[{space.shape[0]}]"}[len(space.shape)]
            assert f"``{space.dtype}{shape}``" in doc, key
        else:
            assert isinstance(space, gym.spaces.Discrete) and space.n == 2
            assert f"``{key}``: 0 or 1" in doc
    for index, name in enumerate(ACTIONS):
        assert f"{index} ``{name}``" in doc


def test_async_vector_env(episodes):
    vec = make_vector_env(2, episodes=episodes, height=32, width=40, seed=0)
    obs, _ = vec.reset(seed=0)
    assert obs["rgb"].shape == (2, 32, 40, 3)
    for _ in range(3):
        obs, rewards, _terminated, _truncated, _infos = vec.step(np.array([0, 1]))
    assert rewards.tolist() == [0.0, 0.0]
    vec.close()


def test_vector_env_workers_leave_signals_to_the_parent(episodes):
    """Ctrl-C reaches the terminal's whole process group, a scheduler's SIGTERM the whole
    job: the workers ignore both (the parent decides when to stop), so they keep stepping,
    and still end when closed."""
    import os
    import signal
    import time

    handlers = [signal.getsignal(s) for s in (signal.SIGINT, signal.SIGTERM)]
    vec = make_vector_env(2, episodes=episodes, height=32, width=40, seed=0)
    # the environment gymnasium makes here to read the spaces leaves this process's alone
    assert [signal.getsignal(s) for s in (signal.SIGINT, signal.SIGTERM)] == handlers
    try:
        vec.reset(seed=0)
        for process, signum in zip(vec.processes, (signal.SIGINT, signal.SIGTERM),
                                   strict=True):
            os.kill(process.pid, signum)
        time.sleep(0.2)
        assert all(process.is_alive() for process in vec.processes)
        obs, *_ = vec.step(np.array([0, 1]))
        assert obs["rgb"].shape == (2, 32, 40, 3)
    finally:
        vec.close()
    assert not any(process.is_alive() for process in vec.processes)


def test_train_split_draws_from_the_pool_apartment_by_apartment():
    environment = make_env(split="train", height=32, width=40, seed=3)
    assert environment.episodes is not None  # the shipped pool
    pool = {e.episode_id for e in environment.episodes}
    apartments = []
    for _ in range(25):
        _, info = environment.reset()
        assert info["episode_id"] in pool
        apartments.append(environment.episode.apartment_seed)
    environment.close()
    runs = [a for k, a in enumerate(apartments) if k == 0 or a != apartments[k - 1]]
    assert len(runs) == len(set(runs)) < 25  # each apartment's episodes come together


def test_online_training_builds_each_apartment_once(monkeypatch):
    import evar.world.env as env_module

    built = []
    original = env_module.build_apartment

    def counting(seed, split="train"):
        built.append((split, seed))
        return original(seed, split)

    monkeypatch.setattr(env_module, "build_apartment", counting)
    environment = make_env(split="train", height=32, width=40, seed=11, train_pool=False)
    obs, info = environment.reset()
    first = info["episode_id"]
    obs, info = environment.reset()
    assert info["episode_id"].startswith("train-") and obs["target_visible"] == 1
    assert info["episode_id"] != first  # online episodes have ids of their own
    assert environment.reset(seed=11)[1]["episode_id"] == first  # the same walk, the same ids
    assert 3.0 <= info["distance"] <= 6.0
    obs, *_ = environment.step(0)
    environment.close()
    assert len(built) == len(set(built)) >= 1  # the sampler and the renderer share a build
