"""Procedural builders of the 27 categories and of unlabelled clutter.

A builder is ``fn(parts: Parts) -> Shape``: it adds primitive geoms to the object's body in its
local frame (see :class:`Shape`) and draws every random choice from ``parts.rng``.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping

from evar.errors import UnknownNameError
from evar.task import CATEGORIES
from evar.world.scene.objects.bathroom import build_bathtub, build_shower, build_sink, build_toilet
from evar.world.scene.objects.decor import (
    CLUTTER_KINDS,
    build_clutter,
    build_gym_equipment,
    build_plant,
)
from evar.world.scene.objects.fixtures import (
    build_clothes,
    build_curtain,
    build_door,
    build_fireplace,
    build_mirror,
    build_picture,
    build_towel,
    build_tv_monitor,
    build_window,
)
from evar.world.scene.objects.open_set import OPEN_SET_BUILDERS, OPEN_SET_PRIORS
from evar.world.scene.objects.parts import Parts, Shape, Surface
from evar.world.scene.objects.seating import (
    build_bed,
    build_chair,
    build_cushion,
    build_seating,
    build_sofa,
    build_stool,
)
from evar.world.scene.objects.storage import (
    build_appliances,
    build_cabinet,
    build_chest_of_drawers,
    build_counter,
    build_furniture,
    build_table,
)
from evar.world.scene.priors import ROOM_PRIORS, SURFACE_HOSTS

Builder = Callable[[Parts], Shape]

CATEGORY_BUILDERS: dict[str, Builder] = {
    "door": build_door, "chair": build_chair, "window": build_window,
    "picture": build_picture, "table": build_table, "cabinet": build_cabinet,
    "plant": build_plant, "cushion": build_cushion, "curtain": build_curtain,
    "sofa": build_sofa, "counter": build_counter, "stool": build_stool, "bed": build_bed,
    "seating": build_seating, "chest_of_drawers": build_chest_of_drawers,
    "mirror": build_mirror, "appliances": build_appliances, "fireplace": build_fireplace,
    "tv_monitor": build_tv_monitor, "gym_equipment": build_gym_equipment, "sink": build_sink,
    "furniture": build_furniture, "bathtub": build_bathtub, "towel": build_towel,
    "shower": build_shower, "clothes": build_clothes, "toilet": build_toilet,
}
"""The registry of buildable categories, in placement order: the task's 27 first (in the
task's order), then any added with :func:`register_category`."""
assert tuple(CATEGORY_BUILDERS) == CATEGORIES, "builder registry must follow CATEGORIES order"


def register_category(name: str, builder: Builder, *, rooms: Mapping[str, float],
                      hosts: tuple[str, ...] | None = None) -> None:
    """Make the world build and place a new category (e.g. an open-set object): one call.

    Args:
        name: the category name (not one of the registered ones).
        builder: ``fn(parts) -> Shape``, drawing every random choice from ``parts.rng``.
        rooms: Poisson mean count per room kind (see :data:`ROOM_PRIORS`).
        hosts: for a ``surface`` item, the categories it may stand on.

    Its counts come from a random stream of their own and its objects are placed last in
    each room, so an apartment where none is drawn is unchanged. It is not a class of the task
    (``evar.task.CATEGORIES``) until added there (then recognizers must be retrained), nor an
    open-set one: its objects are scenery, never an episode's target.
    """
    if name in CATEGORY_BUILDERS:
        raise ValueError(f"category {name!r} is already registered")
    unknown = sorted(set(rooms) - set(ROOM_PRIORS))
    if unknown:
        raise UnknownNameError("room kind", unknown[0], list(ROOM_PRIORS))
    CATEGORY_BUILDERS[name] = builder
    for kind, mean in rooms.items():
        ROOM_PRIORS[kind][name] = float(mean)
    if hosts is not None:
        SURFACE_HOSTS[name] = hosts


def category_builder(category: str) -> Builder:
    """The builder of a category (an open-set one too); raises :class:`UnknownNameError`
    listing the valid ones."""
    builder = CATEGORY_BUILDERS.get(category) or OPEN_SET_BUILDERS.get(category)
    if builder is None:
        raise UnknownNameError("category", category,
                               list(CATEGORY_BUILDERS) + list(OPEN_SET_BUILDERS))
    return builder


__all__ = [
    "CATEGORY_BUILDERS",
    "CLUTTER_KINDS",
    "OPEN_SET_BUILDERS",
    "OPEN_SET_PRIORS",
    "Builder",
    "Parts",
    "Shape",
    "Surface",
    "build_clutter",
    "category_builder",
    "register_category",
]
