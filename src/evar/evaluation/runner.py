"""``evar eval``: every agent over every episode for every seed, in resumable chunks.

Inputs are validated before any rollout starts. Each (agent, seed, chunk) is rolled out once
and recognised by every checkpoint given (heuristic agents do not look at the recognizer);
the records are saved under ``PARTS_DIR/`` as each chunk finishes, and a rerun skips
finished chunks (``PARTS_DIR/manifest.json`` ties the parts to the episodes file, how many
of its episodes and the checkpoints' sha256: a changed input is refused, never reused). An
agent whose actions do not depend on the seed (single-view, fixation) is rolled out once,
under the first seed, and that rollout stands for every seed (its standard error is then 0).
The results JSON is written atomically at the end, so an interrupted run never corrupts a
finished file.
"""

from __future__ import annotations

import json
import multiprocessing
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import torch
from tqdm import tqdm

from evar.agents.policies import AGENTS, make_agent
from evar.errors import ConfigError, DataFileError, UnknownNameError
from evar.evaluation.metrics import summarize
from evar.evaluation.rollout import Records, observe, recognise
from evar.evidence import FUSION_RULES
from evar.fileio import atomic_write_json, file_sha256
from evar.recognition.checkpoint import load_recognizer
from evar.recognition.inference import Predictor
from evar.world.categories import CATEGORIES, NUM_CLASSES
from evar.world.episodes import Episode, load_episodes

CHUNK = 30
MANIFEST = "manifest.json"

_PREDICTORS: dict[tuple[str, int, str], Predictor] = {}


def _chunks(episodes: Sequence[Episode]) -> list[list[Episode]]:
    ordered = sorted(episodes, key=lambda e: (e.split, e.apartment_seed, e.episode_id))
    return [ordered[i:i + CHUNK] for i in range(0, len(ordered), CHUNK)]


def _predictor(checkpoint: str, compile: str) -> Predictor:
    """This process's predictor for ``checkpoint``: loaded (and compiled) once, not per chunk
    (a rewritten file is loaded again)."""
    key = (checkpoint, Path(checkpoint).stat().st_mtime_ns, compile)
    if key not in _PREDICTORS:
        _PREDICTORS[key] = Predictor(load_recognizer(checkpoint)[0], compile=compile)
    return _PREDICTORS[key]


_Job = tuple[list[str], str, tuple[int, int], list[Episode], str, int, list[Path]]


def _job(args: _Job) -> list[Path]:
    checkpoints, compile, (height, width), episodes, agent, seed, paths = args
    torch.set_num_threads(1)
    views = observe(episodes, agent, seed, height, width)
    for checkpoint, path in zip(checkpoints, paths, strict=True):
        recognise(views, _predictor(checkpoint, compile)).save(path)
    return paths


def validate_inputs(episodes_path: Path, agents: Sequence[str], checkpoints: Sequence[Path],
                    fusions: Sequence[str]) -> tuple[list[Episode], list[str], tuple[int, int]]:
    """Check names, files and checkpoints; returns the episodes, each checkpoint's head and
    their common resolution. Raises a one-line :class:`EvarError`."""
    for agent in agents:
        if agent not in AGENTS:
            raise UnknownNameError("agent", agent, list(AGENTS))
    for rule in fusions:
        if rule not in FUSION_RULES:
            raise UnknownNameError("fusion rule", rule, list(FUSION_RULES))
    if not agents or not checkpoints:
        raise ConfigError("give at least one agent and one recognizer checkpoint")
    episodes = load_episodes(episodes_path)
    heads, resolutions = [], set()
    for checkpoint in checkpoints:
        model, meta = load_recognizer(checkpoint, num_classes=NUM_CLASSES)
        if meta["class_names"] != list(CATEGORIES):
            raise DataFileError(f"{checkpoint}: its classes do not match the episodes' 27 "
                                "categories")
        heads.append(model.config.head)
        resolutions.add(tuple(meta["resolution"]))
    if len(resolutions) > 1:
        raise ConfigError(f"the checkpoints were trained at different resolutions "
                          f"{sorted(resolutions)}; evaluate them in separate runs")
    height, width = resolutions.pop()
    return episodes, heads, (height, width)


