"""Room-type priors: which categories a room of each kind holds, and how many on average.

Counts are Poisson means per room. With visibility-based episode sampling they give a long
tail like the paper's test set (door and chair common, toilet and clothes rare).
"""

from __future__ import annotations

ROOM_PRIORS: dict[str, dict[str, float]] = {
    "living_room": {
        "sofa": 1.0, "seating": 0.7, "table": 1.2, "chair": 0.8, "cushion": 2.0,
        "picture": 2.0, "plant": 1.4, "tv_monitor": 0.5, "fireplace": 0.35, "cabinet": 0.8,
        "furniture": 0.35, "window": 1.6, "curtain": 0.9, "mirror": 0.2, "stool": 0.2,
    },
    "kitchen": {
        "counter": 1.4, "appliances": 1.1, "cabinet": 1.0, "table": 0.8, "chair": 1.0,
        "stool": 0.6, "plant": 0.4, "window": 1.2, "picture": 0.5, "curtain": 0.3,
    },
    "bedroom": {
        "bed": 1.0, "cushion": 1.0, "chest_of_drawers": 0.8, "cabinet": 0.6, "furniture": 0.4,
        "chair": 0.6, "mirror": 0.4, "picture": 1.2, "window": 1.3, "curtain": 0.9,
        "plant": 0.4, "clothes": 0.35, "tv_monitor": 0.15, "seating": 0.3, "table": 0.3,
    },
    "bathroom": {
        "toilet": 0.7, "sink": 0.9, "bathtub": 0.5, "shower": 0.5, "mirror": 0.7, "towel": 0.8,
        "cabinet": 0.3, "window": 0.5, "plant": 0.2,
    },
    "office": {
        "table": 1.0, "chair": 1.6, "cabinet": 0.9, "furniture": 0.4, "tv_monitor": 0.5,
        "plant": 0.6, "picture": 1.0, "window": 1.2, "chest_of_drawers": 0.3, "curtain": 0.4,
        "seating": 0.2,
    },
    "gym": {
        "gym_equipment": 1.3, "mirror": 0.5, "seating": 0.4, "window": 1.0, "plant": 0.3,
        "stool": 0.3, "towel": 0.2, "picture": 0.4,
    },
    "hallway": {
        "picture": 1.6, "plant": 0.5, "cabinet": 0.5, "seating": 0.3, "mirror": 0.4,
        "clothes": 0.25, "furniture": 0.2, "chest_of_drawers": 0.2, "window": 0.4,
    },
}
"""Poisson mean count of each category in a room of each kind."""

CLUTTER_PER_ROOM = 2.5
"""Poisson mean count of unlabelled clutter items per room."""

DOOR_PROBABILITY = 0.75
"""Chance that an interior doorway holds an (open) door leaf."""

SURFACE_HOSTS: dict[str, tuple[str, ...]] = {
    "cushion": ("sofa", "bed", "seating"),
    "tv_monitor": ("cabinet", "chest_of_drawers", "furniture", "table", "counter"),
    "towel": ("cabinet", "chest_of_drawers", "sink", "bed", "table", "seating", "furniture"),
    "clothes": ("bed", "seating", "table", "chest_of_drawers"),
}
"""Categories set on other objects' surfaces, and which hosts they accept (clutter: any)."""

COMPANIONS: dict[str, tuple[str, float]] = {"table": ("chair", 0.6), "counter": ("stool", 0.35)}
"""Objects placed around a host: the companion category and the chance per host side."""
