"""The embodied agent: pose, the paper's five actions, and collision-checked kinematics.

Conventions: world frame z-up; ``yaw`` in radians counter-clockwise from +x; ``tilt`` in
radians, positive looking up, bounded by ``AgentConfig.max_tilt_deg``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

from evar.errors import ConfigError, EvarError, require_fields
from evar.task import ACTIONS
from evar.world.scene.occupancy import OccupancyGrid


class InvalidActionError(EvarError, ValueError):
    """An action outside ``Discrete(5)``."""


@dataclass(frozen=True)
class AgentConfig:
    """Agent body and action magnitudes (paper Sec. 3; Habitat's defaults where it is silent).

    Attributes:
        forward_m: ``move_forward`` step (0.25 m).
        turn_deg: ``turn_left`` / ``turn_right`` angle (10 deg).
        tilt_deg: ``look_up`` / ``look_down`` angle (10 deg).
        max_tilt_deg: bound on |tilt| (30 deg: three looks either way).
        radius: body radius for collisions (m).
        camera_height: camera above the floor (1.0 m).
    """

    forward_m: float = 0.25
    turn_deg: float = 10.0
    tilt_deg: float = 10.0
    max_tilt_deg: float = 30.0
    radius: float = 0.18
    camera_height: float = 1.0

    def __post_init__(self) -> None:
        require_fields(self, ("forward_m", "turn_deg", "tilt_deg", "radius", "camera_height"))
        if not 0 <= self.max_tilt_deg < 90:
            raise ConfigError(f"AgentConfig.max_tilt_deg must be in [0, 90), got "
                              f"{self.max_tilt_deg}")


@dataclass(frozen=True)
class AgentPose:
    """Floor position (m), heading ``yaw`` and camera ``tilt`` (rad)."""

    x: float
    y: float
    yaw: float
    tilt: float = 0.0

    def forward(self) -> tuple[float, float]:
        """Unit heading vector on the floor."""
        return math.cos(self.yaw), math.sin(self.yaw)


def action_index(action: int | str) -> int:
    """Index of an action given by index or name; raises :class:`InvalidActionError`."""
    if isinstance(action, str):
        if action not in ACTIONS:
            raise InvalidActionError(f"unknown action {action!r}; valid: {', '.join(ACTIONS)}")
        return ACTIONS.index(action)
    try:
        index = int(action)
    except (TypeError, ValueError):
        raise InvalidActionError(f"invalid action {action!r}; expected 0-4 or a name") from None
    if index != action or not 0 <= index < len(ACTIONS):
        raise InvalidActionError(f"invalid action {action!r}; expected an integer in 0-4 "
                                 f"({', '.join(ACTIONS)})")
    return index


def _wrap(angle: float) -> float:
    return (angle + math.pi) % (2 * math.pi) - math.pi


def step_pose(pose: AgentPose, action: int | str, grid: OccupancyGrid,
              config: AgentConfig = AgentConfig()) -> tuple[AgentPose, bool]:
    """Apply one action.

    ``move_forward`` checks the path every 5 cm; if any point collides the agent does not
    move. Turns wrap yaw into ``[-pi, pi)``; tilts are clipped to the bound.

    Returns:
        ``(new_pose, collided)``.
    """
    index = action_index(action)
    name = ACTIONS[index]
    if name == "move_forward":
        fx, fy = pose.forward()
        samples = max(1, math.ceil(config.forward_m / 0.05))
        for k in range(1, samples + 1):
            d = config.forward_m * k / samples
            if not grid.is_navigable(pose.x + fx * d, pose.y + fy * d, config.radius):
                return pose, True
        return replace(pose, x=pose.x + fx * config.forward_m,
                       y=pose.y + fy * config.forward_m), False
    if name in ("turn_left", "turn_right"):
        sign = 1.0 if name == "turn_left" else -1.0
        return replace(pose, yaw=_wrap(pose.yaw + sign * math.radians(config.turn_deg))), False
    sign = 1.0 if name == "look_up" else -1.0
    bound = math.radians(config.max_tilt_deg)
    tilt = pose.tilt + sign * math.radians(config.tilt_deg)
    return replace(pose, tilt=max(-bound, min(bound, round(tilt, 12)))), False
