import dataclasses
import json
import tempfile
from pathlib import Path

import pytest
import torch

from evar.agents.ppo import PPOConfig
from evar.recognition.checkpoint import save_checkpoint
from evar.recognition.model import build_recognizer


def test_bench_policy_json(tmp_path, capsys):
    pytest.importorskip("sb3_contrib")
    import yaml

    from evar.cli.main import main

    torch.manual_seed(0)
    recognizer = save_checkpoint(tmp_path / "rec.safetensors", build_recognizer().eval(),
                                 resolution=(64, 80))
    config = PPOConfig(num_envs=2, vector="sync", episodes_per_rollout=1, epochs=1,
                       minibatches=1, height=64, width=80, policy_height=64, policy_width=80,
                       channels=4, hidden=16,
                       recognizer=str(recognizer), compile="off")
    path = tmp_path / "c.yaml"
    path.write_text(yaml.safe_dump(dataclasses.asdict(config)))
    out = tmp_path / "policy.json"
    sb3_folders = set(Path(tempfile.gettempdir()).glob("SB3-*"))
    assert main(["bench", "policy", "--config", str(path), "--updates", "1", "--json",
                 str(out)]) == 0
    result = json.loads(out.read_text())
    for key in ("env_steps_per_s", "env_steps_per_s_2proc", "learner_steps_per_s",
                "sb3_env_steps_per_s"):
        assert isinstance(result[key], float) and result[key] > 0, key
    assert result["num_envs"] == 2 and result["rollout_steps"] == 9 and "cores)" in result["cpu"]
    assert result["vector"] == "sync" and result["updates"] == 1
    assert set(Path(tempfile.gettempdir()).glob("SB3-*")) == sb3_folders  # no logger litter
    assert "sb3-contrib RecurrentPPO" in capsys.readouterr().out
