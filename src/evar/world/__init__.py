"""The embedded 3-D world: procedural MuJoCo apartments, 27 categories, agent and rendering."""

from evar.world.gl import choose_gl_backend

choose_gl_backend()

from evar.world.agent import ACTIONS, AgentConfig, AgentPose, step_pose  # noqa: E402
from evar.world.apartment import (  # noqa: E402
    GENERATOR_VERSION,
    Apartment,
    ApartmentConfig,
    build_apartment,
)
from evar.world.categories import CATEGORIES, NUM_CLASSES, category_index  # noqa: E402
from evar.world.render import DEFAULT_VFOV_DEG, RESOLUTIONS, Frame, Renderer  # noqa: E402

__all__ = [
    "ACTIONS",
    "CATEGORIES",
    "DEFAULT_VFOV_DEG",
    "GENERATOR_VERSION",
    "NUM_CLASSES",
    "RESOLUTIONS",
    "AgentConfig",
    "AgentPose",
    "Apartment",
    "ApartmentConfig",
    "Frame",
    "Renderer",
    "build_apartment",
    "category_index",
    "step_pose",
]
