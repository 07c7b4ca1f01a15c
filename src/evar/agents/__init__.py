"""Policies and the rollouts that collect the recognizer's training frames."""

from evar.agents.policies import (
    AGENTS,
    Agent,
    FixationAgent,
    RandomAgent,
    SingleViewAgent,
    make_agent,
)

__all__ = ["AGENTS", "Agent", "FixationAgent", "RandomAgent", "SingleViewAgent", "make_agent"]
