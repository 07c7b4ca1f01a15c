"""A non-editable install finds the shipped splits and checkpoints from any directory."""

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
SHIPPED = [REPO / "data" / "episodes" / "test.json.gz",
           REPO / "checkpoints" / "recognizer-evidential.safetensors"]


@pytest.mark.skipif(not all(p.is_file() for p in SHIPPED), reason="shipped files missing")
def test_non_editable_install_runs_eval_from_elsewhere(tmp_path):
    source = tmp_path / "source"
    for name in ("src", "data", "checkpoints", "configs"):
        shutil.copytree(REPO / name, source / name, symlinks=True,
                        ignore=shutil.ignore_patterns("*.egg-info", "__pycache__"))
    for name in ("pyproject.toml", "README.md", "LICENSE"):
        shutil.copy(REPO / name, source / name)
    target = tmp_path / "site"
    subprocess.run([sys.executable, "-m", "pip", "install", "--quiet", "--no-deps",
                    "--no-build-isolation", "--target", str(target), str(source)],
                   check=True, cwd=tmp_path)
    shutil.rmtree(source)  # nothing may come from the checkout
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    env = os.environ | {"PYTHONPATH": str(target)}
    located = subprocess.run([sys.executable, "-c", "import evar.data as d; print(d.__file__); "
                              "print(d.split_file('test'))"], env=env, cwd=elsewhere,
                             capture_output=True, text=True, check=True).stdout.split()
    assert all(Path(p).is_relative_to(target) for p in located)
    # ds_discount's calibrations travel with the recognizers
    assert (target / "evar/_shipped/checkpoints/recognizer-evidential.fusion.json").is_file()
    # and the configs, so that `--config configs/policy/default.yaml` works anywhere
    assert (target / "evar/_shipped/configs/policy/default.yaml").is_file()
    result = subprocess.run([sys.executable, "-m", "evar.cli.main", "eval", "--agents",
                             "single-view", "--limit", "3", "--json", "out.json"],
                            env=env, cwd=elsewhere, capture_output=True, text=True)
    assert result.returncode == 0, result.stderr
    rows = json.loads((elsewhere / "out.json").read_text())
    assert [(r["agent"], r["episodes"]) for r in rows] == [("single-view", 3)]
    # recorded as its repository path, which the installed package resolves to its own copy
    assert rows[0]["checkpoint"] == "checkpoints/recognizer-evidential.safetensors"
    assert rows[0]["episodes_file"] == "data/episodes/test.json.gz"
    resolved = subprocess.run([sys.executable, "-c", "import evar.data as d; print(d."
                               "recorded_file('checkpoints/recognizer-evidential.safetensors'))"],
                              env=env, cwd=elsewhere, capture_output=True, text=True,
                              check=True).stdout.strip()
    assert Path(resolved).is_relative_to(target) and Path(resolved).is_file()
