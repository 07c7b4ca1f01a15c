"""SIGTERM and SIGINT stop every worker: nothing keeps running after evar exits."""

import os
import signal
import subprocess
import sys
import time
import uuid
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]


def _marked(marker):
    """Processes whose environment carries ``marker``."""
    found = []
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                if marker.encode() in (entry / "environ").read_bytes():
                    found.append(int(entry.name))
            except OSError:
                continue
    return found


@pytest.mark.skipif(not Path("/proc").is_dir(), reason="needs /proc")
@pytest.mark.parametrize("command,sig,code", [("eval", signal.SIGTERM, 143),
                                              ("eval", signal.SIGINT, 130),
                                              ("demo", signal.SIGTERM, 143)])
def test_signal_stops_the_command_and_its_workers(tmp_path, command, sig, code):
    marker = f"EVAR_TEST_MARKER={uuid.uuid4().hex}"
    env = os.environ | {"EVAR_COMPILE": "off", marker.split("=")[0]: marker.split("=")[1]}
    out = tmp_path / "eval.json"
    argv = (["eval", "--agents", "fixation", "--limit", "120", "--workers", "2", "--json",
             str(out)] if command == "eval" else ["demo", "--out", str(tmp_path)])
    # a shell's background job (CI's, say) starts with SIGINT ignored, which Python keeps;
    # give the command the SIGINT of an interactive Ctrl-C
    proc = subprocess.Popen([sys.executable, "-m", "evar.cli.main", *argv], cwd=REPO, env=env,
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    # the demo renders its world tour before the evaluation's workers start: minutes on a
    # loaded 2-core machine
    deadline = time.monotonic() + 300
    while len(_marked(marker)) < 3 and time.monotonic() < deadline:  # parent + 2 workers
        time.sleep(0.2)
    assert len(_marked(marker)) >= 3, "the workers never started"
    time.sleep(1.0)
    proc.send_signal(sig)
    assert proc.wait(timeout=30) == code
    assert "finished outputs were left as they were" in proc.stderr.read()
    time.sleep(5)
    assert _marked(marker) == []
    parts = tmp_path / ("eval.json.parts" if command == "eval" else "results.json.parts")
    assert (parts / "manifest.json").exists()  # finished parts are kept for a resume
    assert not out.exists() and not (tmp_path / "results.json").exists()
