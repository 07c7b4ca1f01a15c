"""Fusion parameters chosen on validation rollouts (``evar fusion calibrate``), and the file
that carries them to ``evar eval``.

Two rules take parameters (:data:`CALIBRATED_RULES`): ``ds_discount`` scales each view's
evidence by ``w`` before ``ds``; ``ds_calibrated`` maps ds's fused evidence ``E`` to
``c E**gamma`` (:func:`~evar.evidence.fusion.evidence_map`). Each rule's parameters are the
grid point whose fused top projected probability (``b + u / K``) at t = T has the lowest ECE
on an agent's rollouts of validation episodes (known targets only); one rollout serves both
rules. Test episodes (``test``, ``test-open``) are refused, and so are passive agents (one
view: nothing to fuse). The result is a small JSON file tied to the recognizer checkpoint by
its sha256, by default next to it (``CHECKPOINT.fusion.json``).
"""

from __future__ import annotations

import itertools
import json
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import torch
from tqdm import tqdm

from evar.agents.base import Agent, make_agent
from evar.agents.loop import run_episodes
from evar.data import portable_path
from evar.errors import ConfigError, DataFileError
from evar.evaluation.metrics import (
    expected_calibration_error,
    fused_by_step,
    projected_probability,
)
from evar.evaluation.rollout import Records, recognise
from evar.evidence import answers, bind_fusion, fold_steps, fusion_rule
from evar.fileio import file_sha256
from evar.recognition.checkpoint import check_task_classes, load_recognizer
from evar.recognition.inference import Predictor
from evar.task import NUM_CLASSES, TEST_SPLITS, UNKNOWN_CLASS
from evar.world.episodes.records import load_episodes

FORMAT = "evar-fusion-calibration-2"
FORMAT_V1 = "evar-fusion-calibration-1"
"""The first format: ``ds_discount`` alone (``rule`` and ``params``); still read."""
OBJECTIVE = "ECE (15 bins) of the fused top projected probability at t = 10"
GRIDS: dict[str, dict[str, tuple[float, ...]]] = {
    "ds_discount": {"w": tuple(float(f"{10 ** ((i - 30) / 10):.3g}") for i in range(31))},
    "ds_calibrated": {"gamma": (0.02, 0.03, 0.05, 0.07, 0.1, 0.15, 0.2, 0.3, 0.5, 0.7, 1.0),
                      "log_c": tuple(round(x, 2) for x in np.arange(-12.0, 12.01, 0.25))},
}
"""The parameter values tried per rule (every combination). ``w``: 31 log-spaced values from
0.001 to 1 (ten per decade), since a recognizer trained without the KL term gives evidence
hundreds of times larger than one trained with it, and the best factor scales with it.
``gamma`` and ``ln c``: ds's fused evidence spans some twenty orders of magnitude over ten
views, hence powers down to 0.02 and ``ln c`` from -12 to 12 in steps of 0.25."""
CALIBRATED_RULES: tuple[str, ...] = tuple(GRIDS)
"""The fusion rules whose parameters a calibration file holds."""
CHUNK = 30


def calibration_path(checkpoint: str | Path) -> Path:
    """Where a checkpoint's calibration is looked for by default: ``NAME.fusion.json``."""
    return Path(checkpoint).with_suffix(".fusion.json")


def top_ece(belief: np.ndarray, uncertainty: np.ndarray, labels: np.ndarray) -> float:
    """ECE (15 bins) of the top projected probability of opinions belief [E, K] and
    uncertainty [E] for known labels [E]: ``selective_metrics``' ``ece`` at one step."""
    confidence = projected_probability(belief, uncertainty).max(-1)
    return expected_calibration_error(confidence, answers(belief) == labels)


def fused_ece(records: Records, rule: str = "ds_discount",
              params: Mapping[str, float] | None = None) -> float:
    """ECE of ``rule``'s fused top projected probability at t = T on the known-target
    episodes, as ``evar eval`` reports it (``selective.ece``). Every step of ``records`` is
    fused (records of a moving agent)."""
    belief, unc = fused_by_step(records, rule, params=params)
    known = records.labels != UNKNOWN_CLASS
    return top_ece(belief[known, -1], unc[known, -1], records.labels[known])


def grid_eces(records: Records, rule: str) -> list[float]:
    """The ECE of every combination of ``rule``'s grid (in ``itertools.product`` order). A
    rule whose fold takes no parameter (``ds_calibrated``: ds, then a map) is folded once."""
    grid = GRIDS[rule]
    combos = [dict(zip(grid, values, strict=True)) for values in itertools.product(*grid.values())]
    if fusion_rule(rule).fold_params:
        return [fused_ece(records, rule, params) for params in combos]
    known = records.labels != UNKNOWN_CLASS
    belief, unc = (torch.from_numpy(np.moveaxis(a[known], 1, 0).astype(np.float64))
                   for a in (records.belief, records.uncertainty))
    state = fold_steps(belief, unc, fusion_rule(rule))
    eces = []
    for params in combos:
        fused = bind_fusion(rule, params).read(state)
        eces.append(top_ece(fused.belief.numpy(), fused.uncertainty.numpy(),
                            records.labels[known]))
    return eces


