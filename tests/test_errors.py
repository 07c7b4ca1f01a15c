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



def test_an_unknown_name_survives_a_trip_to_a_worker_process():
    """Raised in a spawn worker, an UnknownNameError is pickled back to the parent whole."""
    import pickle

    from evar.errors import UnknownNameError

    error = pickle.loads(pickle.dumps(UnknownNameError("agent", "fixaton", ["fixation"])))
    assert isinstance(error, UnknownNameError) and error.valid == ("fixation",)
    assert str(error) == "unknown agent 'fixaton'; valid: fixation"


def test_an_overflowing_integer_option_is_a_usage_error(capsys):
    from evar.cli.main import main

    with pytest.raises(SystemExit) as exit_info:
        main(["bench", "fusion", "--batches", "1e400"])
    assert exit_info.value.code == 2
    assert "expected comma-separated integers, got '1e400'" in capsys.readouterr().err


@pytest.mark.parametrize("command,message", [
    ("policy train --config {dir} --out {dir}/out", "cannot read the config file"),
    ("report {dir} --out {dir}/out", "cannot read the results file"),
])
def test_a_directory_given_as_an_input_file_is_one_line(tmp_path, capsys, command, message):
    from evar.cli.main import main

    assert main(command.format(dir=tmp_path).split()) == 2
    err = capsys.readouterr().err
    assert err.startswith("evar: error:") and err.count("\n") == 1 and message in err, err


def test_export_refuses_to_overwrite_its_input(tmp_path, tiny_recognizer, capsys):
    import shutil

    from evar.cli.main import main

    checkpoint = shutil.copy(tiny_recognizer, tmp_path / "last.safetensors")
    before = checkpoint.read_bytes()
    assert main(["recognizer", "export", "--checkpoint", str(checkpoint), "--out",
                 str(checkpoint)]) == 2
    assert "is the file being read" in capsys.readouterr().err
    assert checkpoint.read_bytes() == before
