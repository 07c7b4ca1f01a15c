"""Episode records and files: gzip JSON shaped like Habitat episode datasets.

Files hold ``{"episodes": [record, ...], "evar": {...}}``. A record has the paper's released
fields in Habitat's conventions (y-up positions, quaternions ``[x, y, z, w]``) plus ours. The
loader converts to our z-up world: Habitat ``(x, y, z)`` is MuJoCo ``(x, -z, y)``; a heading
``yaw`` (rad from +x, counter-clockwise seen from above) is the rotation ``yaw - pi/2`` about
Habitat's +y (its agents look along -z).

The release misspells ``target_categrory``; we read both spellings and write
``target_category``.
"""

from __future__ import annotations

import gzip
import json
import math
import os
import zlib
from collections.abc import Sequence
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

from evar.errors import DataFileError
from evar.fileio import atomic_write_bytes
from evar.task import (
    CATEGORIES,
    OPEN_SET_CATEGORIES,
    REFERENCE_RESOLUTION,
    SPLITS,
    difficulty_level,
    difficulty_score,
    target_class_index,
)

MISSPELLED_CATEGORY = "target_categrory"


def to_habitat(x: float, y: float, z: float) -> list[float]:
    """MuJoCo z-up ``(x, y, z)`` to Habitat y-up ``[x, z, -y]``."""
    return [x, z, -y]


def from_habitat(position: Sequence[float]) -> tuple[float, float, float]:
    """Habitat y-up ``[x, y, z]`` to MuJoCo z-up ``(x, -z, y)``."""
    hx, hy, hz = position
    return float(hx), float(-hz), float(hy)


def yaw_to_quaternion(yaw: float) -> list[float]:
    """Heading to Habitat's ``[x, y, z, w]`` rotation about +y by ``yaw - pi/2``."""
    half = (yaw - math.pi / 2) / 2
    return [0.0, math.sin(half), 0.0, math.cos(half)]


def quaternion_to_yaw(quaternion: Sequence[float]) -> float:
    """Inverse of :func:`yaw_to_quaternion` (the rotation's component about +y)."""
    _qx, qy, _qz, qw = quaternion
    theta = 2 * math.atan2(qy, qw)
    return (theta + math.pi / 2 + math.pi) % (2 * math.pi) - math.pi


@dataclass(frozen=True)
class Episode:
    """One recognition episode, in our z-up world frame.

    ``start_position`` is the agent's floor position; ``target_center`` the centre of the
    target's bounding box; ``euclidean_distance`` the distance between them (m). Pixel counts
    are at ``reference_resolution``. ``start_tilt_deg`` is the camera's starting tilt (deg,
    positive up; 0 for records that lack it, such as the paper's release).
    """

    episode_id: str
    scene_id: str
    split: str
    apartment_seed: int
    start_position: tuple[float, float, float]
    start_yaw: float
    target_id: int
    target_category: str
    target_center: tuple[float, float, float]
    euclidean_distance: float
    unocc_percent: float
    vis_percent: float
    obs_pixels_unocc: int
    obs_pixels_vis_all: int
    obs_pixels_all: int
    difficulty: int
    difficulty_score: float
    generator: str
    reference_resolution: tuple[int, int] = REFERENCE_RESOLUTION
    start_tilt_deg: float = 0.0

    @property
    def target_category_index(self) -> int:
        """Class index of the target category (``UNKNOWN_CLASS``, -1, for an open-set one)."""
        return target_class_index(self.target_category)

    def to_record(self) -> dict[str, Any]:
        """The record written to files (Habitat conventions plus our fields)."""
        record = asdict(self)
        record["start_position"] = to_habitat(*self.start_position)
        record["start_rotation"] = yaw_to_quaternion(self.start_yaw)
        record["target_center"] = to_habitat(*self.target_center)
        record["target_category_index"] = self.target_category_index
        record["reference_resolution"] = list(self.reference_resolution)
        del record["start_yaw"]
        return record


def _field(record: dict[str, Any], name: str, where: str) -> Any:
    if name == "target_category" and name not in record and MISSPELLED_CATEGORY in record:
        return record[MISSPELLED_CATEGORY]
    if name not in record:
        raise DataFileError(f"{where} is missing field {name!r}")
    return record[name]


def _number(record: dict[str, Any], name: str, where: str, low: float, high: float) -> float:
    value = _field(record, name, where)
    if isinstance(value, bool) or not isinstance(value, int | float) or not (
            low <= value <= high) or math.isnan(value):
        raise DataFileError(f"{where}: field {name!r} = {value!r} is not a number in "
                            f"[{low}, {high}]")
    return float(value)


