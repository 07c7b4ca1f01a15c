import json

import pytest

from evar.cli.main import main


def test_bench_world_json(tmp_path, capsys):
    out = tmp_path / "world.json"
    assert main(["bench", "world", "--episodes", "2", "--apartments", "1", "--resets", "3",
                 "--motion-episodes", "4", "--height", "64", "--width", "80",
                 "--json", str(out)]) == 0
    result = json.loads(out.read_text())
    assert result["height"] == 64 and result["width"] == 80
    assert result["frames"] == 20  # our renderer redid every observation of the 2 episodes
    for key in ("render_fps", "render_ceiling_per_s", "env_steps_per_s", "env_steps_per_s_vec2",
                "train_resets_per_s", "build_seconds_mean", "episodes_per_s"):
        assert isinstance(result[key], float) and result[key] > 0, key
    assert isinstance(result["train_pool"], bool) and "cores)" in result["cpu"]
    assert result["motion_episodes"] == 4
    for key in ("blocked_forward_rate", "collided_forward_rate", "identical_frame_rate"):
        assert 0.0 <= result[key] <= 1.0
    assert "training resets:" in capsys.readouterr().out


def test_bench_world_refuses_zero_counts(tmp_path, capsys):
    out = tmp_path / "world.json"
    with pytest.raises(SystemExit) as exit_info:
        main(["bench", "world", "--episodes", "0", "--json", str(out)])
    assert exit_info.value.code == 2
    assert "--episodes: expected an integer >= 1, got '0'" in capsys.readouterr().err
    assert not out.exists()
