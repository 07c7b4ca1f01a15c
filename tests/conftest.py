"""Shared test settings."""

import os

os.environ.setdefault("MUJOCO_GL", "egl")
# torch.compile costs ~30 s per process; the suite tests it explicitly (tests/recognition)
os.environ.setdefault("EVAR_COMPILE", "off")
