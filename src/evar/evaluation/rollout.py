"""Per-step records of an evaluation: the recognizer's opinion on each view of a rollout.

An agent's episodes are rolled out once by the episode loop
(:func:`evar.agents.loop.run_episodes`) and the views are then recognised in batches by as
many recognizers as are evaluated (:func:`recognise`): one rollout serves them all. Records
are plain arrays, saved per chunk of episodes (``.npz``), so an interrupted evaluation
resumes, every metric is computed from files, and a filmstrip finds an episode's opinions by
its id.
"""

from __future__ import annotations

import json
import zipfile
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from evar.agents.loop import Rollout
from evar.data import recorded_file
from evar.errors import DataFileError
from evar.fileio import atomic_write_npz
from evar.recognition.inference import Predictor
from evar.task import EPISODE_STEPS

RECORDS_VERSION = 2
"""Bumped when the fields of saved records change (2: ``episode_ids`` added)."""

RECORD_FIELDS = ("episode_ids", "belief", "uncertainty", "visible", "pixels", "distance",
                 "actions", "labels", "difficulty")


@dataclass(kw_only=True)
class Records:
    """Per-episode, per-step records of one (agent, seed, recognizer).

    Attributes:
        episode_ids: str[E].
        belief: float32[E, T, K], uncertainty: float32[E, T], the recognizer's opinion on
            each step's view (a passive agent's first view stands for every step).
        visible: bool[E, T]; pixels: int32[E, T] (target pixels at the agent's resolution);
        distance: float32[E, T] (m); actions: int8[E, T - 1]; labels, difficulty: int64[E]
            (label ``evar.task.UNKNOWN_CLASS``, -1, for a target of an open-set category).
    """

    episode_ids: np.ndarray
    belief: np.ndarray
    uncertainty: np.ndarray
    visible: np.ndarray
    pixels: np.ndarray
    distance: np.ndarray
    actions: np.ndarray
    labels: np.ndarray
    difficulty: np.ndarray

    def save(self, path: Path) -> None:
        """Write as ``.npz``, atomically."""
        atomic_write_npz(path, {name: getattr(self, name) for name in RECORD_FIELDS})

    @classmethod
    def load(cls, path: Path) -> Records:
        """Read records written by :meth:`save`; a file that is not one, or whose opinions
        are not finite, is named."""
        try:
            with np.load(path) as data:
                records = cls(**{name: data[name] for name in RECORD_FIELDS})
        except (OSError, EOFError, ValueError, KeyError, zipfile.BadZipFile) as error:
            raise DataFileError(f"{path}: not a records file of this version ({error})"
                                ) from None
        if not (np.isfinite(records.belief).all() and np.isfinite(records.uncertainty).all()):
            raise DataFileError(f"{path}: holds NaN or infinite opinions (NaN evidence from "
                                "the recognizer?)")
        return records

    @classmethod
    def concatenate(cls, parts: Sequence[Records]) -> Records:
        """Records of several chunks, in order (at least one)."""
        if not parts:
            raise DataFileError("no records to join: the evaluation names no records files")
        return cls(**{name: np.concatenate([getattr(p, name) for p in parts])
                      for name in RECORD_FIELDS})

    def episode(self, episode_id: str) -> int:
        """The row of ``episode_id``; raises :class:`DataFileError` if it is not recorded."""
        rows = np.flatnonzero(self.episode_ids == episode_id)
        if rows.size == 0:
            raise DataFileError(f"episode {episode_id!r} is not in these records")
        return int(rows[0])


def row_records(row: Mapping[str, Any]) -> Records:
    """The records behind one row of ``evar eval --json``: its first seed's rollout, chunk
    by chunk (``records_files``); a missing or bad file raises :class:`DataFileError`."""
    return Records.concatenate([Records.load(recorded_file(p)) for p in row["records_files"]])


def evaluation_records(evaluation: Path, *, recognizer: str, agent: str | None = None
                       ) -> tuple[str, Records]:
    """(agent, records) of ``agent`` (default: the only agent) with ``recognizer`` in the
    ``evar eval --json`` file ``evaluation``.

    Raises:
        DataFileError: for an unreadable file, no such agent or several agents to choose
            from, or missing records.
    """
    try:
        rows = json.loads(Path(evaluation).read_text())
        rows = [r for r in rows if r["recognizer"] == recognizer
                and agent in (None, r["agent"])]
    except (OSError, ValueError, TypeError, KeyError) as error:
        raise DataFileError(f"{evaluation}: not an evar eval JSON file ({error})") from None
    agents = sorted({r["agent"] for r in rows})
    if len(agents) != 1:
        raise DataFileError(f"{evaluation}: expected one agent's rows for {recognizer}, "
                            f"found {agents or 'none'} (name the agent)")
    return agents[0], row_records(rows[0])


def recognise(rollout: Rollout, predictor: Predictor) -> Records:
    """The recognizer's opinion on every recorded view (a single view stands for all T)."""
    count, steps, height, width = rollout.images.shape[:4]
    out = predictor(rollout.images.reshape(-1, height, width, 3), rollout.boxes.reshape(-1, 4))
    belief = out["belief"].reshape(count, steps, -1)
    uncertainty = out["uncertainty"].reshape(count, steps)
    if steps == 1:
        belief = np.repeat(belief, EPISODE_STEPS, axis=1)
        uncertainty = np.repeat(uncertainty, EPISODE_STEPS, axis=1)
    return Records(episode_ids=np.array(rollout.episode_ids, dtype=str),
                   belief=belief.astype(np.float32), uncertainty=uncertainty.astype(np.float32),
                   visible=rollout.visible, pixels=rollout.pixels, distance=rollout.distance,
                   actions=rollout.actions, labels=rollout.labels,
                   difficulty=rollout.difficulty)
