"""Apartment floor plans from a seed: rooms, doorways, wall segments (pure geometry, no MuJoCo).

Frame: metres, z-up world seen from above, x to the right, y up; the apartment spans
``[0, width] x [0, depth]``. Rooms are axis-aligned rectangles made by binary space partition.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from evar.errors import ConfigError

ROOM_KINDS: tuple[str, ...] = (
    "living_room", "kitchen", "bedroom", "bathroom", "office", "gym", "hallway",
)
WALL_THICKNESS = 0.1
DOOR_HEIGHTS = (2.0, 2.3)  # range of doorway opening heights (m)
MIN_ROOM_SIDE = 2.2
MIN_SHARED_WALL = 1.3


@dataclass(frozen=True)
class Room:
    """A rectangular room ``[x0, x1] x [y0, y1]`` of a kind in :data:`ROOM_KINDS`."""

    index: int
    kind: str
    x0: float
    y0: float
    x1: float
    y1: float

    @property
    def area(self) -> float:
        """Floor area in m^2."""
        return (self.x1 - self.x0) * (self.y1 - self.y0)

    @property
    def center(self) -> tuple[float, float]:
        """Centre of the floor rectangle."""
        return (self.x0 + self.x1) / 2, (self.y0 + self.y1) / 2

    def contains(self, x: float, y: float, margin: float = 0.0) -> bool:
        """Whether ``(x, y)`` lies inside, at least ``margin`` from every wall line."""
        return (self.x0 + margin <= x <= self.x1 - margin
                and self.y0 + margin <= y <= self.y1 - margin)


@dataclass(frozen=True)
class Doorway:
    """An opening between two rooms in a wall line.

    ``vertical`` walls run along y at ``x = line``; horizontal ones along x at ``y = line``.
    The opening spans ``[center - width / 2, center + width / 2]`` along the wall and
    ``height`` metres up from the floor.
    """

    rooms: tuple[int, int]
    vertical: bool
    line: float
    center: float
    width: float
    height: float

    @property
    def position(self) -> tuple[float, float]:
        """The doorway's centre on the floor."""
        return (self.line, self.center) if self.vertical else (self.center, self.line)


@dataclass(frozen=True)
class WallSegment:
    """A straight piece of wall (doorway gaps already removed), ``start`` to ``end``."""

    vertical: bool
    line: float
    start: float
    end: float
    outer: bool

    @property
    def length(self) -> float:
        """Length along the wall."""
        return self.end - self.start


@dataclass(frozen=True)
class FloorPlan:
    """Rooms, doorways and walls of one apartment."""

    width: float
    depth: float
    ceiling_height: float
    rooms: tuple[Room, ...]
    doorways: tuple[Doorway, ...]
    walls: tuple[WallSegment, ...]

    @property
    def area(self) -> float:
        """Total floor area in m^2."""
        return sum(room.area for room in self.rooms)


def _split(rect: tuple[float, ...], rng: np.random.Generator,
           at: float | None = None) -> tuple[tuple[float, ...], tuple[float, ...]] | None:
    x0, y0, x1, y1 = rect
    w, h = x1 - x0, y1 - y0
    along_x = w >= h
    side = w if along_x else h
    if side < 2 * MIN_ROOM_SIDE:
        return None
    if at is None:
        lo, hi = max(0.35, MIN_ROOM_SIDE / side), min(0.65, 1 - MIN_ROOM_SIDE / side)
        at = float(np.round(rng.uniform(lo, hi) * side, 1))
    if along_x:
        return (x0, y0, x0 + at, y1), (x0 + at, y0, x1, y1)
    return (x0, y0, x1, y0 + at), (x0, y0 + at, x1, y1)


