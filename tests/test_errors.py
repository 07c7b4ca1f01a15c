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
    (lambda: TrainConfig(lr=float("nan")), "TrainConfig.lr must be float (finite), got nan"),
    (lambda: TrainConfig(lr="fast"), "TrainConfig.lr must be float (finite), got 'fast'"),
])
def test_config_fields_are_checked_by_name(build, message):
    with pytest.raises(ConfigError) as error:
        build()
    assert str(error.value) == message


def test_valid_defaults_pass():
    AgentConfig(), CollectConfig(), TrainConfig()


@pytest.mark.parametrize("line,message", [
    ("lr: .inf", "TrainConfig.lr must be float (finite), got inf"),
    ("momentum: -1", "momentum must be in [0, 1)"),
    ("weight_decay: -1", "weight_decay >= 0"),
    ("batch_size: 2.5", "TrainConfig.batch_size must be int, got 2.5"),
    ("seed: abc", "TrainConfig.seed must be int, got 'abc'"),
    ("threads: -1", "threads and seed must be >= 0"),
    ('bf16: "false"', "TrainConfig.bf16 must be bool | None, got 'false'"),
    ("iterations: 1e3", "TrainConfig.iterations must be int, got '1e3'"),
])
def test_yaml_values_are_checked_not_coerced(tmp_path, line, message, capsys):
    from evar.cli.main import main

    config = tmp_path / "c.yaml"
    config.write_text(line + "\n")
    code = main(["recognizer", "train", "--config", str(config), "--out", str(tmp_path / "r")])
    err = capsys.readouterr().err
    assert code == 2 and err.count("\n") == 1 and message in err, err
    assert not (tmp_path / "r").exists()

