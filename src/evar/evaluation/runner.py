"""``evar eval``: every agent over every episode for every seed, in resumable chunks.

Inputs are validated before any rollout starts. Each (agent, seed, chunk) is saved under
``PARTS_DIR/`` as it finishes; a rerun skips finished chunks. An agent whose actions do not
depend on the seed (single-view, fixation) is rolled out once, under the first seed, and
that rollout stands for every seed (its standard error is then 0). The results JSON is
written atomically at the end, so an interrupted run never corrupts a finished file.
"""

from __future__ import annotations

import multiprocessing
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import torch
from tqdm import tqdm

from evar.agents.policies import AGENTS, make_agent
from evar.errors import ConfigError, DataFileError, UnknownNameError
from evar.evaluation.metrics import summarize
from evar.evaluation.rollout import Records, rollout
from evar.evidence import FUSION_RULES
from evar.recognition.checkpoint import load_recognizer
from evar.recognition.inference import Predictor
from evar.world.categories import CATEGORIES, NUM_CLASSES
from evar.world.episodes import Episode, load_episodes

CHUNK = 30


def _chunks(episodes: Sequence[Episode]) -> list[list[Episode]]:
    ordered = sorted(episodes, key=lambda e: (e.split, e.apartment_seed, e.episode_id))
    return [ordered[i:i + CHUNK] for i in range(0, len(ordered), CHUNK)]


_PREDICTORS: dict[tuple[str, int, str], tuple[Predictor, tuple[int, int]]] = {}


def _predictor(checkpoint: str, compile: str) -> tuple[Predictor, tuple[int, int]]:
    """This process's predictor for ``checkpoint``: loaded (and compiled) once, not per chunk
    (a rewritten file is loaded again)."""
    key = (checkpoint, Path(checkpoint).stat().st_mtime_ns, compile)
    if key not in _PREDICTORS:
        model, meta = load_recognizer(checkpoint)
        _PREDICTORS[key] = Predictor(model, compile=compile), tuple(meta["resolution"])
    return _PREDICTORS[key]


def _job(args: tuple[str, str, list[Episode], str, int, Path]) -> Path:
    checkpoint, compile, episodes, agent, seed, path = args
    torch.set_num_threads(1)
    predictor, (height, width) = _predictor(checkpoint, compile)
    rollout(episodes, agent, seed, predictor, height, width).save(path)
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
             compile: str = "off", progress: bool = True) -> list[dict[str, Any]]:
    """Roll out, then summarise one row per (recognizer, agent, fusion).

    ``compile`` (``auto``/``on``/``off``) is :class:`Predictor`'s: compiled inference is
    ~3x faster and agrees with eager to bf16 rounding.
    """
    if not seeds or len(set(seeds)) != len(seeds):
        raise ConfigError(f"seeds must be distinct and at least one, got {list(seeds)}")
    episodes, info = validate_inputs(episodes_path, agents, checkpoint, fusions)
    episodes = episodes[:limit] if limit else episodes
    chunks = _chunks(episodes)
    parts_dir.mkdir(parents=True, exist_ok=True)
    jobs, paths = [], {}
    for agent in agents:
        stochastic = make_agent(agent).stochastic
        for seed in seeds:
            rollout_seed = seed if stochastic else seeds[0]
            for index, chunk in enumerate(chunks):
                path = parts_dir / f"{agent}-s{rollout_seed}-c{index:04d}.npz"
                paths[(agent, seed, index)] = path
                if rollout_seed == seed and not path.exists():
                    jobs.append((str(checkpoint), compile, chunk, agent, seed, path))
    total = len(set(paths.values()))
    bar = tqdm(total=total, initial=total - len(jobs), desc="eval chunks",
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
                               "seeds_share_rollout": not make_agent(agent).stochastic,
                               "episode_ids": [e.episode_id for c in chunks for e in c]})
    return rows