def _partition(width: float, depth: float, count: int, rng: np.random.Generator
               ) -> tuple[list[tuple[float, ...]], int | None]:
    """Split the outline into ``count`` rectangles; returns them and the hallway's index."""
    rects: list[tuple[float, ...]] = [(0.0, 0.0, width, depth)]
    hallway = None
    if count >= 5 and rng.random() < 0.75:
        # a corridor strip across the middle of the longer side, rooms on both sides
        along_x = width < depth
        side = depth if along_x else width
        strip = float(np.round(rng.uniform(1.3, 1.7), 1))
        start = float(np.round(rng.uniform(0.4, 0.6) * (side - strip), 1))
        if along_x:
            rects = [(0.0, 0.0, width, start), (0.0, start, width, start + strip),
                     (0.0, start + strip, width, depth)]
        else:
            rects = [(0.0, 0.0, start, depth), (start, 0.0, start + strip, depth),
                     (start + strip, 0.0, width, depth)]
        hallway = 1
    while len(rects) < count:
        order = sorted(range(len(rects)), key=lambda i: -(rects[i][2] - rects[i][0])
                       * (rects[i][3] - rects[i][1]))
        for index in order:
            if index == hallway:
                continue
            halves = _split(rects[index], rng)
            if halves is not None:
                rects[index] = halves[0]
                rects.insert(index + 1, halves[1])
                if hallway is not None and index < hallway:
                    hallway += 1
                break
        else:
            break
    return rects, hallway


def _assign_kinds(rects: list[tuple[float, ...]], hallway: int | None,
                  rng: np.random.Generator) -> list[str]:
    kinds = ["" for _ in rects]
    if hallway is not None:
        kinds[hallway] = "hallway"
    free = [i for i in range(len(rects)) if not kinds[i]]
    by_area = sorted(free, key=lambda i: (rects[i][2] - rects[i][0]) * (rects[i][3] - rects[i][1]))
    kinds[by_area[-1]] = "living_room"
    kinds[by_area[0]] = "bathroom"
    wanted = ["kitchen", "bedroom", "office", "bedroom", "gym", "bedroom", "bathroom"]
    rest = [i for i in by_area[1:-1]]
    rng.shuffle(rest)
    for index, kind in zip(rest, wanted, strict=False):
        kinds[index] = kind
    if rng.random() < 0.3 and "gym" not in kinds and len(rest) >= 3:
        kinds[rest[-1]] = "gym"
    return kinds


def _shared_walls(rooms: list[Room]) -> list[tuple[int, int, bool, float, float, float]]:
    """Pairs of rooms sharing a wall: (a, b, vertical, line, start, end)."""
    shared = []
    for a in rooms:
        for b in rooms:
            if a.index >= b.index:
                continue
            for vertical, line_a, line_b, lo, hi in (
                (True, a.x1, b.x0, max(a.y0, b.y0), min(a.y1, b.y1)),
                (True, a.x0, b.x1, max(a.y0, b.y0), min(a.y1, b.y1)),
                (False, a.y1, b.y0, max(a.x0, b.x0), min(a.x1, b.x1)),
                (False, a.y0, b.y1, max(a.x0, b.x0), min(a.x1, b.x1)),
            ):
                if abs(line_a - line_b) < 1e-6 and hi - lo >= MIN_SHARED_WALL:
                    shared.append((a.index, b.index, vertical, line_a, lo, hi))
    return shared


def _connect(rooms: list[Room], rng: np.random.Generator) -> list[Doorway]:
    """A random spanning tree over shared walls (hallway and living room first) plus extras."""
    shared = _shared_walls(rooms)
    hub = next((r.index for r in rooms if r.kind == "hallway"),
               next(r.index for r in rooms if r.kind == "living_room"))
    connected = {hub}
    chosen: list[tuple[int, int, bool, float, float, float]] = []
    while len(connected) < len(rooms):
        frontier = [s for s in shared if (s[0] in connected) != (s[1] in connected)]
        if not frontier:
            break
        weights = np.array([3.0 if rooms[s[0]].kind in ("hallway", "living_room")
                            or rooms[s[1]].kind in ("hallway", "living_room") else 1.0
                            for s in frontier])
        pick = frontier[int(rng.choice(len(frontier), p=weights / weights.sum()))]
        chosen.append(pick)
        connected.update(pick[:2])
    for s in shared:
        if s not in chosen and rng.random() < 0.2 and "bathroom" not in (
                rooms[s[0]].kind, rooms[s[1]].kind):
            chosen.append(s)
    doorways = []
    for a, b, vertical, line, lo, hi in chosen:
        width = float(np.round(rng.uniform(0.8, 1.1), 2))
        height = float(np.round(rng.uniform(*DOOR_HEIGHTS), 2))
        margin = 0.35 + width / 2
        center = float(rng.uniform(lo + margin, hi - margin)) if hi - lo > 2 * margin else (
            lo + hi) / 2
        doorways.append(Doorway((a, b), vertical, line, round(center, 3), width, height))
    return doorways


