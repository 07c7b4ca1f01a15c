"""Config files: the shipped ones are found from any directory; a local file wins; a missing
one is named."""

import pytest

from evar.agents.ppo import load_ppo_config
from evar.errors import ConfigError


def test_a_shipped_config_loads_from_any_directory_and_a_local_one_wins(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    shipped = load_ppo_config("configs/policy/default.yaml")
    assert shipped.total_env_steps == 14400 and shipped.reward == "uncertainty"
    local = tmp_path / "configs" / "policy" / "default.yaml"
    local.parent.mkdir(parents=True)
    local.write_text("total_env_steps: 72\n")
    assert load_ppo_config("configs/policy/default.yaml").total_env_steps == 72


def test_a_missing_config_is_named(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    with pytest.raises(ConfigError, match=r"configs/policy/nope\.yaml: config file does not exist"):
        load_ppo_config("configs/policy/nope.yaml")


def test_a_yaml_syntax_error_is_one_line_naming_where(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("lr: 0.1\nnum_envs: [1,\n")
    with pytest.raises(ConfigError) as caught:
        load_ppo_config(bad)
    message = str(caught.value)
    assert "\n" not in message
    assert message.startswith(f"{bad}: not valid YAML (") and "line 3" in message
