"""Heuristic policies behind one interface: ``reset(obs)``, ``act(obs) -> action``.

Observations are the environment's dicts (``rgb``, ``target_mask``, ``query_box``,
``target_visible``); actions are ``Discrete(5)`` indices in the paper's order.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from typing import Any

import numpy as np

from evar.errors import UnknownNameError
from evar.world.agent import ACTIONS

MOVE_FORWARD, TURN_LEFT, TURN_RIGHT, LOOK_UP, LOOK_DOWN = range(len(ACTIONS))


class Agent(ABC):
    """A policy; agents hold no state beyond one episode."""

    name: str = ""

    @property
    def stochastic(self) -> bool:
        """Whether the seed changes the actions (if not, one rollout serves every seed)."""
        return False

    def reset(self, observation: dict[str, Any]) -> None:  # noqa: B027 - optional hook
        """Start an episode from its first observation."""

    @abstractmethod
    def act(self, observation: dict[str, Any]) -> int:
        """The next action for ``observation``."""


class SingleViewAgent(Agent):
    """The passive baseline: predicts from the first view; its moves are ignored by the
    evaluator, so it turns in place (a no-op for recognition)."""

    name = "single-view"

    def act(self, observation: dict[str, Any]) -> int:
        """Always ``turn_left`` (the evaluator uses only the first observation)."""
        return TURN_LEFT


class RandomAgent(Agent):
    """A uniformly random action every step."""

    name = "random"

    def __init__(self, rng: np.random.Generator | None = None) -> None:
        self.rng = rng or np.random.default_rng(0)

    @property
    def stochastic(self) -> bool:
        """Always: the actions are the seed's draws."""
        return True

    def act(self, observation: dict[str, Any]) -> int:
        """One of the five actions, uniformly."""
        return int(self.rng.integers(len(ACTIONS)))


class FixationAgent(Agent):
    """Turn and tilt to bring the query box to the image centre; move forward when centred.

    With ``random_forward`` > 0, that share of steps is a ``move_forward`` regardless (the
    paper collects recognizer data with 20 %). The box is centred when its centre is within
    ``tolerance`` = (horizontal, vertical) fractions of the image from the middle. The
    defaults are a little over half of what one 10 deg turn or tilt shifts the image at the
    default field of view (41.8 x 34 deg), so the agent settles instead of oscillating.
    """

    name = "fixation"

    def __init__(self, rng: np.random.Generator | None = None, *, random_forward: float = 0.0,
                 tolerance: tuple[float, float] = (0.13, 0.16)) -> None:
        if not 0 <= random_forward <= 1:
            raise ValueError(f"random_forward must be in [0, 1], got {random_forward}")
        self.rng = rng or np.random.default_rng(0)
        self.random_forward = random_forward
        self.tolerance = tolerance

    @property
    def stochastic(self) -> bool:
        """Only with random forward moves; plain fixation is a function of the views."""
        return self.random_forward > 0

    def act(self, observation: dict[str, Any]) -> int:
        """Centre the box, then approach."""
        if self.random_forward and self.rng.random() < self.random_forward:
            return MOVE_FORWARD
        height, width = observation["rgb"].shape[:2]
        x0, y0, x1, y1 = (float(v) for v in observation["query_box"])
        dx = ((x0 + x1) / 2 - width / 2) / width
        dy = ((y0 + y1) / 2 - height / 2) / height
        off_x, off_y = abs(dx) > self.tolerance[0], abs(dy) > self.tolerance[1]
        if off_x or off_y:
            if off_x and (abs(dx) >= abs(dy) or not off_y):
                return TURN_RIGHT if dx > 0 else TURN_LEFT
            return LOOK_DOWN if dy > 0 else LOOK_UP
        return MOVE_FORWARD


AGENTS: dict[str, type[Agent]] = {"single-view": SingleViewAgent, "random": RandomAgent,
                                  "fixation": FixationAgent}


def make_agent(name: str, rng: np.random.Generator | None = None, **kwargs: Any) -> Agent:
    """An agent by name; raises :class:`UnknownNameError` listing the valid names."""
    if name not in AGENTS:
        raise UnknownNameError("agent", name, list(AGENTS))
    cls = AGENTS[name]
    if cls is SingleViewAgent:
        return cls()
    return cls(rng, **kwargs)  # type: ignore[call-arg]
