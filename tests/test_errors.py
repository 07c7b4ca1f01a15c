import pytest

from evar.agents.frames import CollectConfig
from evar.errors import ConfigError
from evar.recognition.config import TrainConfig
from evar.world.sim.kinematics import AgentConfig


@pytest.mark.parametrize(("build", "message"), [
    (lambda: AgentConfig(turn_deg=0.0), "AgentConfig.turn_deg must be a number > 0, got 0.0"),
    (lambda: AgentConfig(radius=-0.1), "AgentConfig.radius must be a number > 0, got -0.1"),
    (lambda: CollectConfig(shards=0), "CollectConfig.shards must be a number >= 1, got 0"),
    (lambda: TrainConfig(batch_size=0), "TrainConfig.batch_size must be a number >= 1, got 0"),
    (lambda: TrainConfig(lr=float("nan")), "TrainConfig.lr must be a number > 0, got nan"),
    (lambda: TrainConfig(lr="fast"), "TrainConfig.lr must be a number > 0, got 'fast'"),
])
def test_config_fields_are_checked_by_name(build, message):
    with pytest.raises(ConfigError) as error:
        build()
    assert str(error.value) == message


def test_valid_defaults_pass():
    AgentConfig(), CollectConfig(), TrainConfig()
