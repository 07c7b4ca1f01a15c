import math

import numpy as np
import pytest

from evar.world.scene.layout import FloorPlan, Room
from evar.world.scene.occupancy import OccupancyGrid
from evar.world.sim.kinematics import (
    ACTIONS,
    AgentConfig,
    AgentPose,
    InvalidActionError,
    action_index,
    step_pose,
)

RADIUS = AgentConfig().radius


def _open_pose(apartment, clearance=1.0):
    """A pose in a room centre, facing +x, with ``clearance`` m of free floor ahead."""
    nav = apartment.grid.navigable(RADIUS)
    res = apartment.grid.resolution
    for room in sorted(apartment.plan.rooms, key=lambda r: -r.area):
        for y in np.arange(room.y0 + 0.5, room.y1 - 0.5, 0.1):
            for x in np.arange(room.x0 + 0.5, room.x1 - 0.5 - clearance, 0.1):
                cells = [apartment.grid.cell(x + d, y) for d in np.arange(0, clearance, res)]
                if all(nav[c] for c in cells):
                    return AgentPose(float(x), float(y), 0.0)
    raise AssertionError("no open pose")


def test_action_order_matches_paper():
    assert ACTIONS == ("move_forward", "turn_left", "turn_right", "look_up", "look_down")


def test_move_forward_is_quarter_metre_along_heading(apartment):
    start = _open_pose(apartment)
    for yaw in (0.0, math.radians(30)):
        pose = AgentPose(start.x, start.y, yaw)
        if not apartment.grid.is_navigable(start.x + 0.25 * math.cos(yaw),
                                           start.y + 0.25 * math.sin(yaw), RADIUS):
            continue
        moved, collided = step_pose(pose, "move_forward", apartment.grid)
        assert not collided
        assert moved.x == pytest.approx(start.x + 0.25 * math.cos(yaw), abs=1e-12)
        assert moved.y == pytest.approx(start.y + 0.25 * math.sin(yaw), abs=1e-12)
        assert moved.yaw == yaw and moved.tilt == 0.0


def test_turns_are_ten_degrees_and_wrap(apartment):
    pose = AgentPose(1.0, 1.0, math.radians(175))
    left, _ = step_pose(pose, 1, apartment.grid)
    assert left.yaw == pytest.approx(math.radians(-175))
    right, _ = step_pose(left, 2, apartment.grid)
    assert right.yaw == pytest.approx(math.radians(175))
    assert (right.x, right.y) == (1.0, 1.0)


def test_tilt_is_bounded(apartment):
    pose = AgentPose(1.0, 1.0, 0.0)
    for _ in range(5):
        pose, _ = step_pose(pose, "look_up", apartment.grid)
    assert pose.tilt == pytest.approx(math.radians(30))
    for _ in range(8):
        pose, _ = step_pose(pose, "look_down", apartment.grid)
    assert pose.tilt == pytest.approx(math.radians(-30))
    config = AgentConfig(max_tilt_deg=10)
    up, _ = step_pose(AgentPose(1, 1, 0), "look_up", apartment.grid, config)
    up, _ = step_pose(up, "look_up", apartment.grid, config)
    assert up.tilt == pytest.approx(math.radians(10))


@pytest.fixture
def walled_grid():
    """A 4 x 4 m room whose left wall is the line x = 0.5 (cells x < 0.5 blocked)."""
    plan = FloorPlan(width=4.0, depth=4.0, ceiling_height=2.5,
                     rooms=(Room(0, "living_room", 0.0, 0.0, 4.0, 4.0),), doorways=(), walls=())
    grid = OccupancyGrid(plan)
    grid.mark_rect(grid.walls, 0.0, 0.0, 0.5, 4.0)
    return grid


def test_walls_stop_motion(walled_grid):
    pose = AgentPose(0.8, 2.0, math.pi)  # 0.3 m from the wall, facing it
    moved, collided = step_pose(pose, "move_forward", walled_grid)
    assert collided
    assert moved.y == pose.y and pose.x - 0.25 < moved.x < pose.x
    assert walled_grid.is_navigable(moved.x, moved.y, RADIUS)
    again, collided = step_pose(moved, "move_forward", walled_grid)
    assert collided and again == moved  # touching the wall head-on: nothing left to slide


def test_oblique_move_slides_along_the_wall(walled_grid):
    yaw = math.radians(135)  # 45 deg into the wall, towards +y
    pose = AgentPose(0.8, 1.0, yaw)
    moved = pose
    for _ in range(3):
        moved, collided = step_pose(moved, "move_forward", walled_grid)
    assert collided
    # the wall takes the x component; the y component (0.25 sin 45 per step) is kept
    assert moved.y - pose.y == pytest.approx(3 * 0.25 * math.sin(yaw), abs=1e-9)
    assert walled_grid.is_navigable(moved.x, moved.y, RADIUS) and moved.x < pose.x
    without, collided = step_pose(moved, "move_forward", walled_grid,
                                  AgentConfig(sliding=False))
    assert collided and without == moved  # Habitat without allow_sliding: the move is void


def test_grazing_an_obstacle_keeps_most_of_the_move(walled_grid):
    walled_grid.mark_rect(walled_grid.furniture, 1.0, 2.25, 2.5, 2.5)  # a sideboard to the left
    # walking along it, nearly parallel, 3 cm further than the body's radius from it
    pose = AgentPose(1.2, 2.25 - RADIUS - 0.03, math.radians(10))
    assert walled_grid.is_navigable(pose.x, pose.y, RADIUS)
    moved, collided = step_pose(pose, "move_forward", walled_grid)
    assert collided
    assert math.hypot(moved.x - pose.x, moved.y - pose.y) > 0.2
    assert walled_grid.is_navigable(moved.x, moved.y, RADIUS)


def test_furniture_stops_motion(apartment):
    grid = apartment.grid
    floor_objects = sorted((o for o in apartment.targets if o.shape.mount in ("floor", "floor_wall")
                            and grid.furniture[grid.cell(o.pose.x, o.pose.y)]),
                           key=lambda o: -o.shape.half[0] * o.shape.half[1])
    blocked = 0
    for placed in floor_objects:
        x, y = placed.pose.x, placed.pose.y
        reach = max(placed.shape.half) + 0.45
        for yaw in (0.0, math.pi / 2, math.pi, -math.pi / 2):
            start = AgentPose(x - reach * math.cos(yaw), y - reach * math.sin(yaw), yaw)
            if not grid.is_navigable(start.x, start.y, RADIUS):
                continue
            pose, collided = start, False
            for _ in range(8):  # walk straight at the object's centre
                pose, collided = step_pose(pose, "move_forward", grid)
                assert not grid.furniture[grid.cell(pose.x, pose.y)]
                if collided:
                    break
            blocked += collided
    assert blocked >= 3


@pytest.mark.parametrize("bad", [5, -1, 2.5, "jump", None, True, float("inf"),
                                 np.array([1, 2])])
def test_invalid_action_raises(bad):
    with pytest.raises(InvalidActionError):
        action_index(bad)


def test_bad_agent_config():
    with pytest.raises(ValueError, match="forward_m"):
        AgentConfig(forward_m=0)
