"""A neutral studio for looking at single objects: floor, backdrop, lights, nothing else."""

from __future__ import annotations

import zlib
from dataclasses import dataclass, field

import mujoco
import numpy as np

from evar.world.scene.apartment import MAX_OFFSCREEN, PlacedObject, world_aabb
from evar.world.scene.materials import MaterialLibrary, style_of
from evar.world.scene.objects import Parts, category_builder
from evar.world.scene.placement import Pose

SPACING = 8.0  # metres between variants, so neighbours stay out of frame


@dataclass
class Studio:
    """Several variants of one category, side by side along x, each with its own backdrop."""

    category: str
    model: mujoco.MjModel
    data: mujoco.MjData
    objects: list[PlacedObject]
    geom_object: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))
    geom_room: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))


def build_studio(category: str, variants: int = 4, *, seed: int = 0,
                 split: str = "train") -> Studio:
    """Build ``variants`` independent draws of ``category``'s builder in one model."""
    builder = category_builder(category)
    rng = np.random.default_rng(np.random.SeedSequence([zlib.crc32(category.encode()), seed]))
    spec = mujoco.MjSpec()
    spec.visual.quality.offsamples = 0
    spec.visual.quality.shadowsize = 0  # no light casts shadows
    spec.visual.global_.offheight, spec.visual.global_.offwidth = MAX_OFFSCREEN
    spec.visual.headlight.ambient = [0.4, 0.4, 0.4]
    spec.visual.headlight.diffuse = [0.45, 0.45, 0.45]
    spec.visual.map.znear, spec.visual.map.zfar, spec.stat.extent = 0.005, 5.0, 10.0
    materials = MaterialLibrary(spec, style_of(split, seed), rng)
    floor, wall = materials.pick("floor_wood", rng), materials.pick("wall", rng)
    world = spec.worldbody
    objects = []
    for k in range(variants):
        x = k * SPACING
        world.add_geom(type=mujoco.mjtGeom.mjGEOM_BOX, pos=[x, 0, -0.01],
                       size=[SPACING / 2, 4, 0.01], material=floor)
        world.add_geom(type=mujoco.mjtGeom.mjGEOM_BOX, pos=[x, -0.06, 1.5],
                       size=[SPACING / 2, 0.05, 1.5], material=wall)
        light = world.add_light(pos=[x, 2.0, 2.6], dir=[0, -0.5, -1], castshadow=False)
        light.diffuse = [0.35, 0.35, 0.35]
        name = f"variant{k}"
        body = world.add_body(name=name, pos=[x, 0, 0])
        parts = Parts(materials, rng)
        shape = builder(parts)
        parts.add_to(body)
        if shape.mount in ("floor", "floor_wall", "surface"):
            body.pos = [x, shape.half[1] + 0.02, 0]
        objects.append(PlacedObject(k, category, category, 0, Pose(x, 0, 0, 0), shape, name))
    model = spec.compile()
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    geom_object = np.full(model.ngeom, -1, dtype=np.int64)
    for placed in objects:
        placed.geom_ids = np.flatnonzero(model.geom_bodyid == model.body(placed.body_name).id)
        geom_object[placed.geom_ids] = placed.index
        placed.center, placed.half_extents = world_aabb(model, data, placed.geom_ids)
    return Studio(category, model, data, objects, geom_object,
                  np.full(model.ngeom, -1, dtype=np.int64))
