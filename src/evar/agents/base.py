"""The agent contract: batched, stateful policies, and the one registry that builds them.

An agent acts on a batch of B environments at once::

    state = agent.initial_state(batch, rngs)           # one generator per environment
    actions, state = agent.act(observations, state, done)

``observations`` is the environments' observation dicts stacked along a first axis of B
(``rgb`` uint8[B, H, W, 3], ``target_mask`` uint8[B, H, W], ``query_box`` float32[B, 4],
``target_visible`` int64[B]), as a ``gymnasium`` vector env returns them. ``done[B]`` is True
where the observation is the first of a new episode: the agent forgets what it held for that
environment (a recurrent policy zeroes its hidden state there). ``actions`` is int64[B]
``Discrete(5)`` indices in the task's order.

What the evaluator needs to know of an agent is a property, never its name:

- ``passive``: it is recognised on its first view only (its moves are ignored);
- ``stochastic``: the seed changes its actions (if not, one rollout serves every seed);
- ``fuses_features``: the recognizer fuses internally, so late fusion is the identity.

Agents are registered by name with :func:`register_agent`; :func:`make_agent` builds one,
from its checkpoint for a learned agent.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, ClassVar, TypeVar

import numpy as np

from evar.errors import ConfigError, UnknownNameError

Observations = Mapping[str, np.ndarray]
"""A batch of observations: each key's arrays stacked along a first axis of B."""


@dataclass
class AgentState:
    """What an agent carries between steps for B environments.

    Attributes:
        rngs: one generator per environment (the agent's only source of randomness).
        memory: the agent's own per-environment arrays (e.g. a recurrent hidden state
            [B, H] and the previous actions [B]); empty for memoryless agents.
    """

    rngs: list[np.random.Generator]
    memory: dict[str, Any] = field(default_factory=dict)

    @property
    def batch(self) -> int:
        """B, the number of environments."""
        return len(self.rngs)


class Agent(ABC):
    """A policy over batches of environments (see the module docstring for the contract).

    Class attributes:
        name: the registry name.
        title: the name in tables and figures (e.g. ``Single-View``).
        passive: recognised on the first view only.
        fuses_features: its recognizer fuses the steps itself; late fusion is the identity.
    """

    name: ClassVar[str] = ""
    title: ClassVar[str] = ""  # "" names a method after its recognizer alone
    passive: ClassVar[bool] = False
    fuses_features: ClassVar[bool] = False

    def __init__(self, rng: np.random.Generator | None = None) -> None:
        self.rng = rng if rng is not None else np.random.default_rng(0)

    @property
    def stochastic(self) -> bool:
        """Whether the seed changes the actions (if not, one rollout serves every seed)."""
        return False

    def initial_state(self, batch: int, rngs: Sequence[np.random.Generator] | None = None
                      ) -> AgentState:
        """The state of ``batch`` environments at their first observation.

        ``rngs``: one generator per environment (the episode loop passes each episode's own,
        so results do not depend on batching); by default children of the agent's ``rng``.
        """
        if batch < 1:
            raise ConfigError(f"batch must be >= 1, got {batch}")
        if rngs is None:
            rngs = self.rng.spawn(batch)
        if len(rngs) != batch:
            raise ConfigError(f"expected {batch} generators, got {len(rngs)}")
        return AgentState(list(rngs), self.initial_memory(batch))

    def initial_memory(self, batch: int) -> dict[str, Any]:
        """The agent's own per-environment arrays at an episode's start (default none)."""
        return {}

    @abstractmethod
    def act(self, observations: Observations, state: AgentState, done: np.ndarray
            ) -> tuple[np.ndarray, AgentState]:
        """Actions int64[B] for a batch of observations, and the next state."""


