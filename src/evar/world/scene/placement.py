"""Where objects go: against walls, on walls, in doorways, on other objects' surfaces, free.

A :class:`Placer` keeps the state of one apartment being furnished (occupied wall intervals,
floor footprints on the occupancy grid, host surfaces) and finds a pose for each new object,
or None when the room has no room left for it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from evar.world.scene.layout import WALL_THICKNESS, FloorPlan, Room
from evar.world.scene.objects.parts import Shape, Surface
from evar.world.scene.occupancy import OccupancyGrid

DOOR_CLEARANCE = 0.35  # free floor kept beside a doorway, along the wall (m)
DOOR_APPROACH = 1.0  # free floor kept in front of a doorway (m)
TALL = 1.15  # floor objects taller than this also use the wall above them


@dataclass(frozen=True)
class Pose:
    """World pose of an object: floor position, base height and yaw (rad, about +z)."""

    x: float
    y: float
    z: float
    yaw: float

    def apply(self, x: float, y: float) -> tuple[float, float]:
        """Map a point of the object's local floor frame into the world."""
        c, s = math.cos(self.yaw), math.sin(self.yaw)
        return self.x + c * x - s * y, self.y + s * x + c * y


@dataclass
class Edge:
    """One wall of one room: a line segment with an inward normal and its doorway gaps."""

    room: int
    vertical: bool
    line: float
    lo: float
    hi: float
    normal: tuple[float, float]
    outer: bool
    gaps: list[tuple[float, float]] = field(default_factory=list)
    gap_heights: list[float] = field(default_factory=list)
    floor_used: list[tuple[float, float]] = field(default_factory=list)
    wall_used: list[tuple[float, float]] = field(default_factory=list)
    windows: list[tuple[float, float]] = field(default_factory=list)

    @property
    def yaw(self) -> float:
        """Yaw that turns an object's local +y into the room."""
        return math.atan2(-self.normal[0], self.normal[1])

    def point(self, s: float, offset: float) -> tuple[float, float]:
        """Floor point at ``s`` along the wall, ``offset`` metres into the room."""
        nx, ny = self.normal
        return (self.line + nx * offset, s) if self.vertical else (s, self.line + ny * offset)


@dataclass
class HostSurface:
    """A surface of a placed object, in world terms, with what already stands on it."""

    room: int
    category: str
    pose: Pose
    surface: Surface
    used: list[tuple[float, float, float, float]] = field(default_factory=list)


def _overlaps(a: tuple[float, float], spans: list[tuple[float, float]]) -> bool:
    return any(a[0] < hi and lo < a[1] for lo, hi in spans)


