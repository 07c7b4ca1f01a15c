import numpy as np
import pytest

from evar.agents import AGENTS, FixationAgent, make_agent
from evar.agents.policies import LOOK_DOWN, LOOK_UP, MOVE_FORWARD, TURN_LEFT, TURN_RIGHT
from evar.errors import UnknownNameError


def _obs(box, height=100, width=200):
    return {"rgb": np.zeros((height, width, 3), np.uint8),
            "query_box": np.array(box, np.float32), "target_visible": 1}


@pytest.mark.parametrize("box,action", [
    ((150, 40, 190, 60), TURN_RIGHT), ((0, 40, 30, 60), TURN_LEFT),
    ((90, 0, 110, 10), LOOK_UP), ((90, 85, 110, 100), LOOK_DOWN),
    ((90, 40, 110, 60), MOVE_FORWARD),
])
def test_fixation_centres_then_approaches(box, action):
    assert FixationAgent().act(_obs(box)) == action


def test_random_forward_share():
    agent = FixationAgent(np.random.default_rng(0), random_forward=0.2)
    actions = [agent.act(_obs((0, 40, 30, 60))) for _ in range(2000)]
    assert abs(np.mean(np.array(actions) == MOVE_FORWARD) - 0.2) < 0.03


@pytest.mark.parametrize("name", sorted(AGENTS))
def test_every_agent_acts_in_range(name):
    agent = make_agent(name, np.random.default_rng(1))
    agent.reset(_obs((10, 10, 20, 20)))
    assert all(0 <= agent.act(_obs((10, 10, 20, 20))) < 5 for _ in range(20))


def test_unknown_agent():
    with pytest.raises(UnknownNameError, match="valid: single-view, random, fixation"):
        make_agent("ours")


def test_fixation_settles_instead_of_oscillating():
    # at the default FOV one 10 deg tilt moves the image ~29 % vertically; the vertical
    # tolerance must exceed half of that or the agent alternates look_up / look_down
    agent = FixationAgent()
    assert agent.act(_obs((90, 57, 110, 70))) == MOVE_FORWARD  # 13.5 % low: centred enough
    assert agent.act(_obs((90, 60, 110, 75))) == LOOK_DOWN  # 17.5 % low
