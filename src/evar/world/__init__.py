"""The embedded 3-D world: procedural MuJoCo apartments of the task's 27 categories.

Sub-packages, each importing only those before it: :mod:`~evar.world.scene` (a seed to an
apartment's ``MjSpec``), :mod:`~evar.world.sim` (GL, kinematics, rendering),
:mod:`~evar.world.episodes` (records, files, sampling, statistics, the training pool) and the
thin Gymnasium adapter :mod:`~evar.world.env`.
"""

from evar.world.sim.gl import choose_gl_backend

choose_gl_backend()

from evar.world.env import make_env, register_envs  # noqa: E402
from evar.world.scene.apartment import Apartment, ApartmentConfig, build_apartment  # noqa: E402
from evar.world.sim.kinematics import AgentConfig, AgentPose, step_pose  # noqa: E402
from evar.world.sim.render import RESOLUTIONS, Frame, Renderer  # noqa: E402

__all__ = [
    "RESOLUTIONS",
    "AgentConfig",
    "AgentPose",
    "Apartment",
    "ApartmentConfig",
    "Frame",
    "Renderer",
    "build_apartment",
    "make_env",
    "register_envs",
    "step_pose",
]
