import numpy as np
import pytest

from evar.agents import FixationAgent, RandomAgent, SingleViewAgent, make_agent
from evar.errors import ConfigError
from evar.task import LOOK_DOWN, LOOK_UP, MOVE_FORWARD, TURN_LEFT, TURN_RIGHT


def _obs(*boxes, height=100, width=200):
    return {"rgb": np.zeros((len(boxes), height, width, 3), np.uint8),
            "query_box": np.array(boxes, np.float32),
            "target_visible": np.ones(len(boxes), np.int64)}


def _act(agent, *boxes, rngs=None):
    state = agent.initial_state(len(boxes), rngs)
    actions, _ = agent.act(_obs(*boxes), state, np.ones(len(boxes), bool))
    return actions


CASES = [((150, 40, 190, 60), TURN_RIGHT), ((0, 40, 30, 60), TURN_LEFT),
         ((90, 0, 110, 10), LOOK_UP), ((90, 85, 110, 100), LOOK_DOWN),
         ((90, 40, 110, 60), MOVE_FORWARD)]


@pytest.mark.parametrize("box,action", CASES)
def test_fixation_centres_then_approaches(box, action):
    assert _act(FixationAgent(), box).tolist() == [action]


def test_fixation_acts_on_a_batch_as_on_each_alone():
    boxes = [box for box, _ in CASES]
    assert _act(FixationAgent(), *boxes).tolist() == [action for _, action in CASES]


def test_fixation_corrects_the_larger_offset_first():
    # dx = +0.3 (right), dy = -0.4 (up): both off, |dy| larger -> tilt first
    assert _act(FixationAgent(), (150, 0, 170, 20)).tolist() == [LOOK_UP]
    # dx = +0.35, dy = +0.2: turn first
    assert _act(FixationAgent(), (160, 65, 180, 75)).tolist() == [TURN_RIGHT]


def test_random_forward_share_and_per_environment_generators():
    agent = FixationAgent(random_forward=0.2)
    rngs = [np.random.default_rng(0)]
    actions = [int(_act(agent, (0, 40, 30, 60), rngs=rngs)[0]) for _ in range(2000)]
    assert abs(np.mean(np.array(actions) == MOVE_FORWARD) - 0.2) < 0.03
    # env j of a batch draws from generator j only: the batch equals the envs alone
    seeds = [3, 4, 5]
    batched = [_act(agent, *[(0, 40, 30, 60)] * 3,
                    rngs=[np.random.default_rng(s) for s in seeds]) for _ in range(1)]
    alone = [_act(agent, (0, 40, 30, 60), rngs=[np.random.default_rng(s)])[0] for s in seeds]
    assert batched[0].tolist() == [int(a) for a in alone]


def test_random_agent_is_uniform_and_seeded():
    agent = RandomAgent()
    state = agent.initial_state(1, [np.random.default_rng(7)])
    actions = [int(agent.act(_obs((0, 0, 1, 1)), state, np.zeros(1, bool))[0][0])
               for _ in range(5000)]
    assert set(actions) == set(range(5))
    assert np.allclose(np.bincount(actions) / 5000, 0.2, atol=0.03)
    expected = np.random.default_rng(7).integers(5, size=5000)
    assert actions == expected.tolist()


def test_properties_replace_names():
    assert SingleViewAgent.passive and not RandomAgent.passive and not FixationAgent.passive
    assert RandomAgent().stochastic and not FixationAgent().stochastic
    assert FixationAgent(random_forward=0.1).stochastic
    assert not any(a.fuses_features for a in (SingleViewAgent, RandomAgent, FixationAgent))


def test_fixation_settles_instead_of_oscillating():
    # at the default 36 deg FOV one 10 deg tilt moves the image ~34 % vertically; the
    # vertical tolerance (19 %) must exceed half of that or the agent alternates look_up /
    # look_down
    assert _act(FixationAgent(), (90, 60, 110, 75)).tolist() == [MOVE_FORWARD]  # 17.5 % low
    assert _act(FixationAgent(), (90, 64, 110, 78)).tolist() == [LOOK_DOWN]  # 21 % low


@pytest.mark.parametrize("config", [{"random_forward": 1.5}, {"tolerance": (0.6, 0.1)},
                                    {"speed": 2}])
