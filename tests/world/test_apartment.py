import numpy as np
import pytest

from evar.errors import ConfigError
from evar.task import CATEGORIES
from evar.world import build_apartment
from evar.world.scene.layout import WALL_THICKNESS
from evar.world.sim.kinematics import AgentConfig

RADIUS = AgentConfig().radius


def test_same_seed_same_apartment():
    a, b = build_apartment(7, "val"), build_apartment(7, "val")
    for field in ("geom_pos", "geom_size", "geom_rgba", "geom_quat", "tex_data", "body_pos"):
        assert np.array_equal(getattr(a.model, field), getattr(b.model, field)), field
    assert [o.category for o in a.objects] == [o.category for o in b.objects]


def test_splits_are_disjoint_and_test_has_its_own_style():
    train, test = build_apartment(3, "train"), build_apartment(3, "test")
    assert train.model.ngeom != test.model.ngeom or not np.array_equal(
        train.model.geom_pos, test.model.geom_pos)
    assert not np.array_equal(train.model.tex_data[:1000], test.model.tex_data[:1000])


def test_val_shift_styles_share_no_colour_with_train_test_or_each_other():
    from dataclasses import fields

    from evar.world.scene.materials import SHIFT_STYLES, TEST_STYLE, TRAIN_STYLE, style_of

    assert style_of("val", 7) is TRAIN_STYLE and style_of("test-open", 7) is TEST_STYLE
    assert [style_of("val-shift", seed) for seed in range(4)] == [*SHIFT_STYLES, SHIFT_STYLES[0]]
    assert [s.tile_checker for s in SHIFT_STYLES] == [True, True, False]
    for k, style in enumerate(SHIFT_STYLES):
        for field in fields(style):
            ours = getattr(style, field.name)
            if isinstance(ours, tuple):  # palettes: no colour (or tile pair) of another style
                for other in (TRAIN_STYLE, TEST_STYLE, *SHIFT_STYLES[k + 1:]):
                    assert not set(ours) & set(getattr(other, field.name)), (style.name,
                                                                             field.name)
    shifted = build_apartment(3, "val-shift")
    assert shifted.split == "val-shift"
    assert not np.array_equal(build_apartment(3, "val").model.tex_data[:1000],
                              shifted.model.tex_data[:1000])


def test_unknown_split_has_no_style():
    from evar.errors import UnknownNameError
    from evar.world.scene.materials import style_of

    with pytest.raises(UnknownNameError, match="val-shift"):
        style_of("vall", 0)


def test_objects_are_inside_their_rooms_and_indexed(apartment):
    assert np.all(apartment.geom_object[apartment.geom_object >= 0] < len(apartment.objects))
    for placed in apartment.objects:
        assert np.all(apartment.geom_object[placed.geom_ids] == placed.index)
        if placed.category == "door":
            continue
        room = apartment.plan.rooms[placed.room]
        assert room.contains(placed.pose.x, placed.pose.y, margin=-WALL_THICKNESS), placed
    cats = {o.category for o in apartment.targets}
    assert cats <= set(CATEGORIES) and "door" in cats


def test_all_categories_appear_across_apartments():
    seen = set()
    for seed in range(20):
        seen |= {o.category for o in build_apartment(seed, "train").targets}
    assert seen == set(CATEGORIES)


def test_windows_on_outer_walls_and_doors_in_doorways():
    apartment = build_apartment(2, "train")
    plan = apartment.plan
    for placed in apartment.targets:
        x, y = placed.pose.x, placed.pose.y
        if placed.category == "window":
            on_outer = min(abs(x), abs(x - plan.width), abs(y), abs(y - plan.depth))
            assert on_outer <= WALL_THICKNESS / 2 + 1e-6
        if placed.category == "door":
            near = min(np.hypot(x - d.position[0], y - d.position[1]) for d in plan.doorways)
            outer = min(abs(x), abs(x - plan.width), abs(y), abs(y - plan.depth))
            assert near <= 1.0 or outer <= 0.2


def test_cushions_sit_on_seats_and_beds_never_on_the_floor():
    from evar.world.scene.priors import SURFACE_HOSTS

    hosts = {}
    for seed in range(6):
        apartment = build_apartment(seed, "train")
        for placed in apartment.objects:
            if placed.category != "cushion":
                continue
            assert placed.shape.mount == "surface" and placed.pose.z > 0.3, (seed, placed)
            under = [o for o in apartment.objects if o.category in SURFACE_HOSTS["cushion"]
                     and abs(o.pose.x - placed.pose.x) < max(o.shape.half) + 0.05
                     and abs(o.pose.y - placed.pose.y) < max(o.shape.half) + 0.05]
            assert under, (seed, placed)
            hosts.setdefault(under[0].category, 0)
            hosts[under[0].category] += 1
    assert sum(hosts.values()) >= 10 and {"sofa", "bed"} <= set(hosts)


@pytest.mark.parametrize("split,seed", [("dev", 0), ("train", -1)])
def test_bad_split_or_seed(split, seed):
    with pytest.raises(ConfigError):
        build_apartment(seed, split)


def test_doorways_stay_passable():
    """Door leaves swing clear and furniture keeps off: the agent's body fits every doorway."""
    for seed in range(8):
        apartment = build_apartment(seed, "train")
        for d in apartment.plan.doorways:
            x, y = d.position
            for s in (-0.3, 0.0, 0.3):
                px, py = (x + s, y) if d.vertical else (x, y + s)
                assert apartment.grid.is_navigable(px, py, RADIUS), (seed, d)
