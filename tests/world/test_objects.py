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


def test_builders_are_deterministic():
    a = build_studio("chair", variants=3, seed=5)
    b = build_studio("chair", variants=3, seed=5)
    assert np.array_equal(a.model.geom_size, b.model.geom_size)
    assert np.array_equal(a.model.geom_pos, b.model.geom_pos)
    c = build_studio("chair", variants=3, seed=6)
    assert not np.array_equal(a.model.geom_size, c.model.geom_size)


def test_unknown_category():
    with pytest.raises(UnknownNameError, match="unknown category 'lamp'"):
        category_builder("lamp")
    with pytest.raises(UnknownNameError):
        category_index("lamp")