@dataclass(frozen=True)
class AgentEntry:
    """A registered agent: its class, whether it is built from a checkpoint, the shipped
    checkpoint's path relative to the repository (learned agents) and whether ``evar eval``
    runs it by default."""

    cls: type[Agent]
    learned: bool = False
    shipped_checkpoint: str | None = None
    default: bool = False


AGENTS: dict[str, AgentEntry] = {}
"""The registry: agent name -> :class:`AgentEntry`, in registration order."""

_A = TypeVar("_A", bound=type[Agent])


def register_agent(*, learned: bool = False, shipped_checkpoint: str | None = None,
                   default: bool = False) -> Callable[[_A], _A]:
    """Class decorator adding an :class:`Agent` subclass to :data:`AGENTS` under its
    ``name``. A learned agent's class is built as ``cls(checkpoint, rng=rng, **config)``;
    any other as ``cls(rng, **config)``."""

    def add(cls: _A) -> _A:
        if not cls.name:
            raise ValueError(f"{cls.__name__} has no name")
        if cls.name in AGENTS and AGENTS[cls.name].cls is not cls:
            raise ValueError(f"an agent named {cls.name!r} is already registered")
        AGENTS[cls.name] = AgentEntry(cls, learned, shipped_checkpoint, default)
        return cls

    return add


def agent_entry(name: str) -> AgentEntry:
    """The registry entry of ``name``; raises :class:`UnknownNameError` listing the names."""
    _load_builtin_agents()
    try:
        return AGENTS[name]
    except KeyError:
        raise UnknownNameError("agent", name, list(AGENTS)) from None


def agent_names(*, default_only: bool = False, learned_only: bool = False) -> list[str]:
    """Registered agent names (only those ``evar eval`` runs by default, or only the learned
    ones, if asked)."""
    _load_builtin_agents()
    return [name for name, entry in AGENTS.items()
            if (entry.default or not default_only) and (entry.learned or not learned_only)]


def agent_title(name: str) -> str:
    """An agent's display name: its ``title`` ("" for an agent named after its recognizer
    alone, as the paper's "Ours"), or its own name if it is not registered."""
    _load_builtin_agents()
    entry = AGENTS.get(name)
    return entry.cls.title if entry else name


def make_agent(name: str, *, checkpoint: str | Path | None = None,
               rng: np.random.Generator | None = None,
               config: Mapping[str, Any] | None = None) -> Agent:
    """Build a registered agent.

    Args:
        name: a name in :data:`AGENTS`.
        checkpoint: a learned agent's checkpoint (default: its shipped one); refused for
            agents that have none.
        rng: the agent's default generator (see :meth:`Agent.initial_state`).
        config: keyword arguments of the agent's constructor (e.g. a heuristic's tolerance).

    Raises:
        UnknownNameError: for an unknown name. ConfigError: for a checkpoint given to an
        agent that takes none, or a config key the agent does not have.
    """
    entry = agent_entry(name)
    options = dict(config or {})
    factory: Any = entry.cls  # a learned agent's constructor takes its checkpoint first
    try:
        if entry.learned:
            path = checkpoint if checkpoint is not None else shipped_checkpoint(name)
            return factory(path, rng=rng, **options)
        if checkpoint is not None:
            raise ConfigError(f"agent {name!r} is not learned; it takes no checkpoint")
        return factory(rng, **options)
    except TypeError as error:
        raise ConfigError(f"agent {name!r}: {error}") from None


def shipped_checkpoint(name: str) -> Path:
    """The shipped checkpoint of agent ``name``; raises :class:`ConfigError` for an agent
    that has none."""
    from evar.data import shipped_file

    entry = agent_entry(name)
    if entry.shipped_checkpoint is None:
        raise ConfigError(f"agent {entry.cls.name!r} has no shipped checkpoint; give one")
    return shipped_file(entry.shipped_checkpoint)


def _load_builtin_agents() -> None:
    """Import the modules that register the built-in agents (once)."""
    import evar.agents.heuristics
    import evar.agents.learned  # noqa: F401
