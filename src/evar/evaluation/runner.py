"""``evar eval``: every agent over every episode for every seed, in resumable chunks.

Inputs are validated before any rollout starts. Each (agent, seed, chunk) is saved under
``PARTS_DIR/`` as it finishes; a rerun skips finished chunks. The results JSON is written
atomically at the end, so an interrupted run never corrupts a finished file.
"""

from __future__ import annotations

import multiprocessing
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import torch
from tqdm import tqdm

from evar.agents.policies import AGENTS
from evar.errors import DataFileError, UnknownNameError
from evar.evaluation.metrics import summarize
from evar.evaluation.rollout import Records, rollout
from evar.evidence import FUSION_RULES
from evar.recognition.checkpoint import load_recognizer
from evar.world.categories import CATEGORIES, NUM_CLASSES
from evar.world.episodes import Episode, load_episodes

CHUNK = 30


def _chunks(episodes: Sequence[Episode]) -> list[list[Episode]]:
    ordered = sorted(episodes, key=lambda e: (e.split, e.apartment_seed, e.episode_id))
    return [ordered[i:i + CHUNK] for i in range(0, len(ordered), CHUNK)]


def _job(args: tuple[str, list[Episode], str, int, Path]) -> Path:
    checkpoint, episodes, agent, seed, path = args
    torch.set_num_threads(1)
    model, meta = load_recognizer(checkpoint)
    height, width = meta["resolution"]
    rollout(episodes, agent, seed, model, height, width).save(path)
    return path


def validate_inputs(episodes_path: Path, agents: Sequence[str], checkpoint: Path,
                    fusions: Sequence[str]) -> tuple[list[Episode], dict[str, Any]]:
    """Check names, files and the checkpoint; raises a one-line :class:`EvarError`."""
    for agent in agents:
        if agent not in AGENTS:
            raise UnknownNameError("agent", agent, list(AGENTS))
    for rule in fusions:
        if rule not in FUSION_RULES:
            raise UnknownNameError("fusion rule", rule, list(FUSION_RULES))
    episodes = load_episodes(episodes_path)
    model, meta = load_recognizer(checkpoint, num_classes=NUM_CLASSES)
    if meta["class_names"] != list(CATEGORIES):
        raise DataFileError(f"{checkpoint}: its classes do not match the episodes' 27 "
                            "categories")
    return episodes, {"head": model.config.head, "resolution": meta["resolution"]}


def evaluate(episodes_path: Path, agents: Sequence[str], checkpoint: Path, *,
             seeds: Sequence[int] = (0,), fusions: Sequence[str] = tuple(FUSION_RULES),
             limit: int | None = None, workers: int = 1, parts_dir: Path,
             progress: bool = True) -> list[dict[str, Any]]:
    """Roll out, then summarise one row per (recognizer, agent, fusion)."""
    episodes, info = validate_inputs(episodes_path, agents, checkpoint, fusions)
    episodes = episodes[:limit] if limit else episodes
    chunks = _chunks(episodes)
    parts_dir.mkdir(parents=True, exist_ok=True)
    jobs, paths = [], {}
    for agent in agents:
        for seed in seeds:
            for index, chunk in enumerate(chunks):
                path = parts_dir / f"{agent}-s{seed}-c{index:04d}.npz"
                paths[(agent, seed, index)] = path
                if not path.exists():
                    jobs.append((str(checkpoint), chunk, agent, seed, path))
    bar = tqdm(total=len(paths), initial=len(paths) - len(jobs), desc="eval chunks",
               unit="chunk", disable=not progress)
    if workers > 1 and jobs:
        with multiprocessing.get_context("spawn").Pool(workers) as pool:
            for _ in pool.imap_unordered(_job, jobs):
                bar.update(1)
    else:
        for job in jobs:
            _job(job)
            bar.update(1)
    bar.close()
    rows = []
    for agent in agents:
        runs = [Records.concatenate([Records.load(paths[(agent, seed, i)])
                                     for i in range(len(chunks))]) for seed in seeds]
        rules = ["ds"] if agent == "single-view" else list(fusions)
        for rule in rules:
            row = summarize(runs, agent=agent, recognizer=info["head"], fusion=rule)
            rows.append(row | {"episodes_file": str(episodes_path),
                               "checkpoint": str(checkpoint), "seed_values": list(seeds),
                               "episode_ids": [e.episode_id for c in chunks for e in c]})
    return rows
