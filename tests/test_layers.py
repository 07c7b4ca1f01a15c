"""The layer contract: lower layers never import higher ones."""

import subprocess
import sys

import pytest


@pytest.mark.parametrize("module", ["evar.task", "evar.evidence", "evar.recognition"])
def test_lower_layers_import_no_simulator(module):
    """evar.recognition and evar.evidence use only evar.task of the task's definitions: a
    recognizer loads without MuJoCo (or the world) installed."""
    code = (f"import sys, {module}; "
            "bad = [m for m in sys.modules if m == 'mujoco' or m.startswith('evar.world') "
            "or m.startswith('evar.agents') or m.startswith('evar.evaluation')]; "
            "print(','.join(bad)); sys.exit(1 if bad else 0)")
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert result.returncode == 0, f"{module} imported {result.stdout.strip()}"
