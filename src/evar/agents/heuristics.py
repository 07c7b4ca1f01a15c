"""The paper's heuristic agents: single-view (passive), random and fixation."""

from __future__ import annotations

import numpy as np

from evar.agents.base import Agent, AgentState, Observations, register_agent
from evar.errors import ConfigError
from evar.task import (
    ACTIONS,
    LOOK_DOWN,
    LOOK_UP,
    MOVE_FORWARD,
    TURN_LEFT,
    TURN_RIGHT,
)


@register_agent(default=True)
class SingleViewAgent(Agent):
    """The passive baseline: recognised on the first view only; it turns in place (its moves
    are ignored by the evaluator and the episode loop stops after the first view)."""

    name = "single-view"
    title = "Single-View"
    passive = True

    def act(self, observations: Observations, state: AgentState, done: np.ndarray
            ) -> tuple[np.ndarray, AgentState]:
        """Always ``turn_left``."""
        return np.full(state.batch, TURN_LEFT, np.int64), state


@register_agent(default=True)
class RandomAgent(Agent):
    """A uniformly random action every step, drawn from each environment's generator."""

    name = "random"
    title = "Random"

    @property
    def stochastic(self) -> bool:
        """Always: the actions are the seed's draws."""
        return True

    def act(self, observations: Observations, state: AgentState, done: np.ndarray
            ) -> tuple[np.ndarray, AgentState]:
        """One of the five actions per environment, uniformly."""
        actions = [int(rng.integers(len(ACTIONS))) for rng in state.rngs]
        return np.array(actions, np.int64), state


@register_agent(default=True)
class FixationAgent(Agent):
    """Turn and tilt to bring the query box to the image centre; move forward when centred.

    With ``random_forward`` > 0, that share of steps is a ``move_forward`` regardless (the
    paper collects recognizer data with 20 %). The box is centred when its centre is within
    ``tolerance`` = (horizontal, vertical) fractions of the image from the middle. The
    defaults are a little over half of what one 10 deg turn or tilt shifts the image at the
    default field of view (41.8 x 34 deg), so the agent settles instead of oscillating.
    Off-centre in both directions, it corrects the larger offset first.
    """

    name = "fixation"
    title = "Fixation"

    def __init__(self, rng: np.random.Generator | None = None, *, random_forward: float = 0.0,
                 tolerance: tuple[float, float] = (0.13, 0.16)) -> None:
        super().__init__(rng)
        if not 0 <= random_forward <= 1:
            raise ConfigError(f"random_forward must be in [0, 1], got {random_forward}")
        if len(tolerance) != 2 or not all(0 < t < 0.5 for t in tolerance):
            raise ConfigError(f"tolerance must be two fractions in (0, 0.5), got {tolerance}")
        self.random_forward = random_forward
        self.tolerance = (float(tolerance[0]), float(tolerance[1]))

    @property
    def stochastic(self) -> bool:
        """Only with random forward moves; plain fixation is a function of the views."""
        return self.random_forward > 0

    def act(self, observations: Observations, state: AgentState, done: np.ndarray
            ) -> tuple[np.ndarray, AgentState]:
        """Centre each box, then approach."""
        height, width = observations["rgb"].shape[1:3]
        boxes = np.asarray(observations["query_box"], np.float64)
        dx = ((boxes[:, 0] + boxes[:, 2]) / 2 - width / 2) / width
        dy = ((boxes[:, 1] + boxes[:, 3]) / 2 - height / 2) / height
        off_x, off_y = np.abs(dx) > self.tolerance[0], np.abs(dy) > self.tolerance[1]
        turn = off_x & ((np.abs(dx) >= np.abs(dy)) | ~off_y)
        actions = np.where(turn, np.where(dx > 0, TURN_RIGHT, TURN_LEFT),
                           np.where(off_y, np.where(dy > 0, LOOK_DOWN, LOOK_UP), MOVE_FORWARD))
        if self.random_forward:
            forced = np.array([rng.random() < self.random_forward for rng in state.rngs])
            actions = np.where(forced, MOVE_FORWARD, actions)
        return actions.astype(np.int64), state
