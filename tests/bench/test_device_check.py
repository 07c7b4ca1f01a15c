"""The GPU machine's prepared check runs without the simulator installed."""

import subprocess
import sys
from pathlib import Path

import torch

REPO = Path(__file__).resolve().parents[2]


def test_device_check_needs_only_the_recognition_layer():
    code = ("import sys, runpy; sys.modules['mujoco'] = None; sys.modules['gymnasium'] = None; "
            "sys.argv = ['device_check.py']; "
            "runpy.run_path('benchmarks/device_check.py', run_name='__main__')")
    result = subprocess.run([sys.executable, "-c", code], cwd=REPO, capture_output=True,
                            text=True, timeout=300)
    if torch.cuda.is_available():
        assert result.returncode == 0, result.stderr[-2000:]
    else:  # it imported everything it needs, then found no GPU
        assert result.returncode == 2 and "no CUDA GPU" in result.stderr, result.stderr[-2000:]
