"""The embodied agent: pose, the paper's five actions, and kinematics that slide along obstacles.

Conventions: world frame z-up; ``yaw`` in radians counter-clockwise from +x; ``tilt`` in
radians, positive looking up, bounded by ``AgentConfig.max_tilt_deg``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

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
        radius: body radius for collisions (0.1 m, habitat-sim's default agent; Habitat's
            ObjectNav agent on Matterport3D is 0.18 m, with which the fixation agent's forward
            moves were blocked 18 % of the time against 11 % at 0.1 m: docs/WORLD.md).
        camera_height: camera above the floor (1.0 m, the paper's).
        hfov_deg: the camera's horizontal field of view (deg; the vertical one follows from
            the image's aspect). Chosen by measurement: docs/WORLD.md.
        sliding: ``move_forward`` slides along what it touches, as Habitat's
            ``allow_sliding`` (True); False cancels any move whose path touches anything.
        start_tilts_deg: camera tilts (deg, positive up) an episode may start at, drawn
            uniformly by the episode sampler: level or one look down ((-10, 0)), so that
            an object's height does not fix where its box sits (docs/WORLD.md).
    """

    forward_m: float = 0.25
    turn_deg: float = 10.0
    tilt_deg: float = 10.0
    max_tilt_deg: float = 30.0
    radius: float = 0.1
    camera_height: float = 1.0
    hfov_deg: float = 36.0
    sliding: bool = True
    start_tilts_deg: tuple[float, ...] = (-10.0, 0.0)

    def __post_init__(self) -> None:
        require_fields(self, ("forward_m", "turn_deg", "tilt_deg", "radius", "camera_height"))
        if not 20 <= self.hfov_deg <= 120:
            raise ConfigError(f"AgentConfig.hfov_deg must be in [20, 120], got {self.hfov_deg}")
        if not 0 <= self.max_tilt_deg < 90:
            raise ConfigError(f"AgentConfig.max_tilt_deg must be in [0, 90), got "
                              f"{self.max_tilt_deg}")
        if not self.start_tilts_deg or any(abs(t) > self.max_tilt_deg
                                           for t in self.start_tilts_deg):
            raise ConfigError("AgentConfig.start_tilts_deg must be a non-empty list of tilts "
                              f"within +-max_tilt_deg ({self.max_tilt_deg}), got "
                              f"{self.start_tilts_deg}")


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
    if isinstance(action, bool | np.bool_):  # True is 1 to Python, not an action
        raise InvalidActionError(f"invalid action {action!r}; expected 0-4 or a name")
    try:
        index = int(action)
    except (TypeError, ValueError, OverflowError):  # None, "x", an array, inf
        raise InvalidActionError(f"invalid action {action!r}; expected 0-4 or a name") from None
    if index != action or not 0 <= index < len(ACTIONS):
        raise InvalidActionError(f"invalid action {action!r}; expected an integer in 0-4 "
                                 f"({', '.join(ACTIONS)})")
    return index


def _wrap(angle: float) -> float:
    return (angle + math.pi) % (2 * math.pi) - math.pi


def _obstacle_normal(grid: OccupancyGrid, x: float, y: float, radius: float
                     ) -> tuple[float, float] | None:
    """Unit normal of what a body at ``(x, y)`` would touch: from the centroid of the
    non-navigable cells within 15 cm towards the point's cell centre (so that a straight
    wall gives its exact normal); None if there are none."""
    free = grid.navigable(radius)
    row, col = grid.cell(x, y)
    reach = 3
    rows = slice(max(row - reach, 0), min(row + reach + 1, grid.shape[0]))
    cols = slice(max(col - reach, 0), min(col + reach + 1, grid.shape[1]))
    blocked_r, blocked_c = np.nonzero(~free[rows, cols])
    if len(blocked_r) == 0:
        return None
    cy = (blocked_r.mean() + rows.start + 0.5) * grid.resolution
    cx = (blocked_c.mean() + cols.start + 0.5) * grid.resolution
    nx = (col + 0.5) * grid.resolution - cx
    ny = (row + 0.5) * grid.resolution - cy
    norm = math.hypot(nx, ny)
    return (nx / norm, ny / norm) if norm > 1e-9 else None


def _slides(grid: OccupancyGrid, x: float, y: float, step: tuple[float, float],
            radius: float) -> list[tuple[float, float]]:
    """Candidate deflections of a blocked sub-step, best first: the step less its component
    into the obstacle (Habitat's sliding), then its two axis components, larger first."""
    candidates = []
    normal = _obstacle_normal(grid, x + step[0], y + step[1], radius)
    if normal is not None:
        into = step[0] * normal[0] + step[1] * normal[1]
        if into < 0:
            candidates.append((step[0] - into * normal[0], step[1] - into * normal[1]))
    candidates += sorted([(step[0], 0.0), (0.0, step[1])], key=lambda d: -abs(d[0] + d[1]))
    return [d for d in candidates if math.hypot(*d) > 1e-3 * math.hypot(*step)]


def _move_forward(pose: AgentPose, grid: OccupancyGrid, config: AgentConfig
                  ) -> tuple[AgentPose, bool]:
    """The path in 5 cm sub-steps. With ``config.sliding`` a blocked sub-step keeps its
    component along the obstacle (:func:`_slides`); without sliding, or with nothing free,
    the motion ends there (without sliding the whole move is void, as in Habitat)."""
    fx, fy = pose.forward()
    samples = max(1, math.ceil(config.forward_m / 0.05))
    step = (fx * config.forward_m / samples, fy * config.forward_m / samples)
    x, y, collided = pose.x, pose.y, False
    for _ in range(samples):
        if grid.is_navigable(x + step[0], y + step[1], config.radius):
            x, y = x + step[0], y + step[1]
            continue
        collided = True
        if not config.sliding:
            return pose, True
        free = [d for d in _slides(grid, x, y, step, config.radius)
                if grid.is_navigable(x + d[0], y + d[1], config.radius)]
        if not free:
            break
        x, y = x + free[0][0], y + free[0][1]
    if not collided:
        x, y = pose.x + fx * config.forward_m, pose.y + fy * config.forward_m
    return replace(pose, x=x, y=y), collided


def step_pose(pose: AgentPose, action: int | str, grid: OccupancyGrid,
              config: AgentConfig = AgentConfig()) -> tuple[AgentPose, bool]:
    """Apply one action.

    ``move_forward`` goes 0.25 m along the heading, checked every 5 cm; where the body would
    touch something it slides along it (see :class:`AgentConfig` ``sliding``). Turns wrap yaw
    into ``[-pi, pi)``; tilts are clipped to the bound.

    Returns:
        ``(new_pose, collided)``: ``collided`` is True when anything shortened or deflected the
        move, as Habitat's ``collisions.is_collision``.
    """
    index = action_index(action)
    name = ACTIONS[index]
    if name == "move_forward":
        return _move_forward(pose, grid, config)
    if name in ("turn_left", "turn_right"):
        sign = 1.0 if name == "turn_left" else -1.0
        return replace(pose, yaw=_wrap(pose.yaw + sign * math.radians(config.turn_deg))), False
    sign = 1.0 if name == "look_up" else -1.0
    bound = math.radians(config.max_tilt_deg)
    tilt = pose.tilt + sign * math.radians(config.tilt_deg)
    return replace(pose, tilt=max(-bound, min(bound, round(tilt, 12)))), False