def choose_params(records: Records, rule: str) -> tuple[dict[str, float], list[float]]:
    """The parameters of ``rule``'s grid with the lowest fused ECE and the ECE of every grid
    point. Ties go to the smallest change to ``ds``: the grid point closest to the rule's
    defaults (``w = 1``; ``gamma = 1, ln c = 0``), measured in grid steps."""
    grid = GRIDS[rule]
    defaults = fusion_rule(rule).defaults
    eces = grid_eces(records, rule)
    combos = list(itertools.product(*(range(len(values)) for values in grid.values())))
    home = [min(range(len(values)), key=lambda i: abs(values[i] - defaults[name]))
            for name, values in grid.items()]
    best = min(range(len(combos)), key=lambda i: (
        eces[i], sum(abs(a - b) for a, b in zip(combos[i], home, strict=True))))
    return ({name: float(values[index]) for (name, values), index
             in zip(grid.items(), combos[best], strict=True)}, eces)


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
    """Choose the parameters of every rule of :data:`CALIBRATED_RULES` on one set of
    validation rollouts; returns the calibration file's contents (see
    :func:`load_calibration`). The checkpoint must not change while it runs (its sha256 is
    taken before and checked after)."""
    sha256 = file_sha256(checkpoint)
    records = validation_records(episodes_path, agent_name, checkpoint, limit=limit,
                                 seed=seed, compile=compile, progress=progress)
    if file_sha256(checkpoint) != sha256:
        raise DataFileError(f"{checkpoint} changed during the calibration; calibrate a copy "
                            "that nothing rewrites")
    rules = {}
    for rule in CALIBRATED_RULES:
        params, eces = choose_params(records, rule)
        rules[rule] = {"params": params, "grid": {k: list(v) for k, v in GRIDS[rule].items()},
                       "ece": min(eces), "ece_by_grid": eces}
    return {"format": FORMAT, "rules": rules, "objective": OBJECTIVE,
            "ece_ds": fused_ece(records, "ds"),
            "checkpoint": portable_path(checkpoint), "checkpoint_sha256": sha256,
            "episodes": portable_path(episodes_path),
            "episodes_sha256": file_sha256(episodes_path),
            "episodes_evaluated": len(records.labels), "agent": agent_name, "seed": seed}


def _valid_params(rule: str, params: Any) -> bool:
    """Whether ``params`` are a full set of numbers for ``rule`` within its domain."""
    if not isinstance(params, dict) or set(params) != set(GRIDS[rule]):
        return False
    if not all(isinstance(v, float) for v in params.values()):
        return False
    try:
        bind_fusion(rule, params)
    except ValueError:
        return False
    return True


def read_calibration(path: Path) -> dict[str, Any]:
    """A calibration file's contents, its format checked; a first-format file (ds_discount
    only) is read as the current one."""
    try:
        data = json.loads(Path(path).read_text())
    except FileNotFoundError:
        raise DataFileError(f"{path}: fusion calibration file does not exist") from None
    except (OSError, ValueError) as error:
        raise DataFileError(f"{path}: not a fusion calibration file ({error})") from None
    if isinstance(data, dict) and data.get("format") == FORMAT_V1 \
            and data.get("rule") == "ds_discount":
        data = data | {"format": FORMAT, "rules": {"ds_discount": {"params": data.get("params")}}}
    rules = data.get("rules") if isinstance(data, dict) else None
    if (not isinstance(rules, dict) or data.get("format") != FORMAT or not rules
            or not all(rule in GRIDS and isinstance(entry, dict)
                       and _valid_params(rule, entry.get("params"))
                       for rule, entry in rules.items())):
        raise DataFileError(f"{path}: not a fusion calibration file ({FORMAT})")
    return data | {"path": str(path)}


def load_calibration(path: Path, checkpoint: Path) -> dict[str, Any]:
    """A calibration file for ``checkpoint``: its ``rules`` (each with its ``params``),
    provenance and ``path``.

    Raises:
        DataFileError: for a missing or malformed file, or one made for another checkpoint
            (or for this path before the checkpoint was rewritten).
    """
    data = read_calibration(path)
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
        data = read_calibration(path)
        if data.get("checkpoint_sha256") not in shas:
            raise DataFileError(f"{path}: calibrated for none of the recognizer checkpoints")
        found[shas.index(data["checkpoint_sha256"])] = data
    for index, checkpoint in enumerate(checkpoints):
        sibling = calibration_path(checkpoint)
        if found[index] is None and sibling.is_file():
            found[index] = load_calibration(sibling, checkpoint)
    return found
