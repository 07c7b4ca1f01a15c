"""``evar eval``: every agent over every episode for every seed, in resumable chunks.

Inputs are validated before any rollout starts. Each (agent, seed, chunk) is rolled out once
and recognised by every checkpoint given (heuristic agents do not look at the recognizer);
the records are saved under ``PARTS_DIR/`` as each chunk finishes, and a rerun skips
finished chunks (``PARTS_DIR/manifest.json`` ties the parts to the episodes file, how many
of its episodes, the checkpoints' sha256 and the recognizer's precision: a changed input is
refused, never reused; a checkpoint rewritten while it is evaluated stops the evaluation). An
agent whose actions do not depend on the seed (single-view, fixation) is rolled out once,
under the first seed, and that rollout stands for every seed (its standard error is then 0).
The results JSON is written atomically at the end, so an interrupted run never corrupts a
finished file.
"""

from __future__ import annotations

import json
import sys
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import torch
from tqdm import tqdm

from evar.agents.base import Agent, make_agent
from evar.agents.loop import run_episodes
from evar.data import portable_path
from evar.errors import ConfigError, DataFileError
from evar.evaluation.calibration import find_calibrations
from evar.evaluation.metrics import summarize
from evar.evaluation.rollout import RECORDS_VERSION, Records, recognise
from evar.evidence import DEFAULT_FUSIONS, fusion_rule
from evar.fileio import atomic_write_json, exclusive_lock, file_sha256
from evar.recognition.checkpoint import check_task_classes, load_recognizer
from evar.recognition.inference import Predictor
from evar.recognition.precision import default_bf16
from evar.task import NUM_CLASSES
from evar.workers import unordered
from evar.world.episodes.records import Episode, load_episodes

CHUNK = 30
MANIFEST = "manifest.json"
LOCK = ".lock"

_PREDICTORS: dict[tuple[str, str, str], Predictor] = {}


def _chunks(episodes: Sequence[Episode]) -> list[list[Episode]]:
    ordered = sorted(episodes, key=lambda e: (e.split, e.apartment_seed, e.episode_id))
    return [ordered[i:i + CHUNK] for i in range(0, len(ordered), CHUNK)]


def _unchanged(path: str, sha256: str) -> None:
    """Refuse a file whose contents are no longer those the parts were claimed for (e.g. a
    training run's checkpoint rewritten while it is evaluated), so that no row mixes the
    records of two versions of it."""
    if file_sha256(path) != sha256:
        raise DataFileError(f"{path} changed during the evaluation; evaluate a copy that "
                            "nothing rewrites")


def _predictor(checkpoint: str, sha256: str, compile: str) -> Predictor:
    """This process's predictor for ``checkpoint`` with contents ``sha256``: loaded (and
    compiled) once, not per chunk; checked against ``sha256`` before and after loading."""
    key = (checkpoint, sha256, compile)
    if key not in _PREDICTORS:
        _unchanged(checkpoint, sha256)
        predictor = Predictor(load_recognizer(checkpoint)[0], compile=compile)
        _unchanged(checkpoint, sha256)
        _PREDICTORS[key] = predictor
    return _PREDICTORS[key]


_Job = tuple[list[tuple[str, str]], str, tuple[int, int], list[Episode], str,
             tuple[str, str] | None, int, list[Path]]
"""(checkpoints and their sha256, compile, resolution, episodes, agent, its policy checkpoint
and sha256, seed, the parts to write)."""


def _single_thread() -> None:
    """A pool worker's initializer: one torch thread per worker process."""
    torch.set_num_threads(1)


def _job(args: _Job) -> list[Path]:
    checkpoints, compile, (height, width), episodes, name, policy, seed, paths = args
    agent = make_agent(name, checkpoint=None if policy is None else policy[0])
    if policy is not None:
        _unchanged(*policy)
    rollout = run_episodes(episodes, agent, height=height, width=width, seed=seed)
    for (checkpoint, sha256), path in zip(checkpoints, paths, strict=True):
        recognise(rollout, _predictor(checkpoint, sha256, compile)).save(path)
    return paths


def fusion_rules_for(agent: Agent, fusions: Sequence[str]) -> list[str]:
    """The late-fusion rules that apply to ``agent``'s records: only ``ds`` for a passive
    agent (one view: every rule agrees), ``none`` for an agent whose recognizer fuses
    features itself, else ``fusions``."""
    if agent.fuses_features:
        return ["none"]
    return ["ds"] if agent.passive else list(fusions)


