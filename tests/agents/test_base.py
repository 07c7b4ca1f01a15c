import numpy as np
import pytest

from evar.agents import AGENTS, Agent, agent_names, agent_title, make_agent, register_agent
from evar.errors import ConfigError, UnknownNameError
from evar.task import ACTIONS


def _obs(batch):
    return {"rgb": np.zeros((batch, 16, 16, 3), np.uint8),
            "query_box": np.tile(np.array([1, 1, 4, 4], np.float32), (batch, 1)),
            "target_visible": np.ones(batch, np.int64)}


def _policy_checkpoint(path):
    """A freshly initialised policy checkpoint at the observations' 16x16."""
    import torch

    from evar.agents.policy_net import PolicyNetwork
    from evar.agents.ppo import PPOConfig, save_policy

    torch.manual_seed(0)
    config = PPOConfig(height=16, width=16, policy_height=16, policy_width=16, hidden=8,
                       channels=4)
    return save_policy(path, PolicyNetwork(config.policy_config()).eval(), config=config,
                       update=0, env_steps=0, history=[], recognizer_sha256="")


@pytest.mark.parametrize("name", agent_names())
def test_every_agent_meets_the_contract(name, tmp_path):
    """Actions in range, shaped [B], int64; the same seed gives the same actions."""
    from evar.agents import agent_entry

    checkpoint = (_policy_checkpoint(tmp_path / "p.safetensors")
                  if agent_entry(name).learned else None)
    runs = []
    for _ in range(2):
        agent = make_agent(name, checkpoint=checkpoint)
        state = agent.initial_state(3, [np.random.default_rng(s) for s in (1, 2, 3)])
        done = np.ones(3, bool)
        actions = []
        for _ in range(9):
            chosen, state = agent.act(_obs(3), state, done)
            done = np.zeros(3, bool)
            assert chosen.shape == (3,) and chosen.dtype == np.int64
            assert ((0 <= chosen) & (chosen < len(ACTIONS))).all()
            actions.append(chosen.tolist())
        runs.append(actions)
    assert runs[0] == runs[1]


def test_unknown_agent_lists_the_registry():
    with pytest.raises(UnknownNameError, match="valid: single-view, random, fixation"):
        make_agent("ours-nope")


def test_heuristics_take_no_checkpoint(tmp_path):
    with pytest.raises(ConfigError, match="takes no checkpoint"):
        make_agent("fixation", checkpoint=tmp_path / "x.safetensors")


def test_initial_state_needs_one_generator_per_environment():
    with pytest.raises(ConfigError, match="expected 2 generators"):
        make_agent("random").initial_state(2, [np.random.default_rng(0)])
    with pytest.raises(ConfigError):
        make_agent("random").initial_state(0)


def test_registering_an_agent_touches_one_registry(tmp_path):
    """A new agent is one decorated class: make_agent, names and titles then know it."""

    @register_agent(learned=True)
    class Stubborn(Agent):
        name = "test-stubborn"
        title = "Stubborn"

        def __init__(self, checkpoint, *, rng=None, action=0):
            super().__init__(rng)
            self.checkpoint, self.action = checkpoint, action

        def act(self, observations, state, done):
            return np.full(state.batch, self.action, np.int64), state

    try:
        agent = make_agent("test-stubborn", checkpoint=tmp_path / "p.safetensors",
                           config={"action": 3})
        assert agent.checkpoint == tmp_path / "p.safetensors"
        assert agent.act(_obs(2), agent.initial_state(2), np.ones(2, bool))[0].tolist() == [3, 3]
        assert "test-stubborn" in agent_names() and "test-stubborn" not in agent_names(
            default_only=True)
        assert agent_title("test-stubborn") == "Stubborn"
        with pytest.raises(ConfigError, match="no shipped checkpoint"):
            make_agent("test-stubborn")
    finally:
        del AGENTS["test-stubborn"]