def _walls(rooms: list[Room], doorways: list[Doorway], width: float,
           depth: float) -> list[WallSegment]:
    lines: dict[tuple[bool, float], list[tuple[float, float]]] = {}
    for r in rooms:
        for vertical, line, lo, hi in ((True, r.x0, r.y0, r.y1), (True, r.x1, r.y0, r.y1),
                                       (False, r.y0, r.x0, r.x1), (False, r.y1, r.x0, r.x1)):
            lines.setdefault((vertical, round(line, 6)), []).append((lo, hi))
    walls = []
    for (vertical, line), spans in sorted(lines.items()):
        spans.sort()
        merged = [list(spans[0])]
        for lo, hi in spans[1:]:
            if lo <= merged[-1][1] + 1e-6:
                merged[-1][1] = max(merged[-1][1], hi)
            else:
                merged.append([lo, hi])
        gaps = sorted((d.center - d.width / 2, d.center + d.width / 2) for d in doorways
                      if d.vertical == vertical and abs(d.line - line) < 1e-6)
        outer = line in (0.0, round(width, 6)) if vertical else line in (0.0, round(depth, 6))
        for lo, hi in merged:
            cursor = lo
            for g0, g1 in gaps:
                if g1 <= lo or g0 >= hi:
                    continue
                if g0 - cursor > 1e-3:
                    walls.append(WallSegment(vertical, line, cursor, g0, outer))
                cursor = g1
            if hi - cursor > 1e-3:
                walls.append(WallSegment(vertical, line, cursor, hi, outer))
    return walls


def generate_floor_plan(rng: np.random.Generator, *, rooms: tuple[int, int] = (3, 8),
                        area: tuple[float, float] = (40.0, 150.0)) -> FloorPlan:
    """Sample a floor plan with a room count and total area within the given ranges.

    Raises:
        ConfigError: if the ranges are outside 3-8 rooms / 40-150 m^2 or cannot be met.
    """
    lo_rooms, hi_rooms = rooms
    lo_area, hi_area = area
    if not (3 <= lo_rooms <= hi_rooms <= 8):
        raise ConfigError(f"rooms must satisfy 3 <= min <= max <= 8, got {rooms}")
    if not (40.0 <= lo_area <= hi_area <= 150.0):
        raise ConfigError(f"area must satisfy 40 <= min <= max <= 150 m^2, got {area}")
    for _ in range(200):
        count = int(rng.integers(lo_rooms, hi_rooms + 1))
        # bigger apartments for more rooms, clipped to the asked range
        target = float(np.clip(rng.uniform(14, 22) * count, lo_area, hi_area))
        aspect = rng.uniform(1.0, 1.7)
        width = float(np.round(np.sqrt(target * aspect), 1))
        depth = float(np.round(target / width, 1))
        rects, hallway = _partition(width, depth, count, rng)
        if len(rects) != count or not lo_area <= width * depth <= hi_area:
            continue
        kinds = _assign_kinds(rects, hallway, rng)
        room_list = [Room(i, kinds[i], *(round(v, 6) for v in r)) for i, r in enumerate(rects)]
        doorways = _connect(room_list, rng)
        if len(doorways) < count - 1:
            continue
        walls = _walls(room_list, doorways, width, depth)
        ceiling = float(np.round(rng.uniform(2.6, 2.9), 2))
        return FloorPlan(width, depth, ceiling, tuple(room_list), tuple(doorways), tuple(walls))
    raise ConfigError(f"could not build a connected apartment with rooms={rooms}, area={area}")
