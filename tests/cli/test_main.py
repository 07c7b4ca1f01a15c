import json
import subprocess
import sys

import pytest

from evar.cli.main import main


def test_help_lists_commands(capsys):
    with pytest.raises(SystemExit) as exit_info:
        main(["--help"])
    assert exit_info.value.code == 0
    out = capsys.readouterr().out
    assert "bench" in out and "demo" in out


def test_wrong_rule_is_one_line_exit_2(capsys):
    with pytest.raises(SystemExit) as exit_info:
        main(["bench", "fusion", "--rule", "mean"])
    assert exit_info.value.code == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "invalid choice: 'mean'" in err and "Traceback" not in err


def test_bad_batches_is_one_line_exit_2(capsys):
    with pytest.raises(SystemExit) as exit_info:
        main(["bench", "fusion", "--batches", "0,x"])
    assert exit_info.value.code == 2
    assert capsys.readouterr().err.count("\n") == 1


def test_bench_fusion_writes_json(tmp_path, capsys):
    out = tmp_path / "sub" / "fusion.json"
    assert main(["bench", "fusion", "--batches", "1,64", "--min-time", "0.01",
                 "--json", str(out)]) == 0
    result = json.loads(out.read_text())
    assert [row["batch"] for row in result["results"]] == [1, 64]
    assert result["steps"] == 10 and result["num_classes"] == 27 and result["rule"] == "ds"
    for row in result["results"]:
        assert row["fused_per_s"] > 0 and row["elementwise_per_s"] > 0
        assert row["input_bytes"] == row["batch"] * 10 * 28 * 4
    assert not list(out.parent.glob(".*.tmp"))


def test_unwritable_json_path_is_one_line_exit_2(tmp_path, capsys):
    blocker = tmp_path / "file"
    blocker.write_text("x")
    code = main(["bench", "fusion", "--batches", "1", "--min-time", "0.01",
                 "--json", str(blocker / "out.json")])
    assert code == 2
    err = capsys.readouterr().err
    assert err.startswith("evar: error: cannot write") and err.count("\n") == 1


def test_installed_console_script_runs():
    result = subprocess.run([sys.executable, "-m", "evar.cli.main", "--version"],
                            capture_output=True, text=True, check=False)
    assert result.returncode == 0 and result.stdout.startswith("evar ")


@pytest.mark.slow
def test_demo_runs_end_to_end(tmp_path, capsys):
    from pathlib import Path

    if not Path("checkpoints/recognizer-evidential.safetensors").exists():
        pytest.skip("no shipped recognizer")
    assert main(["demo", "--out", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert "Table 1" in out and (tmp_path / "report" / "index.html").exists()
    assert "| Ours + Fixation (ours, 600 episodes" in out and "| Softmax + Fixation (ours" in out


@pytest.mark.parametrize("argv,message", [
    (["eval", "--limit", "0", "--json", "x.json"], "--limit: expected an integer >= 1, got '0'"),
    (["eval", "--limit", "-1", "--json", "x.json"], "expected an integer >= 1, got '-1'"),
    (["eval", "--workers", "-3", "--json", "x.json"], "expected an integer >= 1"),
    (["eval", "--limit", "2.5", "--json", "x.json"], "expected an integer, got '2.5'"),
    (["recognizer", "eval", "--limit", "-998", "--json", "x.json"], "expected an integer >= 1"),
    (["report", "x.json", "--out", "r", "--filmstrips", "-3"], "expected an integer >= 0"),
    (["bench", "fusion", "--classes", "0"], "expected an integer >= 1, got '0'"),
    (["episodes", "make", "--split", "val", "--count", "0", "--out", "e.json.gz"],
     "expected an integer >= 1"),
    (["world", "preview", "--out", "o", "--seed", "abc"], "expected an integer, got 'abc'"),
])
def test_counts_must_be_integers_in_range(argv, message, capsys, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    with pytest.raises(SystemExit) as exit_info:
        main(argv)
    err = capsys.readouterr().err
    assert exit_info.value.code == 2 and err.count("\n") == 1 and message in err
    assert not any(tmp_path.iterdir())  # nothing was written


def test_a_closed_pipe_ends_quietly(monkeypatch, capsys):
    """`evar ... | head`: the reader stops, the command ends without an error message."""
    import evar.cli.bench as bench_cli

    def reader_gone(args):
        raise BrokenPipeError(32, "Broken pipe")

    monkeypatch.setattr(bench_cli, "run_fusion", reader_gone)
    assert main(["bench", "fusion"]) == 141
    assert capsys.readouterr().err == ""


def test_demo_refuses_an_unwritable_out_before_any_work(tmp_path, capsys):
    taken = tmp_path / "a-file"
    taken.write_text("x")
    assert main(["demo", "--out", str(taken)]) == 2
    out, err = capsys.readouterr()
    assert out == "" and err.count("\n") == 1 and f"cannot write to {taken}" in err
