"""Fusion parameters chosen on validation rollouts (``evar fusion calibrate``), and the file
that carries them to ``evar eval``.

``ds_discount`` scales each view's evidence by ``w`` before ``ds``; ``w`` is the grid value
whose fused top projected probability (``b + u / K``) at t = T has the lowest ECE on an
agent's rollouts of validation episodes (known targets only). Test episodes (``test``,
``test-open``) are refused, and so are passive agents (one view: nothing to fuse). The
result is a small JSON file tied to the recognizer checkpoint by its sha256, by default next
to it (``CHECKPOINT.fusion.json``).
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from tqdm import tqdm

from evar.agents.base import Agent, make_agent
from evar.agents.loop import run_episodes
from evar.data import portable_path
from evar.errors import ConfigError, DataFileError
from evar.evaluation.metrics import fused_by_step, selective_metrics
from evar.evaluation.rollout import Records, recognise
from evar.fileio import file_sha256
from evar.recognition.checkpoint import check_task_classes, load_recognizer
from evar.recognition.inference import Predictor
from evar.task import NUM_CLASSES, TEST_SPLITS, UNKNOWN_CLASS
from evar.world.episodes.records import load_episodes

FORMAT = "evar-fusion-calibration-1"
RULE = "ds_discount"
W_GRID: tuple[float, ...] = tuple(float(f"{10 ** ((i - 30) / 10):.3g}") for i in range(31))
"""The discount factors tried: 31 log-spaced values from 0.001 to 1 (ten per decade), since a
recognizer trained without the KL term gives evidence hundreds of times larger than one
trained with it, and the best factor scales with it."""
CHUNK = 30


def calibration_path(checkpoint: str | Path) -> Path:
    """Where a checkpoint's calibration is looked for by default: ``NAME.fusion.json``."""
    return Path(checkpoint).with_suffix(".fusion.json")


def fused_ece(records: Records, w: float) -> float:
    """ECE (15 bins) of the ``ds_discount`` fused top projected probability at t = T on the
    known-target episodes: ``selective_metrics``' ``ece``, as ``evar eval`` reports it.
    Every step of ``records`` is fused (records of a moving agent)."""
    belief, unc = fused_by_step(records, RULE, params={"w": w})
    known = records.labels != UNKNOWN_CLASS
    return selective_metrics(belief[known], unc[known], records.labels[known])["ece"]


def choose_discount(records: Records, grid: Sequence[float] = W_GRID
                    ) -> tuple[float, list[float]]:
    """The ``w`` of ``grid`` with the lowest :func:`fused_ece` (ties: the larger ``w``, the
    smaller change to ``ds``) and the ECE of every grid value."""
    eces = [fused_ece(records, w) for w in grid]
    best = min(range(len(grid)), key=lambda i: (eces[i], -grid[i]))
    return float(grid[best]), eces


def fusing_agent(name: str) -> Agent:
    """The agent ``name``, whose views are fused.

    Raises:
        UnknownNameError: for an unknown agent; ConfigError: for a passive agent (its one
            view is not fused, so there is no parameter to choose).
    """
    agent = make_agent(name)
    if agent.passive:
        raise ConfigError(f"{name} is passive: its single view is never fused, so it cannot "
                          "calibrate a fusion rule (use a moving agent, e.g. fixation)")
    return agent


def validation_records(episodes_path: Path, agent_name: str, checkpoint: Path, *,
                       limit: int | None = None, seed: int = 0, compile: str = "off",
                       progress: bool = True) -> Records:
    """Roll ``agent_name`` over validation episodes and recognise every view.

    Raises:
        ConfigError: for test episodes or a passive agent; DataFileError: for bad files.
    """
    agent = fusing_agent(agent_name)
    episodes = load_episodes(episodes_path)[:limit] if limit else load_episodes(episodes_path)
    if not episodes:
        raise DataFileError(f"{episodes_path}: holds no episodes")
    if any(e.split in TEST_SPLITS for e in episodes):
        raise ConfigError(f"{episodes_path}: holds test episodes; fusion parameters are "
                          "chosen on validation episodes only")
    model, meta = load_recognizer(checkpoint, num_classes=NUM_CLASSES)
    check_task_classes(checkpoint, meta)
    predictor = Predictor(model, compile=compile)
    height, width = meta["resolution"]
    ordered = sorted(episodes, key=lambda e: (e.apartment_seed, e.episode_id))
    parts = []
    with tqdm(total=len(ordered), desc="calibration rollouts", unit="ep",
              disable=not progress) as bar:
        for start in range(0, len(ordered), CHUNK):
            chunk = ordered[start:start + CHUNK]
            rollout = run_episodes(chunk, agent, height=height, width=width, seed=seed)
            parts.append(recognise(rollout, predictor))
            bar.update(len(chunk))
    return Records.concatenate(parts)


