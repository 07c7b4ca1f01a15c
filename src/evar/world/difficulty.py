"""The paper's difficulty score and levels (supplementary; see shared/paper-dataset.md)."""

from __future__ import annotations

REFERENCE_RESOLUTION = (640, 800)
"""(H, W) at which pixel counts, visibility and difficulty are measured."""

PIXEL_SATURATION = 102_400
"""Visible pixels (at 640x800) at which the pixel term of the score saturates."""

MIN_VISIBLE_PIXELS = 300
DISTANCE_RANGE = (3.0, 6.0)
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
