"""Room-type priors: which categories a room of each kind holds, and how many on average.

Counts are Poisson means per room. With visibility-based episode sampling they give a long
tail like the paper's test set (door and chair common, toilet and clothes rare).
"""

from __future__ import annotations

ROOM_PRIORS: dict[str, dict[str, float]] = {
    "living_room": {
        "sofa": 2.4, "seating": 0.6, "table": 1.7, "chair": 2.1, "cushion": 7.0,
        "picture": 1.8, "plant": 1.6, "tv_monitor": 0.4, "fireplace": 0.8, "cabinet": 0.55,
        "furniture": 0.08, "window": 1.0, "curtain": 0.6, "mirror": 0.1, "stool": 0.2,
        "counter": 0.15, "chest_of_drawers": 0.1, "gym_equipment": 0.05,
    },
    "kitchen": {
        "counter": 1.3, "appliances": 0.8, "cabinet": 0.8, "table": 1.2, "chair": 1.8,
        "stool": 0.6, "plant": 0.5, "window": 0.8, "picture": 0.4, "curtain": 0.2,
        "sink": 0.15, "tv_monitor": 0.05,
    },
    "bedroom": {
        "bed": 1.2, "cushion": 3.2, "chest_of_drawers": 0.7, "cabinet": 0.4, "furniture": 0.1,
        "chair": 1.4, "mirror": 0.2, "picture": 1.1, "window": 0.9, "curtain": 0.6,
        "plant": 0.6, "clothes": 0.2, "tv_monitor": 0.15, "seating": 0.3, "table": 0.6,
        "sofa": 0.25, "fireplace": 0.1, "gym_equipment": 0.05, "stool": 0.1,
    },
    "bathroom": {
        "toilet": 0.4, "sink": 0.35, "bathtub": 0.25, "shower": 0.3, "mirror": 0.45,
        "towel": 0.3, "cabinet": 0.3, "window": 0.3, "plant": 0.3, "appliances": 0.1,
        "stool": 0.1, "picture": 0.15, "chair": 0.1,
    },
    "office": {
        "table": 1.4, "chair": 3.0, "cabinet": 0.55, "furniture": 0.08, "tv_monitor": 0.3,
        "plant": 0.8, "picture": 1.0, "window": 0.8, "chest_of_drawers": 0.2, "curtain": 0.3,
        "seating": 0.2, "sofa": 0.3, "bed": 0.1, "gym_equipment": 0.05, "cushion": 0.4,
    },
    "gym": {
        "gym_equipment": 1.1, "mirror": 0.2, "seating": 0.4, "window": 0.7, "plant": 0.3,
        "stool": 0.3, "towel": 0.1, "picture": 0.3, "chair": 0.3, "tv_monitor": 0.2,
    },
    "hallway": {
        "picture": 1.5, "plant": 0.5, "cabinet": 0.4, "seating": 0.3, "mirror": 0.2,
        "clothes": 0.1, "furniture": 0.05, "chest_of_drawers": 0.2, "window": 0.2,
        "table": 0.2, "chair": 0.3, "stool": 0.1,
    },
}
"""Poisson mean count of each category in a room of each kind."""

CLUTTER_PER_ROOM = 4.0
"""Poisson mean count of unlabelled clutter items per room."""

CLUTTER_MIX: dict[str, float] = {
    "box": 0.08, "vase": 0.1, "floor_lamp": 0.06, "table_lamp": 0.1, "books": 0.12,
    "bin": 0.05, "rug": 0.05, "bowl": 0.12, "bottles": 0.1, "laptop": 0.06,
    "low_shelf": 0.1, "divider": 0.02,
}
"""Share of each clutter kind: mostly small things set on tables and counters (occluders at
mid height), some low shelves and dividers standing free in the room."""

DOOR_PROBABILITY = 0.8
"""Chance that an interior doorway holds an (open) door leaf."""

SURFACE_HOSTS: dict[str, tuple[str, ...]] = {
    "cushion": ("sofa", "bed", "seating", "chair"),
    "tv_monitor": ("cabinet", "chest_of_drawers", "furniture", "table", "counter"),
    "towel": ("cabinet", "chest_of_drawers", "sink", "bed", "table", "seating", "furniture"),
    "clothes": ("bed", "seating", "table", "chest_of_drawers"),
}
"""Categories set on other objects' surfaces, and which hosts they accept (clutter: any)."""

COMPANIONS: dict[str, tuple[str, float]] = {"table": ("chair", 0.85), "counter": ("stool", 0.35)}
"""Objects placed around a host: the companion category and the chance per host side."""
