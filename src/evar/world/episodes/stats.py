"""Statistics of an episode set next to the paper's released test set (docs/WORLD.md)."""

from __future__ import annotations

import itertools
from collections import Counter
from collections.abc import Sequence
from typing import Any

import numpy as np

from evar.task import CATEGORIES, LEVELS, OPEN_SET_CATEGORIES
from evar.world.episodes.records import Episode

PAPER_CATEGORY_COUNTS: dict[str, int] = {
    "door": 2259, "chair": 1916, "window": 1287, "picture": 1238, "table": 1086,
    "cabinet": 832, "plant": 638, "cushion": 612, "curtain": 553, "sofa": 458, "counter": 250,
    "stool": 242, "bed": 240, "seating": 237, "chest_of_drawers": 217, "mirror": 208,
    "appliances": 177, "fireplace": 151, "tv_monitor": 126, "gym_equipment": 105, "sink": 76,
    "furniture": 66, "bathtub": 65, "towel": 59, "shower": 51, "clothes": 33, "toilet": 18,
}
PAPER_DIFFICULTY = {"easy": 3347, "moderate": 6077, "hard": 3776}
PAPER_DISTANCE_BINS = [3100, 2570, 2227, 1991, 1793, 1519]  # 0.5 m bins, 3.0-6.0
PAPER_VISIBILITY_BINS = [807, 1044, 1122, 1071, 951, 947, 935, 1022, 1202, 4099]  # 10 % bins
PAPER_UNOCC_BINS = [221, 487, 629, 699, 748, 827, 952, 1101, 1398, 6138]


def _shares(counts: Sequence[int | float]) -> list[float]:
    total = float(sum(counts))
    return [c / total if total else 0.0 for c in counts]


def episode_stats(episodes: Sequence[Episode]) -> dict[str, Any]:
    """Counts by category and difficulty (and difficulty by start tilt), distance and
    visibility histograms, with the paper's shares beside ours."""
    by_category = Counter(e.target_category for e in episodes)
    by_level = Counter(LEVELS[e.difficulty] for e in episodes)
    names = CATEGORIES + tuple(c for c in OPEN_SET_CATEGORIES if c in by_category)
    per_category_level = {c: [0, 0, 0] for c in names}
    for e in episodes:
        per_category_level[e.target_category][e.difficulty] += 1
    distance = np.histogram([e.euclidean_distance for e in episodes],
                            bins=np.linspace(3.0, 6.0, 7))[0].tolist()
    vis = np.histogram(np.clip([e.vis_percent for e in episodes], 0, 1 - 1e-9),
                       bins=np.linspace(0, 1, 11))[0].tolist()
    unocc = np.histogram(np.clip([e.unocc_percent for e in episodes], 0, 1 - 1e-9),
                         bins=np.linspace(0, 1, 11))[0].tolist()
    by_tilt: dict[float, list[int]] = {}
    for e in episodes:
        by_tilt.setdefault(e.start_tilt_deg, [0, 0, 0])[e.difficulty] += 1
    counts = [by_category.get(c, 0) for c in names]
    present = [n for n in counts if n]
    return {
        "episodes": len(episodes),
        "apartments": len({(e.split, e.apartment_seed) for e in episodes}),
        "categories_present": len(present),
        "long_tail_ratio": (max(present) / min(present)) if present else 0.0,
        "by_category": {c: {"count": by_category.get(c, 0), "easy": per_category_level[c][0],
                            "moderate": per_category_level[c][1],
                            "hard": per_category_level[c][2],
                            "paper_share": PAPER_CATEGORY_COUNTS[c] / 13200
                            if c in PAPER_CATEGORY_COUNTS else None}
                        for c in names},
        "by_difficulty": {level: by_level.get(level, 0) for level in LEVELS},
        "difficulty_share": dict(zip(LEVELS, _shares([by_level.get(lv, 0) for lv in LEVELS]),
                                     strict=True)),
        "by_start_tilt": {f"{tilt:g}": dict(zip(LEVELS, by_tilt[tilt], strict=True))
                          for tilt in sorted(by_tilt)},
        "paper_difficulty_share": dict(zip(LEVELS, _shares(list(PAPER_DIFFICULTY.values())),
                                           strict=True)),
        "distance_bins_m": [3.0, 3.5, 4.0, 4.5, 5.0, 5.5, 6.0],
        "distance_hist": distance,
        "paper_distance_share": _shares(PAPER_DISTANCE_BINS),
        "mean_distance": float(np.mean([e.euclidean_distance for e in episodes]))
        if episodes else 0.0,
        "visibility_hist": vis,
        "paper_visibility_share": _shares(PAPER_VISIBILITY_BINS),
        "unocc_hist": unocc,
        "paper_unocc_share": _shares(PAPER_UNOCC_BINS),
    }


def format_stats(stats: dict[str, Any]) -> str:
    """A terminal report of :func:`episode_stats`, ours beside the paper's shares."""
    n = max(stats["episodes"], 1)
    lines = [f"{stats['episodes']} episodes in {stats['apartments']} apartments; "
             f"{stats['categories_present']} categories; most/least common = "
             f"{stats['long_tail_ratio']:.1f}x; mean distance {stats['mean_distance']:.2f} m "
             "(paper 4.30 m)", "",
             f"{'category':<18}{'count':>7}{'ours %':>8}{'paper %':>9}   E / M / H"]
    for name, row in sorted(stats["by_category"].items(), key=lambda kv: -kv[1]["count"]):
        paper = "open set" if row["paper_share"] is None else f"{100 * row['paper_share']:.1f}"
        lines.append(f"{name:<18}{row['count']:>7}{100 * row['count'] / n:>8.1f}"
                     f"{paper:>9}   {row['easy']} / {row['moderate']} / {row['hard']}")
    lines += ["", f"{'difficulty':<18}{'count':>7}{'ours %':>8}{'paper %':>9}"]
    for level in LEVELS:
        lines.append(f"{level:<18}{stats['by_difficulty'][level]:>7}"
                     f"{100 * stats['difficulty_share'][level]:>8.1f}"
                     f"{100 * stats['paper_difficulty_share'][level]:>9.1f}")

    if len(stats["by_start_tilt"]) > 1:
        lines += ["", f"{'start tilt (deg)':<18}{'count':>7}   easy / moderate / hard %"]
        for tilt, levels in stats["by_start_tilt"].items():
            count = sum(levels.values())
            shares = " / ".join(f"{100 * levels[lv] / count:.0f}" for lv in LEVELS)
            lines.append(f"{tilt:<18}{count:>7}   {shares}")

    def hist(title: str, labels: list[str], ours: list[int], paper: list[float]) -> None:
        lines.extend(["", f"{title:<18}{'count':>7}{'ours %':>8}{'paper %':>9}"])
        for label, count, share in zip(labels, ours, paper, strict=True):
            lines.append(f"{label:<18}{count:>7}{100 * count / n:>8.1f}{100 * share:>9.1f}")

    edges = stats["distance_bins_m"]
    hist("distance (m)", [f"{a:.1f}-{b:.1f}" for a, b in itertools.pairwise(edges)],
         stats["distance_hist"], stats["paper_distance_share"])
    deciles = [f"{10 * k}-{10 * k + 10} %" for k in range(10)]
    hist("visibility", deciles, stats["visibility_hist"], stats["paper_visibility_share"])
    hist("unoccluded", deciles, stats["unocc_hist"], stats["paper_unocc_share"])
    return "\n".join(lines)
