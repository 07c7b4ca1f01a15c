"""Agents behind one batched, stateful contract, their registry, and the one episode loop
(evaluation rollouts, first views, the recognizer's training frames)."""

from evar.agents.base import (
    AGENTS,
    Agent,
    AgentState,
    agent_entry,
    agent_names,
    agent_title,
    make_agent,
    register_agent,
)
from evar.agents.heuristics import FixationAgent, RandomAgent, SingleViewAgent
from evar.agents.loop import Rollout, episode_rng, run_episodes

__all__ = [
    "AGENTS",
    "Agent",
    "AgentState",
    "FixationAgent",
    "RandomAgent",
    "Rollout",
    "SingleViewAgent",
    "agent_entry",
    "agent_names",
    "agent_title",
    "episode_rng",
    "make_agent",
    "register_agent",
    "run_episodes",
]
