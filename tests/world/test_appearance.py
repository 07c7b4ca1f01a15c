"""The world's objects are told apart by shape and parts, not by size, height or colour."""

import math

import numpy as np
import pytest

from evar.task import CATEGORIES
from evar.world import build_apartment
from evar.world.scene.layout import DOOR_HEIGHTS, generate_floor_plan
from evar.world.scene.objects import Shape
from evar.world.scene.objects.parts import AISLE
from evar.world.scene.occupancy import OccupancyGrid
from evar.world.scene.placement import Placer
from evar.world.scene.priors import ROOM_PRIORS
from evar.world.scene.studio import build_studio


def _spread(values):
    return max(values) - min(values)


def _bottoms_and_tops(category, variants=24):
    studio = build_studio(category, variants=variants, seed=1)
    bottoms = [float(o.center[2] - o.half_extents[2]) for o in studio.objects]
    tops = [float(o.center[2] + o.half_extents[2]) for o in studio.objects]
    widths = [float(2 * o.half_extents[0]) for o in studio.objects]
    return bottoms, tops, widths


def test_doors_fit_doorways_of_several_heights():
    heights, centres = [], []
    for seed in range(8):
        apartment = build_apartment(seed, "train")
        tallest_opening = max(d.height for d in apartment.plan.doorways)
        for door in (o for o in apartment.targets if o.category == "door"):
            heights.append(door.shape.height)
            centres.append(float(door.center[2]))
            assert door.shape.height <= max(tallest_opening, DOOR_HEIGHTS[1])
    assert _spread(heights) >= 0.2, heights
    assert _spread(centres) >= 0.1
    for seed in range(5):
        plan = generate_floor_plan(np.random.default_rng(seed))
        assert all(DOOR_HEIGHTS[0] <= d.height <= DOOR_HEIGHTS[1] for d in plan.doorways)


@pytest.mark.parametrize("category,bottom,top,width", [
    ("window", 0.8, 0.8, 1.0), ("picture", 0.5, 0.6, 0.6), ("mirror", 0.5, 0.5, 0.4),
    ("table", 0.0, 0.2, 0.8), ("chair", 0.0, 0.3, 0.15), ("cabinet", 1.0, 0.8, 0.8),
])
def test_sizes_and_heights_vary_within_a_category(category, bottom, top, width):
    """Sill, hanging and seat heights and widths spread widely, so the box does not name it."""
    bottoms, tops, widths = _bottoms_and_tops(category)
    assert _spread(bottoms) >= bottom, (category, bottoms)
    assert _spread(tops) >= top, (category, tops)
    assert _spread(widths) >= width, (category, widths)


def _material_prefixes(category, variants=24):
    studio = build_studio(category, variants=variants, seed=2)
    model = studio.model
    names = {model.material(int(m)).name for m in model.geom_matid if m >= 0}
    return {name.rsplit("_", 1)[0] for name in names}


@pytest.mark.parametrize("role,categories", [
    ("paint", ("cabinet", "appliances", "door", "chest_of_drawers", "counter", "window")),
    ("wood", ("table", "chest_of_drawers", "stool", "door", "cabinet")),
    ("fabric", ("curtain", "clothes", "sofa", "cushion", "bed")),
])
def test_material_pools_are_shared_across_categories(role, categories):
    for category in categories:
        assert role in _material_prefixes(category), (role, category)


def test_mirrors_and_windows_show_varied_content():
    apartment = build_apartment(0, "train")
    model = apartment.model

    def images(role):
        out = []
        for t in range(model.ntex):
            if model.texture(t).name.startswith(f"{role}_"):
                adr, h, w = model.tex_adr[t], model.tex_height[t], model.tex_width[t]
                out.append(model.tex_data[adr:adr + h * w * 3].reshape(h, w, 3).astype(float))
        return out

    for role, count in (("mirror", 3), ("sky", 5), ("art", 8)):
        shown = images(role)
        assert len(shown) >= count, role
        means = np.array([image.mean(axis=(0, 1)) for image in shown])
        assert np.ptp(means, axis=0).max() > 20, role  # not one picture in many copies
        assert all(image.std() > 5 for image in shown), role  # not a plain colour
    sky = np.array([image.mean() for image in images("sky")])
    assert np.ptp(sky) > 20  # clear, overcast, dusk, trees and houses differ


def test_most_categories_are_placed_in_several_room_kinds():
    kinds = {c: {k for k, means in ROOM_PRIORS.items() if means.get(c, 0) > 0}
             for c in CATEGORIES if c != "door"}
    single = sorted(c for c, rooms in kinds.items() if len(rooms) < 2)
    assert set(single) <= {"bathtub", "shower", "toilet"}, single
    for category, room in (("chair", "bedroom"), ("plant", "bathroom"), ("sink", "kitchen"),
                           ("sofa", "office"), ("fireplace", "bedroom")):
        assert room in kinds[category]
    seen: dict[str, set[str]] = {}
    for seed in range(10):
        apartment = build_apartment(seed, "train")
        for o in apartment.targets:
            seen.setdefault(o.category, set()).add(apartment.plan.rooms[o.room].kind)
    assert len(seen["chair"]) >= 3 and len(seen["plant"]) >= 3


def test_test_split_has_more_chairs_than_windows():
    counts = {"chair": 0, "window": 0}
    for seed in range(10):
        for o in build_apartment(seed, "test").targets:
            if o.category in counts:
                counts[o.category] += 1
    assert counts["chair"] > counts["window"], counts


def test_tables_and_counters_carry_clutter():
    on_surfaces = [sum(1 for o in build_apartment(seed, "train").objects
                       if o.category is None and o.pose.z > 0.3) for seed in range(6)]
    assert np.mean(on_surfaces) >= 3, on_surfaces


def test_free_standing_islands_keep_an_aisle():
    """Nothing is later placed within AISLE of an island (the agent can walk round it)."""
    plan = generate_floor_plan(np.random.default_rng(3))
    room = max(plan.rooms, key=lambda r: r.area)
    placer = Placer(plan, OccupancyGrid(plan), np.random.default_rng(0))
    island = Shape((0.8, 0.4), 0.9, clearance=AISLE)
    pose = placer.place(island, room, "counter")
    assert pose is not None
    placer.occupy(pose, island)
    hx, hy = island.half if abs(math.sin(pose.yaw)) < 0.5 else island.half[::-1]
    small = Shape((0.1, 0.1), 0.5)
    for _ in range(100):
        other = placer.place(small, room, "clutter")
        if other is None:
            continue
        placer.occupy(other, small)
        gap_x = abs(other.x - pose.x) - hx - 0.1 * math.sqrt(2)
        gap_y = abs(other.y - pose.y) - hy - 0.1 * math.sqrt(2)
        assert max(gap_x, gap_y) >= AISLE - 0.06, (other, pose)


def test_no_object_geom_is_transparent():
    """The renderer's visible mask compares depths, and transparent geoms write no depth."""
    for category in CATEGORIES:
        studio = build_studio(category, variants=12, seed=4)
        ids = np.concatenate([o.geom_ids for o in studio.objects])
        assert np.all(studio.model.geom_rgba[ids, 3] == 1.0), category
    apartment = build_apartment(5, "train")
    assert np.all(apartment.model.geom_rgba[apartment.geom_object >= 0, 3] == 1.0)