def build_agents(agents: Sequence[str], policy_checkpoints: Mapping[str, Path]
                 ) -> dict[str, Agent]:
    """Each named agent, built once (a learned agent from its checkpoint) to check the names
    and checkpoints and to read its properties."""
    unused = sorted(set(policy_checkpoints) - set(agents))
    if unused:
        raise ConfigError(f"--policy-checkpoint names agents not evaluated: {', '.join(unused)}")
    return {name: make_agent(name, checkpoint=policy_checkpoints.get(name)) for name in agents}


def shipped_policies(built: Mapping[str, Agent], given: Mapping[str, Path]
                     ) -> dict[str, Path]:
    """The shipped checkpoint of each learned agent in ``built`` that was not ``given`` one
    (so that parts recorded with a shipped policy are not credited to its successor)."""
    found = {name: getattr(agent, "checkpoint", None) for name, agent in built.items()
             if name not in given}
    return {name: Path(path) for name, path in found.items() if path is not None}


def validate_inputs(episodes_path: Path, agents: Sequence[str], checkpoints: Sequence[Path],
                    fusions: Sequence[str], policy_checkpoints: Mapping[str, Path] | None = None
                    ) -> tuple[list[Episode], list[str], tuple[int, int], dict[str, Agent]]:
    """Check names, files and checkpoints; returns the episodes, each checkpoint's head,
    their common resolution and the built agents. Raises a one-line :class:`EvarError`."""
    built = build_agents(agents, policy_checkpoints or {})
    for rule in fusions:
        fusion_rule(rule)
    if not agents or not checkpoints:
        raise ConfigError("give at least one agent and one recognizer checkpoint")
    episodes = load_episodes(episodes_path)
    if not episodes:
        raise DataFileError(f"{episodes_path}: holds no episodes")
    heads: list[str] = []
    resolutions = set()
    for checkpoint in checkpoints:
        model, meta = load_recognizer(checkpoint, num_classes=NUM_CLASSES)
        check_task_classes(checkpoint, meta)
        heads.append(model.config.head)
        resolutions.add(tuple(meta["resolution"]))
    if len(resolutions) > 1:
        raise ConfigError(f"the checkpoints were trained at different resolutions "
                          f"{sorted(resolutions)}; evaluate them in separate runs")
    repeated = sorted({h for h in heads if heads.count(h) > 1})
    if repeated:  # rows are told apart by their recognizer's head (tables, report)
        raise ConfigError(f"two checkpoints with the {repeated[0]} head: one evaluation "
                          "compares one recognizer per head; evaluate them in separate runs")
    height, width = resolutions.pop()
    return episodes, heads, (height, width), built


def fusion_params_for(checkpoints: Sequence[Path], heads: Sequence[str],
                      fusions: Sequence[str], calibration_files: Sequence[Path] = (), *,
                      require: bool = False) -> list[dict[str, dict[str, Any]]]:
    """Per checkpoint, for each rule in ``fusions`` that takes parameters, its ``params`` and
    the ``calibration`` file they come from
    (:func:`~evar.evaluation.calibration.find_calibrations`). A rule left uncalibrated is
    left out for that checkpoint (its rows are missing), or refused when ``require``."""
    tuned = [rule for rule in fusions if fusion_rule(rule).defaults]
    calibrations = find_calibrations(checkpoints, calibration_files) if tuned else []
    params: list[dict[str, dict[str, Any]]] = []
    for k, (checkpoint, head) in enumerate(zip(checkpoints, heads, strict=True)):
        params.append({})
        for rule in tuned:
            calibration = calibrations[k]
            if calibration is not None and rule in calibration["rules"]:
                params[-1][rule] = {"params": dict(calibration["rules"][rule]["params"]),
                                    "calibration": portable_path(calibration["path"])}
                continue
            if require:
                raise ConfigError(f"{rule} needs parameters chosen on val rollouts for "
                                  f"{checkpoint} ({head}): run `evar fusion calibrate "
                                  f"--recognizer-checkpoint {checkpoint}` or pass "
                                  "--fusion-calibration")
    return params


def _identity(manifest: Any) -> dict[str, Any] | None:
    """What ties parts to an evaluation, by what it names: the manifest without its paths
    (None for an unreadable one)."""
    try:
        return {"episodes file": manifest["episodes"]["sha256"],
                "number of episodes (--limit)": manifest["episodes_evaluated"],
                "recognizer checkpoints": [c["sha256"] for c in manifest["checkpoints"]],
                "policy checkpoints": manifest["policies"],
                "records version": manifest["records_version"],
                "chunk size": manifest["chunk"], "recognizer precision": manifest["precision"]}
    except (KeyError, TypeError):
        return None


