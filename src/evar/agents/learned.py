"""Learned agents: the PPO policy behind the agent contract, built from its checkpoint."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import torch

from evar.agents.base import Agent, AgentState, Observations, register_agent
from evar.agents.policy_net import START_ACTION, PolicyNetwork, policy_inputs, pool_views
from evar.errors import ConfigError


class PolicyAgent(Agent):
    """A trained :class:`~evar.agents.policy_net.PolicyNetwork` acting on batches.

    It acts with BatchNorm on its running statistics (eval mode; a network passed in is
    switched to it). Its memory per environment: the first view (pooled to the policy's
    input), the GRU's hidden state and the previous action; ``done`` resets them. It takes
    the policy's most likely action (``greedy=True``, the default: a deterministic agent, as
    SB3's ``deterministic=True`` evaluation; chosen on val, where it beat sampling, see
    docs/RESULTS.md), or with ``greedy=False`` samples from the policy with each
    environment's generator (so the seed matters), as PPO's training rollouts do.
    """

    title = "PPO"

    def __init__(self, checkpoint: str | Path | None, *,
                 rng: np.random.Generator | None = None, greedy: bool = True,
                 network: PolicyNetwork | None = None) -> None:
        from evar.agents.ppo import load_policy

        super().__init__(rng)
        self.checkpoint: Path | None
        self.meta: dict[str, Any]
        if network is not None:  # a network being trained (validation during training)
            self.checkpoint, self.net, self.meta = None, network.eval(), {}
        elif checkpoint is not None:
            self.checkpoint = Path(checkpoint)
            self.net, self.meta = load_policy(checkpoint)
        else:
            raise ConfigError(f"agent {self.name!r} needs a policy checkpoint")
        self.greedy = greedy

    @property
    def stochastic(self) -> bool:
        """Unless greedy: actions are draws from the policy."""
        return not self.greedy

    def initial_memory(self, batch: int) -> dict[str, Any]:
        """No first or last view yet, a zero hidden state, the start token as previous
        action."""
        return {"first": None, "view": None, "hidden": self.net.initial_hidden(batch),
                "previous": torch.full((batch,), START_ACTION, dtype=torch.long)}

    def act(self, observations: Observations, state: AgentState, done: np.ndarray
            ) -> tuple[np.ndarray, AgentState]:
        """One policy step for every environment."""
        memory = state.memory
        rgb = np.asarray(observations["rgb"])
        starts = np.asarray(done, bool)
        fresh = torch.from_numpy(starts)
        if memory["first"] is None:
            memory["first"] = pool_views(rgb, self.net.config)
        elif starts.any():
            memory["first"][fresh] = pool_views(rgb[starts], self.net.config)
        memory["previous"] = torch.where(fresh, START_ACTION, memory["previous"])
        x = policy_inputs(memory["first"], rgb, np.asarray(observations["query_box"]),
                          self.net.config)
        with torch.no_grad():
            logits, _, memory["hidden"] = self.net(x[None], memory["previous"][None],
                                                   memory["hidden"], fresh[None],
                                                   memory["view"])
        memory["view"] = x[:, 3:6]
        probs = logits[0].softmax(-1).double().numpy()
        if self.greedy:
            actions = probs.argmax(-1)
        else:
            draws = np.array([rng.random() for rng in state.rngs])
            actions = (probs.cumsum(-1) < draws[:, None]).sum(-1).clip(0, probs.shape[1] - 1)
        memory["previous"] = torch.from_numpy(actions.astype(np.int64))
        return actions.astype(np.int64), state


@register_agent(learned=True, shipped_checkpoint="checkpoints/policy-uncertainty.safetensors")
class OursAgent(PolicyAgent):
    """The paper's agent: PPO with the uncertainty-aware reward r = b_y."""

    name = "ours"
    title = ""  # Table 1 names it after its recognizer alone ("Ours")


@register_agent(learned=True, shipped_checkpoint="checkpoints/policy-binary.safetensors")
class OursBinaryAgent(PolicyAgent):
    """The ablation: PPO with the binary reward (1 when the top class is right)."""

    name = "ours-binary"
    title = "binary reward"