def test_bad_agent_config_is_one_error(config):
    with pytest.raises(ConfigError):
        make_agent("fixation", config=config)


def test_centring_tolerance_is_over_half_a_turn_of_the_view():
    from evar.agents.heuristics import centring_tolerance
    from evar.world import AgentConfig
    # tan(10 deg) / (2 tan(20.9 deg)) of the width is one turn's shift; 0.56 of it
    assert centring_tolerance(AgentConfig(hfov_deg=41.8), 4, 5) == pytest.approx(
        (0.1293, 0.1616), abs=1e-4)
    # the shipped 36 deg camera: tan(10) / (2 tan(18)) = 0.2713 of the width, 0.56 of it
    assert centring_tolerance(AgentConfig(), 4, 5) == pytest.approx((0.1520, 0.1899), abs=1e-4)
    wide = centring_tolerance(AgentConfig(hfov_deg=90.0), 4, 5)
    assert wide == pytest.approx((0.56 * 0.17633 / 2, 0.56 * 0.17633 / 1.6), abs=1e-4)


def test_fixation_stops_walking_into_what_blocks_it():
    agent = FixationAgent()
    centred = (90, 40, 110, 60)
    state = agent.initial_state(2)
    frames = np.zeros((2, 100, 200, 3), np.uint8)
    first, state = agent.act({**_obs(centred, centred), "rgb": frames}, state,
                             np.ones(2, bool))
    assert first.tolist() == [MOVE_FORWARD, MOVE_FORWARD]
    # env 0's view is unchanged after the move (blocked), env 1's changed (it moved)
    moved = frames.copy()
    moved[1] = 60
    second, state = agent.act({**_obs(centred, centred), "rgb": moved}, state,
                              np.zeros(2, bool))
    assert second.tolist() == [TURN_LEFT, MOVE_FORWARD]
    moved_on = moved.copy()
    moved_on[1] = 120
    third, state = agent.act({**_obs(centred, centred), "rgb": moved_on}, state,
                             np.zeros(2, bool))
    assert third.tolist() == [TURN_RIGHT, MOVE_FORWARD]  # looks around, left then right
    # a new episode in env 0 starts unblocked again
    fourth, _ = agent.act({**_obs(centred, centred), "rgb": moved_on}, state,
                          np.array([True, False]))
    assert fourth.tolist() == [MOVE_FORWARD, TURN_LEFT]  # env 1 did not move this time


def test_overrule_makes_the_stuck_check_ask_about_the_action_carried_out():
    agent = FixationAgent()
    centred = (90, 40, 110, 60)
    frames = np.zeros((2, 100, 200, 3), np.uint8)
    state = agent.initial_state(2)
    first, state = agent.act({**_obs(centred, centred), "rgb": frames}, state,
                             np.ones(2, bool))
    assert first.tolist() == [MOVE_FORWARD, MOVE_FORWARD]
    # env 0 was driven by another agent that turned instead: an unchanged view after a turn
    # says nothing about being blocked; env 1 did move forward, and was blocked
    agent.overrule(state, np.array([TURN_LEFT, MOVE_FORWARD]))
    second, _ = agent.act({**_obs(centred, centred), "rgb": frames}, state, np.zeros(2, bool))
    assert second.tolist() == [MOVE_FORWARD, TURN_LEFT]


def test_stuck_difference_sets_how_small_a_change_counts_as_blocked():
    centred = (90, 40, 110, 60)
    frames = np.zeros((1, 100, 200, 3), np.uint8)
    nudged = frames + 5  # the frame changed by 5 levels: a move cut short by sliding
    for threshold, expected in ((3.0, MOVE_FORWARD), (8.0, TURN_LEFT)):
        agent = FixationAgent(stuck_difference=threshold)
        state = agent.initial_state(1)
        first, state = agent.act({**_obs(centred), "rgb": frames}, state, np.ones(1, bool))
        assert first.tolist() == [MOVE_FORWARD]
        second, _ = agent.act({**_obs(centred), "rgb": nudged}, state, np.zeros(1, bool))
        assert second.tolist() == [expected], threshold
    with pytest.raises(ConfigError, match="stuck_difference must be > 0"):
        FixationAgent(stuck_difference=0)