def _claim_parts_dir(parts_dir: Path, episodes_path: Path, count: int,
                     checkpoints: Sequence[Path], policies: Mapping[str, Path], *,
                     discard_stale: bool) -> dict[str, Any]:
    """Tie ``parts_dir`` to this evaluation (the episodes file and how many of its episodes,
    which with the chunk size fix the chunks, the checkpoints' contents and the recognizer's
    precision, which follows the CPU): a checkpoint rewritten at the same path must not be
    credited with its predecessor's records, nor a bf16 run's parts be mixed with an fp32
    run's. The files' contents decide, not where they lie (the paths are recorded for
    reading only), so a moved or fresh checkout resumes the same evaluation. Another
    evaluation's parts are refused, or deleted when ``discard_stale``. Returns the
    manifest."""
    manifest = parts_dir / MANIFEST
    precision = "bf16" if default_bf16() else "fp32"
    wanted = {"episodes": {"path": portable_path(episodes_path),
                           "sha256": file_sha256(episodes_path)},
              "episodes_evaluated": count,
              "checkpoints": [{"path": portable_path(c), "sha256": file_sha256(c)}
                              for c in checkpoints],
              "policies": {name: file_sha256(path) for name, path in sorted(policies.items())},
              "records_version": RECORDS_VERSION, "chunk": CHUNK, "precision": precision}
    if manifest.exists():
        try:
            held = json.loads(manifest.read_text())
        except (OSError, ValueError):
            held = None
        held_identity, wanted_identity = _identity(held), _identity(wanted)
        if held_identity == wanted_identity:
            return wanted
        if not discard_stale:
            assert wanted_identity is not None
            differ = (["manifest (unreadable, or from an older evar)"] if held_identity is None
                      else [k for k in wanted_identity if held_identity[k] != wanted_identity[k]])
            hint = ""
            if "recognizer precision" in differ:
                other = "off" if precision == "bf16" else "on"
                hint = f"; this run's precision is {precision}, EVAR_BF16={other} switches it"
            raise ConfigError(f"{parts_dir} holds the parts of another evaluation (other "
                              f"{', '.join(differ)}{hint}); pass --discard-stale-parts to "
                              "replace them, or write the results elsewhere")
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
    return wanted


def evaluate(episodes_path: Path, agents: Sequence[str], checkpoints: Path | Sequence[Path],
             *, seeds: Sequence[int] = (0,), fusions: Sequence[str] = DEFAULT_FUSIONS,
             limit: int | None = None, workers: int = 1, parts_dir: Path,
             policy_checkpoints: Mapping[str, Path] | None = None,
             compile: str = "off", discard_stale: bool = False,
             calibration_files: Sequence[Path] = (), require_calibration: bool = False,
             progress: bool = True) -> list[dict[str, Any]]:
    """Roll out, then summarise one row per (recognizer, agent, fusion).

    ``checkpoints``: one or several recognizers, all recognising the same rollouts.
    ``policy_checkpoints``: a learned agent's checkpoint instead of its shipped one.
    ``compile`` (``auto``/``on``/``off``) is :class:`Predictor`'s: compiled inference is
    ~1.6x faster (benchmarks/results/recognizer.json) and agrees with eager to bf16
    rounding. ``parts_dir`` holding another evaluation's parts is refused, or emptied first
    when ``discard_stale``. A rule with parameters (``ds_discount``, ``ds_calibrated``) takes
    them from each checkpoint's calibration (``calibration_files``, else the file next to the
    checkpoint); see :func:`fusion_params_for`.
    """
    checkpoints = [checkpoints] if isinstance(checkpoints, (str, Path)) else list(checkpoints)
    if not seeds or len(set(seeds)) != len(seeds):
        raise ConfigError(f"seeds must be distinct and at least one, got {list(seeds)}")
    policies = {name: Path(path) for name, path in (policy_checkpoints or {}).items()}
    episodes, heads, resolution, built = validate_inputs(episodes_path, agents, checkpoints,
                                                         fusions, policies)
    params = fusion_params_for(checkpoints, heads, fusions, calibration_files,
                               require=require_calibration)
    episodes = episodes[:limit] if limit else episodes
    parts_dir.mkdir(parents=True, exist_ok=True)
    with exclusive_lock(parts_dir / LOCK, what=f"{parts_dir} (another evar eval is writing it)"):
        acting = policies | shipped_policies(built, policies)
        claimed = _claim_parts_dir(parts_dir, episodes_path, len(episodes), checkpoints,
                                   acting, discard_stale=discard_stale)
        return _evaluate_claimed(episodes, episodes_path, built, heads, resolution,
                                 checkpoints, claimed, acting, seeds, fusions, params,
                                 workers, parts_dir, compile, progress)


