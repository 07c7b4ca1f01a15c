"""The paper's heuristic agents: single-view (passive), random and fixation."""

from __future__ import annotations

import math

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
from evar.world.sim.kinematics import AgentConfig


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


CENTRING_MARGIN = 0.56
"""The fixation tolerance as a share of one turn's (tilt's) image shift: over half, so that
one action never carries a box from outside the tolerance to outside it on the other side."""


def centring_tolerance(body: AgentConfig, height: int, width: int) -> tuple[float, float]:
    """(horizontal, vertical) :class:`FixationAgent` tolerances for a camera: the image-centre
    shift of one turn and of one tilt, as fractions of the image, times
    :data:`CENTRING_MARGIN`. For the shipped 36 deg camera (29.1 deg vertical) they are
    (0.152, 0.190); for world v3's 41.8 deg one (0.129, 0.161)."""
    half_h = math.tan(math.radians(body.hfov_deg) / 2)
    half_v = half_h * height / width
    return (CENTRING_MARGIN * math.tan(math.radians(body.turn_deg)) / (2 * half_h),
            CENTRING_MARGIN * math.tan(math.radians(body.tilt_deg)) / (2 * half_v))


STUCK_DIFFERENCE = 8.0
"""Mean absolute change of the frame (0-255 scale) below which a ``move_forward`` made too
little progress: a quarter metre in the open changes the camera's frame by far
more. Moves slide along what they touch, so a move cut short still changes the frame a
little; at 3.0 (world v2's value, which only caught moves stopped dead) the fixation agent
got under half of 16 % of its forward moves over the first 300 world-v3 test episodes, at
8.0 12 % (docs/WORLD.md)."""


@register_agent(default=True)
class FixationAgent(Agent):
    """Turn and tilt to bring the query box to the image centre; move forward when centred.

    The box is centred when its centre is within ``tolerance`` = (horizontal, vertical)
    fractions of the image from the middle; the default is :func:`centring_tolerance` of the
    default camera at 4:5 (H:W), so the agent settles instead of oscillating. Off-centre in
    both directions, it corrects the larger offset first. When a ``move_forward`` left the
    view almost unchanged (:data:`STUCK_DIFFERENCE`) something is in the way: for the rest
    of the episode the centred agent looks around the target instead (turning left and right
    in turn) rather than walking into it again; ``stuck_difference`` (default
    :data:`STUCK_DIFFERENCE`) is that "almost". With ``random_forward`` > 0, that share of
    steps is a ``move_forward`` regardless (the paper collects recognizer data with 20 %).
    """

    name = "fixation"
    title = "Fixation"

    def __init__(self, rng: np.random.Generator | None = None, *, random_forward: float = 0.0,
                 tolerance: tuple[float, float] | None = None,
                 stuck_difference: float = STUCK_DIFFERENCE) -> None:
        super().__init__(rng)
        if not 0 <= random_forward <= 1:
            raise ConfigError(f"random_forward must be in [0, 1], got {random_forward}")
        if not stuck_difference > 0:
            raise ConfigError(f"stuck_difference must be > 0, got {stuck_difference}")
        self.stuck_difference = float(stuck_difference)
        tolerance = tolerance or centring_tolerance(AgentConfig(), 4, 5)
        if len(tolerance) != 2 or not all(0 < t < 0.5 for t in tolerance):
            raise ConfigError(f"tolerance must be two fractions in (0, 0.5), got {tolerance}")
        self.random_forward = random_forward
        self.tolerance = (float(tolerance[0]), float(tolerance[1]))

    @property
    def stochastic(self) -> bool:
        """Only with random forward moves; plain fixation is a function of the views."""
        return self.random_forward > 0

    def _stuck(self, frames: np.ndarray, state: AgentState, done: np.ndarray) -> np.ndarray:
        """Per environment: has a forward move of this episode made no progress?"""
        memory = state.memory
        frames = frames[:, ::4, ::4].astype(np.int16)  # a coarse grid is enough to compare
        if "frame" not in memory:
            memory.update(frame=frames, action=np.full(len(frames), -1), stuck=np.zeros(
                len(frames), bool), left=np.ones(len(frames), bool))
        change = np.abs(frames - memory["frame"]).mean(axis=(1, 2, 3))
        memory["stuck"] = ~done & (memory["stuck"] | ((memory["action"] == MOVE_FORWARD)
                                                      & (change < self.stuck_difference)))
        memory["frame"] = frames
        return memory["stuck"]

    def act(self, observations: Observations, state: AgentState, done: np.ndarray
            ) -> tuple[np.ndarray, AgentState]:
        """Centre each box, then approach (or look around the target when stuck)."""
        height, width = observations["rgb"].shape[1:3]
        boxes = np.asarray(observations["query_box"], np.float64)
        dx = ((boxes[:, 0] + boxes[:, 2]) / 2 - width / 2) / width
        dy = ((boxes[:, 1] + boxes[:, 3]) / 2 - height / 2) / height
        off_x, off_y = np.abs(dx) > self.tolerance[0], np.abs(dy) > self.tolerance[1]
        turn = off_x & ((np.abs(dx) >= np.abs(dy)) | ~off_y)
        actions = np.where(turn, np.where(dx > 0, TURN_RIGHT, TURN_LEFT),
                           np.where(off_y, np.where(dy > 0, LOOK_DOWN, LOOK_UP), MOVE_FORWARD))
        memory = state.memory
        blocked = (actions == MOVE_FORWARD) & self._stuck(observations["rgb"], state, done)
        memory["left"] = np.where(done, True, memory["left"])
        actions = np.where(blocked, np.where(memory["left"], TURN_LEFT, TURN_RIGHT), actions)
        memory["left"] = np.where(blocked, ~memory["left"], memory["left"])
        if self.random_forward:
            forced = np.array([rng.random() < self.random_forward for rng in state.rngs])
            actions = np.where(forced, MOVE_FORWARD, actions)
        memory["action"] = actions
        return actions.astype(np.int64), state

    @staticmethod
    def overrule(state: AgentState, taken: np.ndarray) -> None:
        """Record that ``taken`` [B] were the actions carried out instead of the ones
        :meth:`act` chose (another agent was driving): the next step's stuck check then asks
        whether *that* move made progress. Labelling a learner's own states with the
        heuristic's choices (DAgger) needs this."""
        state.memory["action"] = np.asarray(taken, np.int64)
