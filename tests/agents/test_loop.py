import numpy as np
import pytest

from evar.agents import FixationAgent, make_agent, run_episodes
from evar.agents.first_views import render_first_views
from evar.errors import ConfigError
from evar.task import EPISODE_STEPS, TURN_LEFT
from evar.world.env import make_env

H, W = 48, 60


def _manual(episodes, agent_name, seed):
    """The loop written out by hand for one environment: reset, act, step."""
    from evar.agents.loop import episode_rng

    env = make_env(list(episodes), height=H, width=W)
    agent = make_agent(agent_name)
    actions = []
    for episode in episodes:
        obs, _ = env.reset(options={"episode_id": episode.episode_id})
        state = agent.initial_state(1, [episode_rng(agent_name, seed, episode.episode_id)])
        done = np.ones(1, bool)
        row = []
        for _ in range(EPISODE_STEPS - 1):
            batch = {k: np.asarray(v)[None] for k, v in obs.items()}
            chosen, state = agent.act(batch, state, done)
            done = np.zeros(1, bool)
            row.append(int(chosen[0]))
            obs, *_ = env.step(row[-1])
        actions.append(row)
    env.close()
    return np.array(actions)


@pytest.mark.parametrize("agent_name", ["random", "fixation"])
def test_loop_matches_the_loop_by_hand_at_any_batch(episodes, agent_name):
    expected = _manual(episodes, agent_name, seed=5)
    for batch in (1, 2, 4):
        rollout = run_episodes(episodes, make_agent(agent_name), height=H, width=W, seed=5,
                               batch=batch)
        assert rollout.episode_ids == [e.episode_id for e in episodes]
        assert np.array_equal(rollout.actions, expected), batch
    assert rollout.images.shape == (len(episodes), EPISODE_STEPS, H, W, 3)
    assert rollout.labels.tolist() == [e.target_category_index for e in episodes]
    assert not rollout.collided[:, 0].any()


def test_vector_env_gives_the_same_rollout(episodes):
    from evar.world.env import make_vector_env

    expected = run_episodes(episodes, make_agent("random"), height=H, width=W, seed=2,
                            batch=2)
    vec = make_vector_env(2, episodes=list(episodes), height=H, width=W, cache_apartments=1)
    try:
        got = run_episodes(episodes, make_agent("random"), height=H, width=W, seed=2,
                           envs=vec)
    finally:
        vec.close()
    for name in ("actions", "boxes", "pixels", "distance", "poses", "images"):
        assert np.array_equal(getattr(got, name), getattr(expected, name)), name


def test_previews_show_what_each_action_would_have(episodes):
    from evar.world.env import make_vector_env

    count = len(episodes)
    plain = run_episodes(episodes, make_agent("random"), height=H, width=W, seed=3, batch=2)
    looked = run_episodes(episodes, make_agent("random"), height=H, width=W, seed=3, batch=3,
                          record_previews=True)
    assert plain.previews is None
    assert np.array_equal(looked.actions, plain.actions)  # looking ahead changes nothing
    assert looked.previews.shape == (count, EPISODE_STEPS - 1, 5, H, W, 3)
    taken = looked.actions.astype(int)
    e, t = np.meshgrid(np.arange(count), np.arange(EPISODE_STEPS - 1), indexing="ij")
    # the action taken's preview is the next view
    assert np.array_equal(looked.previews[e, t, taken], looked.images[:, 1:])
    assert np.array_equal(looked.preview_boxes[e, t, taken], looked.boxes[:, 1:])
    vec = make_vector_env(2, episodes=list(episodes), height=H, width=W, cache_apartments=1)
    try:
        got = run_episodes(episodes, make_agent("random"), height=H, width=W, seed=3,
                           envs=vec, record_previews=True)
    finally:
        vec.close()
    assert np.array_equal(got.previews, looked.previews)
    with pytest.raises(ConfigError, match="passive"):
        run_episodes(episodes, make_agent("single-view"), height=H, width=W,
                     record_previews=True)


def test_trace_is_consistent_with_views(episodes):
    rollout = run_episodes(episodes, FixationAgent(), height=H, width=W, record_masks=True)
    assert rollout.masks is not None
    assert np.array_equal(rollout.pixels, rollout.masks.sum(axis=(2, 3)))
    assert np.array_equal(rollout.visible, rollout.pixels > 0)
    # a visible target's box holds all its mask pixels
    e, t = np.argwhere(rollout.visible)[0]
    x0, y0, x1, y1 = rollout.boxes[e, t].astype(int)
    assert rollout.masks[e, t].sum() == rollout.masks[e, t, y0:y1, x0:x1].sum() > 0


def test_passive_agent_is_seen_once_and_its_trace_repeats(episodes):
    rollout = run_episodes(episodes, make_agent("single-view"), height=H, width=W)
    assert rollout.views == 1 and rollout.images.shape[1] == 1
    assert not rollout.actions.any()  # it never acted
    assert (rollout.distance == rollout.distance[:, :1]).all()
    assert TURN_LEFT != 0  # (its act() would turn: the loop did not call it)
    views = render_first_views(episodes, H, W, progress=False)
    assert np.array_equal(views["images"], rollout.images[:, 0])
    assert np.array_equal(views["boxes"], rollout.boxes[:, 0])


def test_shared_generator_is_drawn_episode_after_episode(episodes):
    agent = FixationAgent(random_forward=0.5)
    a = run_episodes(episodes, agent, height=H, width=W,
                     rngs=[np.random.default_rng(1)] * len(episodes), record_images=False)
    b = run_episodes(episodes, agent, height=H, width=W,
                     rngs=[np.random.default_rng(1)] * len(episodes), record_images=False)
    assert np.array_equal(a.actions, b.actions) and a.images.shape[1] == 0


def test_bad_arguments(episodes):
    with pytest.raises(ConfigError, match="one generator per episode"):
        run_episodes(episodes, FixationAgent(), height=H, width=W,
                     rngs=[np.random.default_rng(0)])
    with pytest.raises(ConfigError, match="batch"):
        run_episodes(episodes, FixationAgent(), height=H, width=W, batch=0)