def _chunk_records(paths: Sequence[Path], chunks: Sequence[Sequence[Episode]]) -> Records:
    """One rollout's records from its chunks' parts, checked to hold the chunks' episodes in
    order."""
    records = Records.concatenate([Records.load(path) for path in paths])
    expected = [episode.episode_id for chunk in chunks for episode in chunk]
    if records.episode_ids.tolist() != expected:
        raise DataFileError(f"the parts {paths[0].parent}/{paths[0].name.rsplit('-c', 1)[0]}"
                            "-c*.npz do not hold their chunks' episodes; delete them")
    return records


def _finished(paths: Sequence[Path]) -> bool:
    """Whether every part exists and reads; an unreadable part is named, then deleted so that
    it is computed again."""
    for path in paths:
        if not path.exists():
            return False
        try:
            Records.load(path)
        except DataFileError as error:
            print(f"evar: {error}; computing it again", file=sys.stderr)
            path.unlink()
            return False
    return True


def _evaluate_claimed(episodes: list[Episode], episodes_path: Path, built: dict[str, Agent],
                      heads: list[str], resolution: tuple[int, int],
                      checkpoints: Sequence[Path], claimed: Mapping[str, Any],
                      acting: Mapping[str, Path],
                      seeds: Sequence[int],
                      fusions: Sequence[str],
                      params: Sequence[Mapping[str, Mapping[str, Any]]], workers: int,
                      parts_dir: Path, compile: str, progress: bool) -> list[dict[str, Any]]:
    """The rollouts still missing from ``parts_dir``, then the rows. ``claimed``: the parts'
    manifest (:func:`_claim_parts_dir`: the contents the workers check); ``acting``: the
    checkpoint each learned agent acts from (given or shipped)."""
    agents = list(built)
    chunks = _chunks(episodes)
    names = [(str(c), held["sha256"])
             for c, held in zip(checkpoints, claimed["checkpoints"], strict=True)]
    jobs: list[_Job] = []
    paths: dict[tuple[str, int, int], list[Path]] = {}
    stochastic = {name: agent.stochastic for name, agent in built.items()}
    # every learned agent, given or shipped, acts from its path checked against the manifest
    policy = {name: (str(acting[name]), claimed["policies"][name])
              if name in acting else None for name in agents}
    recorded_policy = {name: portable_path(path) for name, path in acting.items()}
    for agent in agents:
        for seed in seeds:
            rollout_seed = seed if stochastic[agent] else seeds[0]
            for index, chunk in enumerate(chunks):
                chunk_paths = [parts_dir / f"{agent}-s{rollout_seed}-c{index:04d}-r{k}.npz"
                               for k in range(len(checkpoints))]
                paths[(agent, seed, index)] = chunk_paths
                if rollout_seed == seed and not _finished(chunk_paths):
                    jobs.append((names, compile, resolution, chunk, agent, policy[agent], seed,
                                 chunk_paths))
    sizes = {tuple(p): len(chunks[index]) for (_, _, index), p in paths.items()}
    todo = sum(len(job[3]) for job in jobs)
    bar = tqdm(total=sum(sizes.values()), initial=sum(sizes.values()) - todo,
               desc="eval rollouts", unit="ep", disable=not progress)
    # one chunk to do (a small evaluation, a resumed one near its end): no worker to start
    for done in unordered(_job, jobs, min(workers, len(jobs)), initializer=_single_thread):
        bar.update(sizes[tuple(done)])
    bar.close()
    rows = []
    for k, (checkpoint, head) in enumerate(zip(checkpoints, heads, strict=True)):
        for agent in agents:
            runs = [_chunk_records([paths[(agent, seed, i)][k] for i in range(len(chunks))],
                                   chunks) for seed in seeds]
            for rule in fusion_rules_for(built[agent], fusions):
                if fusion_rule(rule).defaults and rule not in params[k]:
                    continue  # uncalibrated for this checkpoint
                row = summarize(runs, agent=agent, recognizer=head, fusion=rule,
                                passive=built[agent].passive,
                                fusion_params=params[k].get(rule, {}).get("params"),
                                has_uncertainty=head != "softmax")
                rows.append(row | {"episodes_file": portable_path(episodes_path),
                                   "checkpoint": portable_path(checkpoint),
                                   "seed_values": list(seeds),
                                   "seeds_share_rollout": not stochastic[agent],
                                   "policy_checkpoint": recorded_policy.get(agent),
                                   "fusion_calibration": params[k].get(rule, {}).get(
                                       "calibration"),
                                   "records_files": [
                                       portable_path(paths[(agent, seeds[0], i)][k])
                                       for i in range(len(chunks))],
                                   "episode_ids": [e.episode_id for c in chunks for e in c]})
    return rows
