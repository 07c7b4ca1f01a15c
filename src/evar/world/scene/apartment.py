"""Build a furnished apartment from a seed: floor plan -> MjSpec -> compiled MuJoCo model.

The builder is a pure function of ``(seed, split, config)``: the same arguments give the same
model, geom for geom. Splits use disjoint seed streams, and the test split a held-out style.
"""

from __future__ import annotations

import math
import zlib
from dataclasses import dataclass, field

import mujoco
import numpy as np

from evar.errors import ConfigError
from evar.task import CATEGORIES, OPEN_SET_CATEGORIES, SPLITS
from evar.world.scene.layout import (
    WALL_THICKNESS,
    FloorPlan,
    Room,
    generate_floor_plan,
)
from evar.world.scene.materials import MaterialLibrary, style_of
from evar.world.scene.objects import (
    CATEGORY_BUILDERS,
    CLUTTER_KINDS,
    OPEN_SET_PRIORS,
    Parts,
    Shape,
    build_clutter,
    category_builder,
)
from evar.world.scene.occupancy import OccupancyGrid
from evar.world.scene.placement import Placer, Pose
from evar.world.scene.priors import (
    CLUTTER_MIX,
    CLUTTER_PER_ROOM,
    COMPANIONS,
    DOOR_PROBABILITY,
    ROOM_PRIORS,
    SURFACE_HOSTS,
)

CLUTTER_SHARES = np.array([CLUTTER_MIX[k] for k in CLUTTER_KINDS]) / sum(CLUTTER_MIX.values())
MAX_OFFSCREEN = (1280, 1600)  # H, W: room for the enlarged (amodal) window at 640x800


@dataclass(frozen=True)
class ApartmentConfig:
    """How apartments are generated.

    Attributes:
        rooms: inclusive range of the room count (3-8).
        area: range of the total floor area in m^2 (40-150).
        clutter_per_room: Poisson mean of unlabelled clutter items per room.
    """

    rooms: tuple[int, int] = (3, 8)
    area: tuple[float, float] = (40.0, 150.0)
    clutter_per_room: float = CLUTTER_PER_ROOM

    def __post_init__(self) -> None:
        if not 3 <= self.rooms[0] <= self.rooms[1] <= 8:
            raise ConfigError(f"rooms must satisfy 3 <= min <= max <= 8, got {self.rooms}")
        if not 40.0 <= self.area[0] <= self.area[1] <= 150.0:
            raise ConfigError(f"area must satisfy 40 <= min <= max <= 150 m^2, got {self.area}")
        if self.clutter_per_room < 0:
            raise ConfigError(f"clutter_per_room must be >= 0, got {self.clutter_per_room}")


@dataclass
class PlacedObject:
    """One object of the apartment (a target category, or clutter with ``category`` None)."""

    index: int
    category: str | None
    kind: str
    room: int
    pose: Pose
    shape: Shape
    body_name: str
    geom_ids: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))
    center: np.ndarray = field(default_factory=lambda: np.zeros(3))
    half_extents: np.ndarray = field(default_factory=lambda: np.zeros(3))


@dataclass
class Apartment:
    """A compiled apartment: the MuJoCo model and data plus what the world layer knows of it.

    ``geom_object[g]`` is the object index of geom ``g`` (-1 for walls, floors, ceilings);
    ``geom_room[g]`` the room a geom belongs to for culling (-1: drawn from every room).
    """

    apartment_id: str
    split: str
    seed: int
    plan: FloorPlan
    grid: OccupancyGrid
    model: mujoco.MjModel
    data: mujoco.MjData
    objects: list[PlacedObject]
    geom_object: np.ndarray
    geom_room: np.ndarray

    @property
    def targets(self) -> list[PlacedObject]:
        """Objects of a category (clutter excluded): the 27 task categories, and in
        ``test-open`` apartments the open-set ones too. A category added with
        :func:`~evar.world.scene.objects.register_category` but in neither list is built and
        placed, not targeted: no episode could name its class."""
        known = CATEGORIES + OPEN_SET_CATEGORIES
        return [o for o in self.objects if o.category in known]