MAX_COORDINATE = 1e4
"""Positions (m) beyond this are refused: no scene is 10 km across."""


def _vector(record: dict[str, Any], name: str, where: str, length: int,
            bound: float = MAX_COORDINATE) -> list[float]:
    value = _field(record, name, where)
    if not (isinstance(value, list) and len(value) == length and all(
            isinstance(v, int | float) and not isinstance(v, bool) and math.isfinite(v)
            and abs(v) <= bound for v in value)):
        raise DataFileError(f"{where}: field {name!r} must be a list of {length} numbers "
                            f"within +-{bound:g}, got {value!r}")
    return [float(v) for v in value]


def _integer(record: dict[str, Any], name: str, where: str, low: int, default: int | None = None
             ) -> int:
    value = record.get(name, default) if default is not None else _field(record, name, where)
    if isinstance(value, bool) or not isinstance(value, int) or value < low:
        raise DataFileError(f"{where}: field {name!r} = {value!r} is not an integer >= {low}")
    return value


def _text(record: dict[str, Any], name: str, where: str) -> str:
    value = _field(record, name, where)
    if isinstance(value, bool) or not isinstance(value, str | int) or str(value) == "":
        raise DataFileError(f"{where}: field {name!r} = {value!r} is not a non-empty string")
    return str(value)


def _count(record: dict[str, Any], name: str, where: str) -> int:
    value = _number(record, name, where, 0, 1e9)
    if not value.is_integer():
        raise DataFileError(f"{where}: field {name!r} = {value!r} is not a whole number of "
                            "pixels")
    return int(value)


def _check_consistent(record: dict[str, Any], where: str, *, distance: float,
                      rotation: list[float], pixels: list[int], score: float) -> None:
    """An evar-made record's fields agree with each other (the paper's released ones are
    taken as they are): the distance with the positions, a unit quaternion about the vertical
    axis, pixel counts in order (in-window unoccluded <= visible <= amodal), the difficulty
    score with its formula and the level with the score, a known split."""
    if abs(distance - record["euclidean_distance"]) > 1e-3:
        raise DataFileError(f"{where}: euclidean_distance {record['euclidean_distance']} "
                            f"contradicts its positions ({distance:.3f} m apart)")
    if abs(math.hypot(*rotation) - 1) > 1e-6 or abs(rotation[0]) > 1e-6 or abs(
            rotation[2]) > 1e-6:
        raise DataFileError(f"{where}: start_rotation {rotation} is not a unit quaternion "
                            "[0, y, 0, w] about the vertical axis (the agent's heading)")
    if not pixels[0] <= pixels[1] <= pixels[2]:
        raise DataFileError(f"{where}: pixel counts must satisfy obs_pixels_unocc <= "
                            f"obs_pixels_vis_all <= obs_pixels_all, got {pixels}")
    formula = difficulty_score(record["vis_percent"], record["euclidean_distance"], pixels[0])
    if abs(score - formula) > 1e-6:
        raise DataFileError(f"{where}: difficulty_score {score} contradicts its fields (the "
                            f"formula gives {formula:.6f})")
    if record["difficulty"] != difficulty_level(score):
        raise DataFileError(f"{where}: difficulty {record['difficulty']} contradicts "
                            f"difficulty_score {score} (level {difficulty_level(score)})")
    if record.get("split") not in SPLITS:
        raise DataFileError(f"{where}: split {record.get('split')!r} is not one of "
                            f"{', '.join(SPLITS)}")


