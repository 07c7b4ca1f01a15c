import numpy as np
import pytest

from evar.errors import UnknownNameError
from evar.task import CATEGORIES, category_index
from evar.world.scene.objects import CATEGORY_BUILDERS, category_builder
from evar.world.scene.studio import build_studio


def test_27_categories_in_paper_order():
    assert len(CATEGORIES) == 27
    assert CATEGORIES[0] == "door" and CATEGORIES[-1] == "toilet"
    assert tuple(CATEGORY_BUILDERS) == CATEGORIES
    assert category_index("toilet") == 26


@pytest.mark.parametrize("category", CATEGORIES)
def test_builder_yields_valid_varied_models(category):
    studio = build_studio(category, variants=12, seed=3)
    assert studio.model.ngeom > 12
    variants = set()
    for placed in studio.objects:
        assert len(placed.geom_ids) >= 1
        assert np.all(np.isfinite(placed.center)) and np.all(placed.half_extents > 0)
        assert 0.01 <= placed.shape.height <= 2.6
        assert placed.half_extents[2] * 2 <= 2.6
        variants.add(placed.shape.variant)
    assert len(variants) >= 3, f"{category} has only {variants}"
    sizes = {tuple(np.round(p.half_extents, 3)) for p in studio.objects}
    assert len(sizes) >= 6  # dimensions are randomised too


@pytest.mark.parametrize("category", CATEGORIES)
def test_every_builder_is_a_function_of_its_seed(category):
    a = build_studio(category, variants=3, seed=5)
    b = build_studio(category, variants=3, seed=5)
    for field in ("geom_size", "geom_pos", "geom_quat", "geom_rgba", "geom_matid"):
        assert np.array_equal(getattr(a.model, field), getattr(b.model, field)), field
    c = build_studio(category, variants=3, seed=6)
    assert not (np.array_equal(a.model.geom_size, c.model.geom_size)
                and np.array_equal(a.model.geom_pos, c.model.geom_pos))


def test_registering_a_category_touches_one_registry():
    """One register_category call: the world builds and places the new category."""
    from evar.world.scene.apartment import build_apartment
    from evar.world.scene.objects import Shape, register_category
    from evar.world.scene.priors import ROOM_PRIORS

    def build_crate(parts):
        side = parts.uniform(0.25, 0.35)
        parts.box((0, 0, side), (side, side, side), parts.mat("wood"))
        return Shape((side, side), 2 * side, variant="crate")

    before = build_apartment(4, "train")
    register_category("test_crate", build_crate, rooms=dict.fromkeys(ROOM_PRIORS, 3.0))
    try:
        apartment = build_apartment(4, "train")
        crates = [o for o in apartment.objects if o.category == "test_crate"]
        # built and placed, but no target: it is not a class of the task (nor open-set)
        assert crates and not any(o in apartment.targets for o in crates)
        assert apartment.targets and all(o.category in CATEGORIES for o in apartment.targets)
        assert category_builder("test_crate") is build_crate
        ROOM_PRIORS["bedroom"]["test_crate"] = ROOM_PRIORS["office"]["test_crate"] = 1e-9
        for kind in ROOM_PRIORS:
            if kind not in ("bedroom", "office"):
                del ROOM_PRIORS[kind]["test_crate"]
        same = build_apartment(4, "train")  # none drawn: the apartment is as it was
        assert np.array_equal(same.model.geom_pos, before.model.geom_pos)
        assert np.array_equal(same.model.geom_size, before.model.geom_size)
        with pytest.raises(ValueError, match="already registered"):
            register_category("test_crate", build_crate, rooms={})
    finally:
        del CATEGORY_BUILDERS["test_crate"]
        for means in ROOM_PRIORS.values():
            means.pop("test_crate", None)
    with pytest.raises(UnknownNameError, match="unknown room kind 'attic'"):
        register_category("test_lamp", build_crate, rooms={"attic": 1.0})
    assert "test_lamp" not in CATEGORY_BUILDERS


def test_unknown_category():
    with pytest.raises(UnknownNameError, match="unknown category 'lamp'"):
        category_builder("lamp")
    with pytest.raises(UnknownNameError):
        category_index("lamp")