def apartment_rng(split: str, seed: int) -> np.random.Generator:
    """The generator of apartment ``seed`` of ``split``: disjoint streams per split."""
    if split not in SPLITS:
        raise ConfigError(f"unknown split {split!r}; valid: {', '.join(SPLITS)}")
    if seed < 0:
        raise ConfigError(f"apartment seed must be >= 0, got {seed}")
    return np.random.default_rng(np.random.SeedSequence([zlib.crc32(split.encode()), seed]))


def _yaw_quat(yaw: float) -> list[float]:
    return [math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2)]


class _Builder:
    """Holds the spec while one apartment is assembled."""

    def __init__(self, split: str, seed: int, config: ApartmentConfig) -> None:
        self.rng = apartment_rng(split, seed)
        # register_category's categories draw their counts from a stream of their own
        self.registered_rng = np.random.default_rng(np.random.SeedSequence(
            [zlib.crc32(b"registered categories"), zlib.crc32(split.encode()), seed]))
        self.split, self.seed, self.config = split, seed, config
        self.plan = generate_floor_plan(self.rng, rooms=config.rooms, area=config.area)
        self.grid = OccupancyGrid(self.plan)
        self.spec = mujoco.MjSpec()
        self.spec.modelname = f"{split}-{seed:05d}"
        self._visual_settings()
        self.materials = MaterialLibrary(self.spec, style_of(split, seed), self.rng)
        self.placer = Placer(self.plan, self.grid, self.rng)
        self.objects: list[PlacedObject] = []
        self.structure_room: dict[str, int] = {}

    def _visual_settings(self) -> None:
        visual = self.spec.visual
        visual.quality.offsamples = 0
        visual.quality.shadowsize = 0  # no light casts shadows: no 4096^2 shadow map to allocate
        visual.quality.numslices = 16
        visual.quality.numstacks = 8
        visual.global_.offheight, visual.global_.offwidth = MAX_OFFSCREEN
        visual.global_.fovy = 34.0
        visual.headlight.ambient = [0.38, 0.38, 0.38]
        visual.headlight.diffuse = [0.42, 0.42, 0.42]
        visual.headlight.specular = [0.05, 0.05, 0.05]
        visual.map.znear = 0.005
        visual.map.zfar = 3.0
        self.spec.stat.extent = 10.0
        self.spec.stat.center = [self.plan.width / 2, self.plan.depth / 2, 1.3]

    # -- structure --------------------------------------------------------------------------

    def _structure_geom(self, name: str, room: int, pos: list[float], half: list[float],
                        material: str) -> None:
        geom = self.spec.worldbody.add_geom(name=name, type=mujoco.mjtGeom.mjGEOM_BOX, pos=pos,
                                            size=half, material=material)
        geom.contype = geom.conaffinity = 0
        self.structure_room[name] = room

    def build_structure(self) -> None:
        """Floors, ceilings and each room's own wall faces (with doorway gaps and lintels)."""
        height = self.plan.ceiling_height
        floor_role = {"bathroom": "floor_tile", "kitchen": "floor_tile", "bedroom": "floor_carpet",
                      "office": "floor_wood", "gym": "floor_carpet"}
        t = WALL_THICKNESS / 2
        for room in self.plan.rooms:
            r = room.index
            cx, cy = room.center
            hx, hy = (room.x1 - room.x0) / 2, (room.y1 - room.y0) / 2  # floors never overlap
            role = floor_role.get(room.kind, "floor_wood")
            self._structure_geom(f"floor_{r}", r, [cx, cy, -0.01], [hx, hy, 0.01],
                                 self.materials.pick(role, self.rng))
            self._structure_geom(f"ceiling_{r}", r, [cx, cy, height + 0.01], [hx, hy, 0.01],
                                 self.materials.pick("ceiling", self.rng))
            wall = self.materials.pick("wall", self.rng)
            for e, edge in enumerate(self.placer.edges[r]):
                cursor, pieces = edge.lo, []
                for (g0, g1), top in sorted(zip(edge.gaps, edge.gap_heights, strict=True)):
                    pieces.append((cursor, g0, 0.0, height))
                    pieces.append((g0, g1, top, height))
                    cursor = g1
                pieces.append((cursor, edge.hi, 0.0, height))
                # faces reach t/2 past the room's corners, hidden inside the neighbouring
                # wall, so that junctions show no cracks and no coplanar (z-fighting) faces
                first, last = pieces[0], pieces[-1]
                pieces[0] = (first[0] - t / 2, *first[1:])
                pieces[-1] = (last[0], last[1] + t / 2, *last[2:])
                for p, (a, b, z0, z1) in enumerate(pieces):
                    if b - a < 1e-3:
                        continue
                    mid, half_len = (a + b) / 2, (b - a) / 2
                    x, y = edge.point(mid, t / 2)
                    half = [t / 2, half_len, (z1 - z0) / 2] if edge.vertical else [
                        half_len, t / 2, (z1 - z0) / 2]
                    self._structure_geom(f"wall_{r}_{e}_{p}", r, [x, y, (z0 + z1) / 2], half,
                                         wall)
        self._lights()

    def _lights(self) -> None:
        rooms = sorted(self.plan.rooms, key=lambda room: -room.area)[:7]
        for room in rooms:
            cx, cy = room.center
            light = self.spec.worldbody.add_light(pos=[cx, cy, self.plan.ceiling_height - 0.2],
                                                  dir=[0, 0, -1], castshadow=False)
            light.type = mujoco.mjtLightType.mjLIGHT_POINT
            light.diffuse = [0.32, 0.31, 0.29]
            light.specular = [0.05, 0.05, 0.05]
            light.attenuation = [1.0, 0.0, 0.06]

    # -- objects ----------------------------------------------------------------------------

    def _new_object(self, category: str | None, kind: str, room: Room,
                    opening: tuple[float, float] | None = None) -> tuple[Parts, PlacedObject]:
        """Build an object's parts (not yet in the spec) and its record."""
        index = len(self.objects)
        parts = Parts(self.materials, self.rng, opening)
        if category is not None:
            shape = category_builder(category)(parts)
        else:
            shape = build_clutter(parts, kind)
        placed = PlacedObject(index, category, kind, room.index, Pose(0, 0, 0, 0), shape,
                              f"obj{index:03d}_{kind}")
        return parts, placed

    def _commit(self, parts: Parts, placed: PlacedObject, pose: Pose,
                room: Room) -> PlacedObject:
        body = self.spec.worldbody.add_body(name=placed.body_name)
        parts.add_to(body)
        body.pos = [pose.x, pose.y, pose.z]
        body.quat = _yaw_quat(pose.yaw)
        placed.pose = pose
        if placed.shape.mount in ("floor", "floor_wall", "doorway") and pose.z == 0.0:
            self.placer.occupy(pose, placed.shape)
        self.placer.add_surfaces(room, placed.category or placed.kind, pose, placed.shape)
        self.objects.append(placed)
        return placed

    def add(self, category: str | None, kind: str, room: Room,
            hosts: tuple[str, ...] | None = None) -> PlacedObject | None:
        """Build one object and place it in ``room``; drop it when it does not fit."""
        parts, placed = self._new_object(category, kind, room)
        if placed.shape.mount == "surface":
            pose = self.placer.on_surface(placed.shape, room, hosts)
        else:
            pose = self.placer.place(placed.shape, room, kind)
        return None if pose is None else self._commit(parts, placed, pose, room)

    def furnish(self) -> None:
        """Doors, then large furniture, wall items, companions and surface items, then clutter."""
        for index in range(len(self.plan.doorways)):
            if self.rng.random() < DOOR_PROBABILITY:
                doorway = self.plan.doorways[index]
                parts, placed = self._new_object("door", "door",
                                                 self.plan.rooms[doorway.rooms[0]],
                                                 (doorway.width, doorway.height))
                pose, swing_room = self.placer.door_in_doorway(placed.shape, index)
                placed.room = swing_room
                self._commit(parts, placed, pose, self.plan.rooms[swing_room])
        entrance = next((r for r in self.plan.rooms if r.kind == "hallway"), None) or max(
            self.plan.rooms, key=lambda r: r.area)
        parts, placed = self._new_object("door", "door", entrance)
        front = self.placer.entrance_door(placed.shape, entrance)
        if front is not None:
            self._commit(parts, placed, front, entrance)
        registered = [c for c in CATEGORY_BUILDERS if c not in CATEGORIES]
        for room in self.plan.rooms:
            counts = {c: int(self.rng.poisson(m)) for c, m in ROOM_PRIORS[room.kind].items()
                      if c in CATEGORIES}
            later = ("cushion", "curtain", "towel", "clothes", "tv_monitor")
            for category in [c for c in CATEGORY_BUILDERS if c in counts and c not in later] + (
                    list(later)):
                for _ in range(counts.get(category, 0)):
                    placed_obj = self.add(category, category, room,
                                          SURFACE_HOSTS.get(category))
                    if placed_obj is not None and category in COMPANIONS:
                        self._companions(placed_obj, room)
            if self.split == "test-open":  # objects of no task category, as the others
                for category, means in OPEN_SET_PRIORS.items():
                    for _ in range(int(self.rng.poisson(means.get(room.kind, 0.0)))):
                        self.add(category, category, room)
            for _ in range(int(self.rng.poisson(self.config.clutter_per_room))):
                kind = CLUTTER_KINDS[int(self.rng.choice(len(CLUTTER_KINDS), p=CLUTTER_SHARES))]
                self.add(None, kind, room)
            for category in registered:  # last: a room where none is drawn is unchanged
                mean = ROOM_PRIORS[room.kind].get(category, 0.0)
                for _ in range(int(self.registered_rng.poisson(mean))):
                    self.add(category, category, room, SURFACE_HOSTS.get(category))

    def _companions(self, host: PlacedObject, room: Room) -> None:
        category, chance = COMPANIONS[host.category or ""]
        if host.shape.variant in ("coffee", "side"):
            return
        for side in range(4):
            if self.rng.random() >= chance:
                continue
            parts, placed = self._new_object(category, category, room)
            pose = self.placer.around(host.pose, host.shape, placed.shape, room, side)
            if pose is not None:
                self._commit(parts, placed, pose, room)

    # -- compile ----------------------------------------------------------------------------

    def compile(self) -> Apartment:
        """Compile the spec and index geoms by object and room."""
        model = self.spec.compile()
        data = mujoco.MjData(model)
        mujoco.mj_forward(model, data)
        geom_object = np.full(model.ngeom, -1, dtype=np.int64)
        geom_room = np.full(model.ngeom, -1, dtype=np.int64)
        for name, room in self.structure_room.items():
            geom_room[model.geom(name).id] = room
        for placed in self.objects:
            body_id = model.body(placed.body_name).id
            ids = np.flatnonzero(model.geom_bodyid == body_id)
            placed.geom_ids = ids
            geom_object[ids] = placed.index
            geom_room[ids] = -1 if placed.category == "door" else placed.room
            placed.center, placed.half_extents = world_aabb(model, data, ids)
        return Apartment(self.spec.modelname, self.split, self.seed, self.plan, self.grid, model,
                         data, self.objects, geom_object, geom_room)


def world_aabb(model: mujoco.MjModel, data: mujoco.MjData,
                geom_ids: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Centre and half-extents of the world axis-aligned box around some geoms."""
    lows, highs = [], []
    for g in geom_ids:
        center_local, half = model.geom_aabb[g, :3], model.geom_aabb[g, 3:]
        rot = data.geom_xmat[g].reshape(3, 3)
        center = data.geom_xpos[g] + rot @ center_local
        reach = np.abs(rot) @ half
        lows.append(center - reach)
        highs.append(center + reach)
    low, high = np.min(lows, axis=0), np.max(highs, axis=0)
    return (low + high) / 2, (high - low) / 2


def build_apartment(seed: int, split: str = "train",
                    config: ApartmentConfig | None = None) -> Apartment:
    """Build apartment ``seed`` of ``split`` (one of :data:`evar.task.SPLITS`).

    Raises:
        ConfigError: for an unknown split, a negative seed or an impossible config.
    """
    builder = _Builder(split, seed, config or ApartmentConfig())
    builder.build_structure()
    builder.furnish()
    return builder.compile()