def calibrate(episodes_path: Path, agent_name: str, checkpoint: Path, *,
              limit: int | None = None, seed: int = 0, compile: str = "off",
              progress: bool = True) -> dict[str, Any]:
    """Choose ``ds_discount``'s ``w`` on validation rollouts; returns the calibration file's
    contents (see :func:`load_calibration`). The checkpoint must not change while it runs
    (its sha256 is taken before and checked after)."""
    sha256 = file_sha256(checkpoint)
    records = validation_records(episodes_path, agent_name, checkpoint, limit=limit,
                                 seed=seed, compile=compile, progress=progress)
    if file_sha256(checkpoint) != sha256:
        raise DataFileError(f"{checkpoint} changed during the calibration; calibrate a copy "
                            "that nothing rewrites")
    w, eces = choose_discount(records)
    return {"format": FORMAT, "rule": RULE, "params": {"w": w},
            "objective": "ECE (15 bins) of the fused top projected probability at t = 10",
            "grid": list(W_GRID), "ece_by_w": eces,
            "ece_ds": fused_ece(records, 1.0),
            "checkpoint": portable_path(checkpoint), "checkpoint_sha256": sha256,
            "episodes": portable_path(episodes_path),
            "episodes_sha256": file_sha256(episodes_path),
            "episodes_evaluated": len(records.labels), "agent": agent_name, "seed": seed}


def _read_calibration(path: Path) -> dict[str, Any]:
    """A calibration file's contents, its format checked."""
    try:
        data = json.loads(Path(path).read_text())
    except FileNotFoundError:
        raise DataFileError(f"{path}: fusion calibration file does not exist") from None
    except (OSError, ValueError) as error:
        raise DataFileError(f"{path}: not a fusion calibration file ({error})") from None
    params = data.get("params") if isinstance(data, dict) else None
    if (not isinstance(data, dict) or data.get("format") != FORMAT
            or data.get("rule") != RULE or not isinstance(params, dict)
            or not isinstance(params.get("w"), float) or not 0 < params["w"] <= 1):
        raise DataFileError(f"{path}: not a fusion calibration file ({FORMAT})")
    return data | {"path": str(path)}


def load_calibration(path: Path, checkpoint: Path) -> dict[str, Any]:
    """A calibration file for ``checkpoint``: its ``rule``, ``params``, provenance and
    ``path``.

    Raises:
        DataFileError: for a missing or malformed file, or one made for another checkpoint
            (or for this path before the checkpoint was rewritten).
    """
    data = _read_calibration(path)
    if data.get("checkpoint_sha256") != file_sha256(checkpoint):
        raise DataFileError(f"{path}: calibrated for another recognizer than {checkpoint} "
                            "(rerun evar fusion calibrate)")
    return data


def find_calibrations(checkpoints: Sequence[Path], files: Sequence[Path] = ()
                      ) -> list[dict[str, Any] | None]:
    """Each checkpoint's calibration: the one of ``files`` made for it, else the file next to
    it (:func:`calibration_path`) where there is one, else None.

    Raises:
        DataFileError: for a file made for none of the checkpoints, or a bad file.
    """
    shas = [file_sha256(c) for c in checkpoints]
    found: list[dict[str, Any] | None] = [None] * len(checkpoints)
    for path in files:
        data = _read_calibration(path)
        if data.get("checkpoint_sha256") not in shas:
            raise DataFileError(f"{path}: calibrated for none of the recognizer checkpoints")
        found[shas.index(data["checkpoint_sha256"])] = data
    for index, checkpoint in enumerate(checkpoints):
        sibling = calibration_path(checkpoint)
        if found[index] is None and sibling.is_file():
            found[index] = load_calibration(sibling, checkpoint)
    return found
