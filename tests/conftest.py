"""Shared test settings and fixtures."""

import os
import signal

os.environ.setdefault("MUJOCO_GL", "egl")
# torch.compile costs ~30 s per process; the suite tests it explicitly (tests/recognition)
os.environ.setdefault("EVAR_COMPILE", "off")

# imported after the settings above, which the libraries read on import
import pytest
import torch
from hypothesis import settings

from evar.interrupts import raise_terminated
from evar.recognition.checkpoint import save_checkpoint
from evar.recognition.model import build_recognizer

# no per-example deadline: a loaded CI machine must not fail a property test on time (speed is
# measured by the benchmarks, never by a test)
settings.register_profile("evar", deadline=None)
settings.load_profile("evar")


@pytest.fixture(scope="session")
def tiny_recognizer(tmp_path_factory):
    """An untrained recognizer checkpoint (seed 0) for 64x80 frames, ``tiny.safetensors`` in
    a folder of its own, shared by the whole session: copy it before writing beside it."""
    torch.manual_seed(0)
    return save_checkpoint(tmp_path_factory.mktemp("recognizer") / "tiny.safetensors",
                           build_recognizer().eval(), resolution=(64, 80))


@pytest.fixture
def sigterm_terminates():
    """SIGTERM raises :class:`~evar.interrupts.Terminated` during the test, as the ``evar``
    command sets it up; the previous handler comes back after it."""
    previous = signal.signal(signal.SIGTERM, raise_terminated)
    yield
    signal.signal(signal.SIGTERM, previous)
