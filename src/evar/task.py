"""What defines the task, not the world: categories, actions, the horizon, difficulty, splits.

This is the bottom layer: it imports no simulator and no model, so a recognizer, a fusion
rule or an episodes file can be used without MuJoCo. The world implements this task; another
world (e.g. Habitat) would implement the same one.

Difficulty follows the paper's released test set: pixel counts, visibility and distance are
measured at the reference resolution 640x800 whatever resolution an agent renders at, and
the score is ``0.2 vis + 0.2 (1 - (d - 3) / 3) + 0.6 min(pixels / 102400, 1)`` with levels
easy (s > 0.66), moderate (0.33 <= s <= 0.66) and hard (s < 0.33).
"""

from __future__ import annotations

from evar.errors import UnknownNameError

# -- categories -------------------------------------------------------------------------------

CATEGORIES: tuple[str, ...] = (
    "door", "chair", "window", "picture", "table", "cabinet", "plant", "cushion", "curtain",
    "sofa", "counter", "stool", "bed", "seating", "chest_of_drawers", "mirror", "appliances",
    "fireplace", "tv_monitor", "gym_equipment", "sink", "furniture", "bathtub", "towel",
    "shower", "clothes", "toilet",
)
"""The paper's 27 target categories (its test-set order, most to least common); a category's
index in this tuple is its class index."""

NUM_CLASSES = len(CATEGORIES)

CONFUSABLE_GROUPS: tuple[tuple[str, ...], ...] = (
    ("cabinet", "chest_of_drawers", "appliances", "furniture"),
    ("chair", "stool", "seating"),
    ("picture", "mirror", "tv_monitor", "window"),
    ("curtain", "towel", "clothes"),
    ("table", "counter"),
    ("shower", "bathtub"),
)
"""Groups that look alike from a poor view; a world's builders keep them alike on purpose."""

_CATEGORY_INDEX = {name: index for index, name in enumerate(CATEGORIES)}


def category_index(name: str) -> int:
    """Class index of a category name; raises :class:`UnknownNameError` listing valid names."""
    try:
        return _CATEGORY_INDEX[name]
    except KeyError:
        raise UnknownNameError("category", name, CATEGORIES) from None


# -- actions and the horizon ------------------------------------------------------------------

ACTIONS: tuple[str, ...] = ("move_forward", "turn_left", "turn_right", "look_up", "look_down")
"""Action names in the paper's order; an action's index is its ``Discrete(5)`` value."""

MOVE_FORWARD, TURN_LEFT, TURN_RIGHT, LOOK_UP, LOOK_DOWN = range(len(ACTIONS))

EPISODE_STEPS = 10
"""T: observations per episode (the first view and nine after actions); the answer is due
at T."""

# -- splits -----------------------------------------------------------------------------------

SPLITS: tuple[str, ...] = ("train", "val", "test", "test-open", "val-shift")
"""Split names: disjoint apartments. ``test-open`` has the test split's style and also
holds objects of :data:`OPEN_SET_CATEGORIES`. ``val-shift`` is a validation split in a style
of its own, held out from both train's and test's, for choosing what must hold under a style
shift (augmentation, calibration) without looking at test. Each has an episodes file under
``data/episodes/`` (train: the pre-sampled pool that training resets draw from)."""

TEST_SPLITS: tuple[str, ...] = ("test", "test-open")
"""Splits that measure results: nothing is chosen or tuned on them (fusion calibration and
training validation refuse their episodes)."""


OPEN_SET_CATEGORIES: tuple[str, ...] = ("piano", "bicycle", "guitar", "ladder", "suitcase",
                                        "globe")
"""Object categories outside the task: no recognizer is trained on them; only the
``test-open`` split's apartments hold them, and its episodes with such a target measure
whether uncertainty rejects the unknown."""

UNKNOWN_CLASS = -1
"""The class index of a target of an open-set category."""


def target_class_index(category: str) -> int:
    """The class index of a target: :func:`category_index` for a task category,
    :data:`UNKNOWN_CLASS` for an open-set one (anything else raises ``UnknownNameError``)."""
    if category in OPEN_SET_CATEGORIES:
        return UNKNOWN_CLASS
    return category_index(category)


GENERATOR_VERSION = "evar-apartments-4"
"""The world's version, recorded in episode files and checkpoints; bumped whenever the same
seed would build a different apartment or sample different episodes (3: the agent's body
radius, 0.18 -> 0.1 m; 4: episodes start level or one look down, a 36 deg camera, cushions on
seats and beds instead of the floor, three val-shift styles)."""

# -- difficulty (the paper's supplementary) ---------------------------------------------------

REFERENCE_RESOLUTION = (640, 800)
"""(H, W) at which pixel counts, visibility and difficulty are measured."""

PIXEL_SATURATION = 102_400
"""Visible pixels (at 640x800) at which the pixel term of the score saturates."""

MIN_VISIBLE_PIXELS = 300
"""Visible target pixels (at 640x800) an episode's first view needs."""

DISTANCE_RANGE = (3.0, 6.0)
"""Start distance to the target (m)."""

LEVELS: tuple[str, ...] = ("easy", "moderate", "hard")
"""Level names by the released ``difficulty`` code: 0 easy, 1 moderate, 2 hard."""


def difficulty_score(vis_percent: float, distance: float, visible_pixels: float) -> float:
    """``0.2 vis + 0.2 (1 - (d - 3) / 3) + 0.6 min(pixels / 102400, 1)``."""
    return (0.2 * vis_percent + 0.2 * (1.0 - (distance - 3.0) / 3.0)
            + 0.6 * min(visible_pixels / PIXEL_SATURATION, 1.0))


def difficulty_level(score: float) -> int:
    """0 easy (s > 0.66), 1 moderate (0.33 <= s <= 0.66), 2 hard (s < 0.33)."""
    if score > 0.66:
        return 0
    if score >= 0.33:
        return 1
    return 2