def episode_from_record(record: dict[str, Any], where: str = "record") -> Episode:
    """Validate one record (ours or the paper's released format) and convert it.

    Raises:
        DataFileError: naming ``where`` and the field, for any missing or invalid field.
    """
    if not isinstance(record, dict):
        raise DataFileError(f"{where} is not a JSON object")
    category = _field(record, "target_category", where)
    if category not in CATEGORIES + OPEN_SET_CATEGORIES:
        raise DataFileError(f"{where}: unknown target_category {category!r}; valid: "
                            f"{', '.join(CATEGORIES + OPEN_SET_CATEGORIES)}")
    distance = _number(record, "euclidean_distance", where, 0.0, 1e3)
    vis = _number(record, "vis_percent", where, 0.0, 1.0)
    unocc = _number(record, "unocc_percent", where, 0.0, 1.0)
    pixels = [_count(record, name, where)
              for name in ("obs_pixels_unocc", "obs_pixels_vis_all", "obs_pixels_all")]
    level = _field(record, "difficulty", where)
    if level not in (0, 1, 2) or isinstance(level, bool):
        raise DataFileError(f"{where}: difficulty must be 0, 1 or 2, got {level!r}")
    episode_id = _text(record, "episode_id", where)
    resolution = _vector(record, "reference_resolution", where, 2, 1e5) if (
        "reference_resolution" in record) else list(REFERENCE_RESOLUTION)
    if min(resolution) < 1 or any(v != int(v) for v in resolution):
        raise DataFileError(f"{where}: reference_resolution must be two whole numbers >= 1, "
                            f"got {resolution}")
    start = from_habitat(_vector(record, "start_position", where, 3))
    center = from_habitat(_vector(record, "target_center", where, 3))
    rotation = _vector(record, "start_rotation", where, 4)
    generator = record.get("generator", "released")
    if not isinstance(generator, str):
        raise DataFileError(f"{where}: field 'generator' = {generator!r} is not a string")
    score = _number(record, "difficulty_score", where, -1e9, 1e9) if (
        "difficulty_score" in record) else difficulty_score(vis, distance, pixels[0])
    if generator != "released":
        _check_consistent(record, where, distance=math.dist(start, center), rotation=rotation,
                          pixels=pixels, score=score)
    return Episode(
        episode_id=episode_id,
        scene_id=_text(record, "scene_id", where),
        split=str(record.get("split", "released")),
        apartment_seed=_integer(record, "apartment_seed", where, -1, default=-1),
        start_position=start,
        start_yaw=quaternion_to_yaw(rotation),
        target_id=_integer(record, "target_id", where, 0),
        target_category=category,
        target_center=center,
        euclidean_distance=distance,
        unocc_percent=unocc,
        vis_percent=vis,
        obs_pixels_unocc=pixels[0],
        obs_pixels_vis_all=pixels[1],
        obs_pixels_all=pixels[2],
        difficulty=int(level),
        difficulty_score=score,
        generator=generator,
        reference_resolution=(int(resolution[0]), int(resolution[1])),
        start_tilt_deg=_number(record, "start_tilt_deg", where, -90.0, 90.0)
        if "start_tilt_deg" in record else 0.0,
    )


def _load_json(path: Path) -> Any:
    try:
        raw = path.read_bytes()
    except FileNotFoundError:
        hint = (f" (nor a split: {', '.join(SPLITS)})" if path.parent == Path(".")
                and not path.suffix else "")
        raise DataFileError(f"{path}: episodes file does not exist{hint}") from None
    except OSError as error:
        raise DataFileError(f"{path}: cannot read ({error.strerror})") from None
    if raw[:2] == b"\x1f\x8b":
        try:
            raw = gzip.decompress(raw)
        except (OSError, EOFError, zlib.error) as error:
            raise DataFileError(f"{path}: truncated or corrupt gzip ({error})") from None
    try:
        return json.loads(raw)
    except (json.JSONDecodeError, UnicodeDecodeError) as error:
        raise DataFileError(f"{path}: not valid JSON ({error})") from None


def _records(data: Any, path: Path) -> list[Any]:
    if isinstance(data, dict) and "episodes" in data:
        data = data["episodes"]
    if not isinstance(data, list):
        raise DataFileError(f"{path}: expected {{\"episodes\": [...]}} or a list of records")
    return data


def load_episodes(path: str | os.PathLike[str]) -> list[Episode]:
    """Read and validate an episodes file (gzip or plain JSON; ours or released records).

    Raises:
        DataFileError: for a missing, truncated or corrupt file, or an invalid record; the
            message names the file, the record and the field.
    """
    path = Path(path)
    records = _records(_load_json(path), path)
    episodes = []
    for index, record in enumerate(records):
        label = record.get("episode_id", "?") if isinstance(record, dict) else "?"
        episodes.append(episode_from_record(record, f"{path}: episode {index} (id {label})"))
    ids = [e.episode_id for e in episodes]
    if len(set(ids)) != len(ids):
        raise DataFileError(f"{path}: duplicate episode ids")
    return episodes


def save_episodes(path: str | os.PathLike[str], episodes: Sequence[Episode],
                  meta: dict[str, Any] | None = None) -> Path:
    """Write episodes as gzip JSON, atomically. ``mtime=0`` keeps the bytes reproducible."""
    payload = {"episodes": [e.to_record() for e in episodes], "evar": meta or {}}
    text = json.dumps(payload, separators=(",", ":"), sort_keys=True).encode()
    return atomic_write_bytes(path, gzip.compress(text, compresslevel=9, mtime=0))
