"""The paper's 27 target categories (its test-set order, most to least common)."""

from __future__ import annotations

from evar.errors import UnknownNameError

CATEGORIES: tuple[str, ...] = (
    "door", "chair", "window", "picture", "table", "cabinet", "plant", "cushion", "curtain",
    "sofa", "counter", "stool", "bed", "seating", "chest_of_drawers", "mirror", "appliances",
    "fireplace", "tv_monitor", "gym_equipment", "sink", "furniture", "bathtub", "towel",
    "shower", "clothes", "toilet",
)
"""Category names; a category's index in this tuple is its class index."""

NUM_CLASSES = len(CATEGORIES)

CONFUSABLE_GROUPS: tuple[tuple[str, ...], ...] = (
    ("cabinet", "chest_of_drawers", "appliances", "furniture"),
    ("chair", "stool", "seating"),
    ("picture", "mirror", "tv_monitor", "window"),
    ("curtain", "towel", "clothes"),
    ("table", "counter"),
    ("shower", "bathtub"),
)
"""Groups that look alike from a poor view; the builders keep them alike on purpose."""

_INDEX = {name: index for index, name in enumerate(CATEGORIES)}


def category_index(name: str) -> int:
    """Class index of a category name; raises :class:`UnknownNameError` listing valid names."""
    try:
        return _INDEX[name]
    except KeyError:
        raise UnknownNameError("category", name, CATEGORIES) from None