def _claim_parts_dir(parts_dir: Path, episodes_path: Path, count: int,
                     checkpoints: Sequence[Path], *, discard_stale: bool) -> None:
    """Tie ``parts_dir`` to this evaluation (the episodes file and how many of its episodes,
    which fix the chunks, and the checkpoints' contents): a checkpoint rewritten at the same
    path must not be credited with its predecessor's records. Another evaluation's parts are
    refused, or deleted when ``discard_stale``."""
    manifest = parts_dir / MANIFEST
    wanted = {"episodes": {"path": str(Path(episodes_path).resolve()),
                           "sha256": file_sha256(episodes_path)},
              "episodes_evaluated": count,
              "checkpoints": [{"path": str(Path(c).resolve()), "sha256": file_sha256(c)}
                              for c in checkpoints]}
    if manifest.exists():
        try:
            held = json.loads(manifest.read_text())
        except (OSError, ValueError):
            held = None
        if held == wanted:
            return
        if not discard_stale:
            raise ConfigError(f"{parts_dir} holds the parts of another evaluation (other "
                              "episodes or checkpoint contents); delete it or write "
                              "the results elsewhere")
    stale = sorted(parts_dir.glob("*.npz")) if parts_dir.is_dir() else []
    if stale and not discard_stale:
        raise ConfigError(f"{parts_dir} holds parts without a {MANIFEST}; delete it or "
                          "write the results elsewhere")
    for part in stale:
        part.unlink()
    if stale:
        print(f"{parts_dir}: discarded {len(stale)} parts of another evaluation",
              file=sys.stderr)
    parts_dir.mkdir(parents=True, exist_ok=True)
    atomic_write_json(manifest, wanted)


def evaluate(episodes_path: Path, agents: Sequence[str], checkpoints: Path | Sequence[Path],
             *, seeds: Sequence[int] = (0,), fusions: Sequence[str] = tuple(FUSION_RULES),
             limit: int | None = None, workers: int = 1, parts_dir: Path,
             compile: str = "off", discard_stale: bool = False,
             progress: bool = True) -> list[dict[str, Any]]:
    """Roll out, then summarise one row per (recognizer, agent, fusion).

    ``checkpoints``: one or several recognizers, all recognising the same rollouts.
    ``compile`` (``auto``/``on``/``off``) is :class:`Predictor`'s: compiled inference is
    ~3x faster and agrees with eager to bf16 rounding. ``parts_dir`` holding another
    evaluation's parts is refused, or emptied first when ``discard_stale``.
    """
    checkpoints = [checkpoints] if isinstance(checkpoints, (str, Path)) else list(checkpoints)
    if not seeds or len(set(seeds)) != len(seeds):
        raise ConfigError(f"seeds must be distinct and at least one, got {list(seeds)}")
    episodes, heads, resolution = validate_inputs(episodes_path, agents, checkpoints, fusions)
    episodes = episodes[:limit] if limit else episodes
    chunks = _chunks(episodes)
    _claim_parts_dir(parts_dir, episodes_path, len(episodes), checkpoints,
                     discard_stale=discard_stale)
    names = [str(c) for c in checkpoints]
    jobs: list[_Job] = []
    paths: dict[tuple[str, int, int], list[Path]] = {}
    stochastic = {agent: make_agent(agent).stochastic for agent in agents}
    for agent in agents:
        for seed in seeds:
            rollout_seed = seed if stochastic[agent] else seeds[0]
            for index, chunk in enumerate(chunks):
                chunk_paths = [parts_dir / f"{agent}-s{rollout_seed}-c{index:04d}-r{k}.npz"
                               for k in range(len(checkpoints))]
                paths[(agent, seed, index)] = chunk_paths
                if rollout_seed == seed and not all(p.exists() for p in chunk_paths):
                    jobs.append((names, compile, resolution, chunk, agent, seed, chunk_paths))
    sizes = {tuple(p): len(chunks[index]) for (_, _, index), p in paths.items()}
    todo = sum(len(job[3]) for job in jobs)
    bar = tqdm(total=sum(sizes.values()), initial=sum(sizes.values()) - todo,
               desc="eval rollouts", unit="ep", disable=not progress)
    if workers > 1 and jobs:
        with multiprocessing.get_context("spawn").Pool(workers) as pool:
            for done in pool.imap_unordered(_job, jobs):
                bar.update(sizes[tuple(done)])
    else:
        for job in jobs:
            bar.update(sizes[tuple(_job(job))])
    bar.close()
    rows = []
    for k, (checkpoint, head) in enumerate(zip(checkpoints, heads, strict=True)):
        for agent in agents:
            runs = [Records.concatenate([Records.load(paths[(agent, seed, i)][k])
                                         for i in range(len(chunks))]) for seed in seeds]
            rules = ["ds"] if agent == "single-view" else list(fusions)
            for rule in rules:
                row = summarize(runs, agent=agent, recognizer=head, fusion=rule)
                rows.append(row | {"episodes_file": str(episodes_path),
                                   "checkpoint": str(checkpoint), "seed_values": list(seeds),
                                   "seeds_share_rollout": not stochastic[agent],
                                   "episode_ids": [e.episode_id for c in chunks for e in c]})
    return rows