class Placer:
    """Finds poses for new objects in a furnished-so-far apartment."""

    def __init__(self, plan: FloorPlan, grid: OccupancyGrid, rng: np.random.Generator) -> None:
        self.plan = plan
        self.grid = grid
        self.rng = rng
        self.reserved = np.zeros(grid.shape, dtype=bool)
        self.aisles = np.zeros(grid.shape, dtype=bool)  # kept free round islands, dividers
        self.edges: dict[int, list[Edge]] = {room.index: self._room_edges(room)
                                             for room in plan.rooms}
        self.surfaces: list[HostSurface] = []
        for doorway in plan.doorways:
            x, y = doorway.position
            half_w = doorway.width / 2 + DOOR_CLEARANCE
            hx, hy = (DOOR_APPROACH, half_w) if doorway.vertical else (half_w, DOOR_APPROACH)
            grid.mark_rect(self.reserved, x - hx, y - hy, x + hx, y + hy)

    def _room_edges(self, room: Room) -> list[Edge]:
        edges = [
            Edge(room.index, True, room.x0, room.y0, room.y1, (1.0, 0.0), room.x0 == 0.0),
            Edge(room.index, True, room.x1, room.y0, room.y1, (-1.0, 0.0),
                 abs(room.x1 - self.plan.width) < 1e-6),
            Edge(room.index, False, room.y0, room.x0, room.x1, (0.0, 1.0), room.y0 == 0.0),
            Edge(room.index, False, room.y1, room.x0, room.x1, (0.0, -1.0),
                 abs(room.y1 - self.plan.depth) < 1e-6),
        ]
        for edge in edges:
            for d in self.plan.doorways:
                if room.index in d.rooms and d.vertical == edge.vertical and abs(
                        d.line - edge.line) < 1e-6:
                    edge.gaps.append((d.center - d.width / 2, d.center + d.width / 2))
                    edge.gap_heights.append(d.height)
        return edges

    # -- footprints -------------------------------------------------------------------------

    def _footprint_free(self, pose: Pose, half: tuple[float, float], room: Room,
                        aisles: bool = True) -> bool:
        corners = [pose.apply(sx * half[0], sy * half[1]) for sx in (-1, 1) for sy in (-1, 1)]
        inset = WALL_THICKNESS / 2
        if not all(room.x0 + inset - 1e-3 <= x <= room.x1 - inset + 1e-3
                   and room.y0 + inset - 1e-3 <= y <= room.y1 - inset + 1e-3
                   for x, y in corners):
            return False
        mask, rows, cols = self.grid.footprint_mask((pose.x, pose.y), half, pose.yaw)
        taken = (self.grid.furniture | self.reserved)[rows, cols]
        if aisles:
            taken |= self.aisles[rows, cols]
        return not bool((taken & mask).any())

    def occupy(self, pose: Pose, shape: Shape) -> None:
        """Mark a floor object's footprint on the grid (low wall items are ignored), and the
        aisle kept round it when it has a ``clearance``."""
        self.grid.mark_footprint((pose.x, pose.y), shape.half, pose.yaw)
        if shape.clearance:
            hx, hy = shape.half if abs(math.sin(pose.yaw)) < 0.5 else shape.half[::-1]
            reach_x, reach_y = hx + shape.clearance, hy + shape.clearance
            self.grid.mark_rect(self.aisles, pose.x - reach_x, pose.y - reach_y,
                                pose.x + reach_x, pose.y + reach_y)

    # -- mounts -----------------------------------------------------------------------------

    def place(self, shape: Shape, room: Room, category: str) -> Pose | None:
        """A pose for ``shape`` in ``room`` according to ``shape.mount``, or None."""
        mount = shape.mount
        if mount == "floor_wall":
            return self._against_wall(shape, room)
        if mount in ("wall", "outer_wall", "window"):
            return self._on_wall(shape, room, mount)
        if mount == "surface":
            return self.on_surface(shape, room)
        if mount == "rug":
            return self._free(shape, room, check=False)
        return self._free(shape, room)

    def _edge_choices(self, room: Room, outer_only: bool = False) -> list[Edge]:
        edges = [e for e in self.edges[room.index] if e.outer or not outer_only]
        order = self.rng.permutation(len(edges))
        return [edges[i] for i in order]

    def _against_wall(self, shape: Shape, room: Room) -> Pose | None:
        hx, hy = shape.half
        for edge in self._edge_choices(room):
            lo, hi = edge.lo + WALL_THICKNESS / 2 + hx, edge.hi - WALL_THICKNESS / 2 - hx
            for _ in range(6):
                if hi <= lo:
                    break
                s = float(self.rng.uniform(lo, hi))
                span = (s - hx, s + hx)
                blocked = [(a - DOOR_CLEARANCE, b + DOOR_CLEARANCE) for a, b in edge.gaps]
                if _overlaps(span, edge.floor_used + blocked):
                    continue
                if shape.height > TALL and _overlaps(span, edge.wall_used):
                    continue
                x, y = edge.point(s, WALL_THICKNESS / 2 + hy + 0.01)
                pose = Pose(x, y, 0.0, edge.yaw)
                if not self._footprint_free(pose, (hx, hy), room):
                    continue
                edge.floor_used.append(span)
                if shape.height > TALL:
                    edge.wall_used.append(span)
                return pose
        return None

    def _on_wall(self, shape: Shape, room: Room, mount: str) -> Pose | None:
        hx = shape.half[0]
        for edge in self._edge_choices(room, outer_only=mount == "outer_wall"):
            lo, hi = edge.lo + WALL_THICKNESS / 2 + hx, edge.hi - WALL_THICKNESS / 2 - hx
            candidates = []
            if mount == "window":  # curtains hang over a window, centred on it
                candidates = [(a + b) / 2 for a, b in edge.windows]
            candidates += [float(self.rng.uniform(lo, hi)) for _ in range(6) if hi > lo]
            for s in candidates:
                span = (s - hx, s + hx)
                if not lo - 1e-6 <= s <= hi + 1e-6:
                    continue
                used = edge.wall_used if mount != "window" else [
                    u for u in edge.wall_used if u not in edge.windows]
                if _overlaps(span, used + [(a - 0.1, b + 0.1) for a, b in edge.gaps]):
                    continue
                if mount == "outer_wall" and _overlaps(span, edge.floor_used):
                    continue
                x, y = edge.point(s, WALL_THICKNESS / 2)
                edge.wall_used.append(span)
                if mount == "outer_wall":
                    edge.windows.append(span)
                return Pose(x, y, 0.0, edge.yaw)
            if mount == "window" and edge.windows:
                return None
        return None

    def _free(self, shape: Shape, room: Room, check: bool = True) -> Pose | None:
        hx, hy = shape.half[0] + shape.clearance, shape.half[1] + shape.clearance
        margin = max(hx, hy) + WALL_THICKNESS
        for _ in range(30):
            if room.x1 - room.x0 <= 2 * margin or room.y1 - room.y0 <= 2 * margin:
                return None
            x = float(self.rng.uniform(room.x0 + margin, room.x1 - margin))
            y = float(self.rng.uniform(room.y0 + margin, room.y1 - margin))
            yaw = float(self.rng.uniform(-math.pi, math.pi))
            if shape.clearance:  # islands and dividers stand square to the walls
                yaw = float(self.rng.integers(4)) * math.pi / 2
            pose = Pose(x, y, 0.0, yaw)
            if not check or self._footprint_free(pose, (hx, hy), room):
                return pose
        return None

    def around(self, host: Pose, host_shape: Shape, shape: Shape, room: Room,
               side: int) -> Pose | None:
        """A companion (chair at a table, stool at an island) on side ``side`` (0-3) of
        ``host``, facing it; it may stand in the host's own aisle."""
        hx, hy = host_shape.half
        local = [(0.0, hy + shape.half[1] + 0.05), (0.0, -hy - shape.half[1] - 0.05),
                 (hx + shape.half[1] + 0.05, 0.0), (-hx - shape.half[1] - 0.05, 0.0)][side]
        x, y = host.apply(*local)
        yaw = math.atan2(host.y - y, host.x - x) + math.pi / 2  # local +y faces the host
        pose = Pose(x, y, 0.0, yaw + float(self.rng.uniform(-0.15, 0.15)))
        return pose if self._footprint_free(pose, shape.half, room, aisles=False) else None

    def door_in_doorway(self, shape: Shape, index: int) -> tuple[Pose, int]:
        """Pose of a door leaf hinged at one side of doorway ``index``, swung open into a room."""
        doorway = self.plan.doorways[index]
        room = doorway.rooms[int(self.rng.integers(2))]
        other = doorway.rooms[0] if room == doorway.rooms[1] else doorway.rooms[1]
        along = (0.0, 1.0) if doorway.vertical else (1.0, 0.0)
        rx, ry = self.plan.rooms[room].center
        ox, oy = self.plan.rooms[other].center
        normal = (float(np.sign(rx - ox)), 0.0) if doorway.vertical else (
            0.0, float(np.sign(ry - oy)))
        side = 1 if self.rng.random() < 0.5 else -1
        angle = float(self.rng.uniform(1.35, 1.75))  # swung open, clear of the opening
        cx, cy = doorway.position
        hinge = (cx - side * along[0] * doorway.width / 2, cy - side * along[1] * doorway.width / 2)
        direction = (side * along[0] * math.cos(angle) + normal[0] * math.sin(angle),
                     side * along[1] * math.cos(angle) + normal[1] * math.sin(angle))
        half_w = shape.half[0]
        pose = Pose(hinge[0] + direction[0] * half_w, hinge[1] + direction[1] * half_w, 0.0,
                    math.atan2(direction[1], direction[0]))
        return pose, room

    def entrance_door(self, shape: Shape, room: Room) -> Pose | None:
        """A closed front door flat on an outer wall of ``room``."""
        hx = shape.half[0]
        for edge in self._edge_choices(room, outer_only=True):
            lo, hi = edge.lo + 0.3 + hx, edge.hi - 0.3 - hx
            if hi <= lo:
                continue
            s = float(self.rng.uniform(lo, hi))
            span = (s - hx - DOOR_CLEARANCE, s + hx + DOOR_CLEARANCE)
            if _overlaps(span, edge.floor_used + edge.wall_used):
                continue
            edge.floor_used.append(span)
            edge.wall_used.append(span)
            x, y = edge.point(s, WALL_THICKNESS / 2 + shape.half[1])
            return Pose(x, y, 0.0, edge.yaw)
        return None

    # -- surfaces ---------------------------------------------------------------------------

    def add_surfaces(self, room: Room, category: str, pose: Pose, shape: Shape) -> None:
        """Register a placed object's surfaces as hosts for small objects."""
        for surface in shape.surfaces:
            self.surfaces.append(HostSurface(room.index, category, pose, surface))

    def on_surface(self, shape: Shape, room: Room, hosts: tuple[str, ...] | None = None
                   ) -> Pose | None:
        """A pose on a host surface in ``room`` (of a category in ``hosts`` when given)."""
        hx, hy = shape.half
        options = [h for h in self.surfaces if h.room == room.index
                   and (hosts is None or h.category in hosts)]
        for index in self.rng.permutation(len(options)):
            host = options[int(index)]
            s = host.surface
            if s.x1 - s.x0 < 2 * hx or s.y1 - s.y0 < 2 * hy:
                continue
            for _ in range(5):
                lx = float(self.rng.uniform(s.x0 + hx, s.x1 - hx))
                ly = float(self.rng.uniform(s.y0 + hy, s.y1 - hy))
                rect = (lx - hx, ly - hy, lx + hx, ly + hy)
                if any(rect[0] < u[2] and u[0] < rect[2] and rect[1] < u[3] and u[1] < rect[3]
                       for u in host.used):
                    continue
                host.used.append(rect)
                x, y = host.pose.apply(lx, ly)
                return Pose(x, y, s.z, host.pose.yaw)
        return None
