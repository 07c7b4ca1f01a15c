"""Helpers that add the primitive parts of one object to its MuJoCo body."""

from __future__ import annotations

from dataclasses import dataclass, field

import mujoco
import numpy as np

from evar.world.scene.materials import MaterialLibrary

Vec3 = tuple[float, float, float]

AISLE = 0.5
"""Free floor (m) kept round free-standing islands and dividers: wider than the agent (0.36 m)."""


def quat_axis_angle(axis: str, degrees: float) -> list[float]:
    """Quaternion ``[w, x, y, z]`` of a rotation by ``degrees`` about the named axis."""
    half = np.radians(degrees) / 2
    vector = {"x": (1.0, 0.0, 0.0), "y": (0.0, 1.0, 0.0), "z": (0.0, 0.0, 1.0)}[axis]
    return [float(np.cos(half)), *(float(np.sin(half)) * v for v in vector)]


@dataclass(frozen=True)
class Surface:
    """A horizontal rectangle (local frame) where small objects can be set down."""

    x0: float
    y0: float
    x1: float
    y1: float
    z: float


@dataclass
class Shape:
    """What a builder made, in the object's local frame.

    Floor objects stand on ``z = 0`` centred on the origin with their front towards +y;
    ``half`` gives the footprint half-extents along local x and y. Wall objects hang on the
    wall plane ``y = 0`` and stick out towards +y. Doors are slabs in the x-z plane centred on
    the origin. ``mount`` says where placement puts it: ``floor`` (free-standing),
    ``floor_wall`` (back against a wall), ``wall`` (hung on a wall), ``outer_wall`` (a window),
    ``window`` (next to a window, e.g. curtains), ``doorway`` or ``surface`` (set on another
    object's surface). ``clearance`` is free floor kept all round a free-standing object (a
    kitchen island, a room divider) so that the agent can walk round it.
    """

    half: tuple[float, float]
    height: float
    surfaces: list[Surface] = field(default_factory=list)
    variant: str = ""
    mount: str = "floor"
    clearance: float = 0.0


@dataclass(frozen=True)
class GeomSpec:
    """One primitive of an object, in its local frame, before it joins a MuJoCo body."""

    kind: mujoco.mjtGeom
    pos: Vec3
    size: tuple[float, float, float]
    material: str
    quat: tuple[float, float, float, float] | None
    rgba: tuple[float, float, float, float] | None


class Parts:
    """Collects the geoms of one object; every random choice comes from ``rng``.

    Geoms are recorded, not added to a spec, so that an object that finds no place costs
    nothing to drop; :meth:`add_to` puts them on the object's body once it is placed.
    ``opening`` is the ``(width, height)`` of the doorway a door leaf must fit, when known.
    """

    def __init__(self, materials: MaterialLibrary, rng: np.random.Generator,
                 opening: tuple[float, float] | None = None) -> None:
        self.materials = materials
        self.rng = rng
        self.opening = opening
        self.geoms: list[GeomSpec] = []

    def add_to(self, body: mujoco.MjsBody) -> None:
        """Add the recorded geoms to ``body`` (visual only: no contacts)."""
        for g in self.geoms:
            geom = body.add_geom(type=g.kind, pos=list(g.pos), size=list(g.size),
                                 material=g.material)
            if g.quat is not None:
                geom.quat = list(g.quat)
            if g.rgba is not None:
                geom.rgba = list(g.rgba)
            geom.contype = 0
            geom.conaffinity = 0

    def mat(self, role: str) -> str:
        """Pick a material name of ``role``."""
        return self.materials.pick(role, self.rng)

    def finish(self, wood: float = 0.55) -> str:
        """A case material shared by many categories: wood (chance ``wood``) or a paint."""
        return self.mat("wood") if self.rng.random() < wood else self.mat("paint")

    def uniform(self, low: float, high: float) -> float:
        """A float drawn uniformly from ``[low, high)``."""
        return float(self.rng.uniform(low, high))

    def choice(self, options: list[str] | tuple[str, ...]) -> str:
        """One of ``options``."""
        return options[int(self.rng.integers(len(options)))]

    def _add(self, kind: mujoco.mjtGeom, pos: Vec3, size: list[float], material: str,
             quat: list[float] | None, rgba: tuple[float, float, float, float] | None) -> None:
        self.geoms.append(GeomSpec(kind, (pos[0], pos[1], pos[2]), (size[0], size[1], size[2]),
                                   material,
                                   None if quat is None else (quat[0], quat[1], quat[2], quat[3]),
                                   rgba))

    def box(self, pos: Vec3, half: Vec3, material: str, *, quat: list[float] | None = None,
            rgba: tuple[float, float, float, float] | None = None) -> None:
        """A box centred at ``pos`` with half-sizes ``half``."""
        self._add(mujoco.mjtGeom.mjGEOM_BOX, pos, list(half), material, quat, rgba)

    def cylinder(self, pos: Vec3, radius: float, half_height: float, material: str, *,
                 axis: str = "z", rgba: tuple[float, float, float, float] | None = None
                 ) -> None:
        """A cylinder centred at ``pos`` along ``axis`` (x, y, z; ``-y``: the cap facing +y
        shows a texture upright)."""
        quat = {"z": None, "x": quat_axis_angle("y", 90), "y": quat_axis_angle("x", 90),
                "-y": quat_axis_angle("x", -90)}[axis]
        self._add(mujoco.mjtGeom.mjGEOM_CYLINDER, pos, [radius, half_height, 0],
                         material, quat, rgba)

    def capsule(self, pos: Vec3, radius: float, half_height: float, material: str, *,
                quat: list[float] | None = None) -> None:
        """A capsule centred at ``pos``; its axis is local z rotated by ``quat``."""
        self._add(mujoco.mjtGeom.mjGEOM_CAPSULE, pos, [radius, half_height, 0],
                         material, quat, None)

    def sphere(self, pos: Vec3, radius: float, material: str) -> None:
        """A sphere."""
        self._add(mujoco.mjtGeom.mjGEOM_SPHERE, pos, [radius, 0, 0], material, None, None)

    def ellipsoid(self, pos: Vec3, radii: Vec3, material: str, *,
                  quat: list[float] | None = None,
                  rgba: tuple[float, float, float, float] | None = None) -> None:
        """An ellipsoid with the given radii."""
        self._add(mujoco.mjtGeom.mjGEOM_ELLIPSOID, pos, list(radii), material, quat, rgba)

    def legs(self, half_x: float, half_y: float, height: float, material: str, *,
             inset: float = 0.03, radius: float = 0.02, round_legs: bool = True,
             count: int = 4) -> None:
        """Vertical legs of ``height`` at the corners of a ``2 half_x x 2 half_y`` footprint."""
        if count == 3:
            corners = [(0.0, half_y - inset), (-(half_x - inset), -(half_y - inset)),
                       (half_x - inset, -(half_y - inset))]
        else:
            corners = [(sx * (half_x - inset), sy * (half_y - inset))
                       for sx in (-1, 1) for sy in (-1, 1)]
        for x, y in corners:
            if round_legs:
                self.cylinder((x, y, height / 2), radius, height / 2, material)
            else:
                self.box((x, y, height / 2), (radius, radius, height / 2), material)
