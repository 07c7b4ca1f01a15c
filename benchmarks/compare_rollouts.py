"""Check that the heuristic agents behave exactly as recorded in a reference file.

For each heuristic agent (seed 0) on the first N shipped test episodes, the episode loop's
actions, poses, query boxes, target masks and frames (as SHA-256 prefixes) must equal the
reference's, and both shipped recognizers' opinions on those views must agree to bf16
rounding (|diff| <= 2^-7 of the largest belief).

``benchmarks/results/rollouts-300-reference.npz`` was captured at commit 5d780f7, before the
batched agent contract, with the old per-episode API (``make_agent(name, agent_rng(name, 0,
episode_id))``, ``agent.reset(obs)``, ``agent.act(obs)`` on one environment) and eager
inference; it steps a passive agent on (its actions are not compared: neither the
old evaluator nor the loop makes them). ``--write PATH`` captures the same arrays with
today's code, e.g. to start a new reference after a deliberate change of the world.

Usage: python benchmarks/compare_rollouts.py [--episodes 300] [--write PATH]
"""

from __future__ import annotations

import argparse
import hashlib
import sys
from pathlib import Path

import numpy as np

from evar.agents import make_agent, run_episodes
from evar.data import recognizer_checkpoint, split_file
from evar.recognition import Predictor
from evar.recognition.checkpoint import load_recognizer
from evar.world.episodes.records import load_episodes

REFERENCE = Path(__file__).parent / "results" / "rollouts-300-reference.npz"
AGENTS = ("single-view", "random", "fixation")
BF16_RELATIVE = 2.0 ** -7


def _digests(arrays: np.ndarray) -> np.ndarray:
    return np.array([[hashlib.sha256(a.tobytes()).hexdigest()[:16] for a in row]
                     for row in arrays])


def capture(count: int) -> dict[str, np.ndarray]:
    """The reference's arrays for today's code."""
    episodes = load_episodes(split_file("test"))[:count]
    predictors = {head: Predictor(load_recognizer(recognizer_checkpoint(head))[0])
                  for head in ("evidential", "softmax")}
    out: dict[str, np.ndarray] = {}
    for name in AGENTS:
        rollout = run_episodes(episodes, make_agent(name), height=256, width=320, seed=0,
                               record_masks=True, progress=True)
        steps = rollout.views
        assert rollout.masks is not None
        out |= {f"{name}/actions": rollout.actions, f"{name}/poses": rollout.poses[:, :steps],
                f"{name}/boxes": rollout.boxes, f"{name}/masks": _digests(rollout.masks),
                f"{name}/rgbs": _digests(rollout.images)}
        for head, predictor in predictors.items():
            opinion = predictor(rollout.images.reshape(-1, 256, 320, 3),
                                rollout.boxes.reshape(-1, 4))
            out[f"{name}/{head}/belief"] = opinion["belief"].reshape(count, steps, -1)
            out[f"{name}/{head}/uncertainty"] = opinion["uncertainty"].reshape(count, steps)
    return out


def compare(current: dict[str, np.ndarray], reference: dict[str, np.ndarray]) -> list[str]:
    """One line per array that differs beyond its tolerance."""
    problems = []
    for key, expected in reference.items():
        got = current[key]
        if key.endswith("/actions") and current[key.replace("/actions", "/boxes")].shape[1] == 1:
            # a passive agent never acts (nor did the old evaluator step it: its records held
            # zeros); the reference stepped on to keep every array T long
            continue
        if "/belief" in key or "/uncertainty" in key:
            steps = min(got.shape[1], expected.shape[1])
            diff = np.abs(got[:, :steps] - expected[:, :steps]).max()
            if diff > BF16_RELATIVE:
                problems.append(f"{key}: max |diff| {diff:.2e} > {BF16_RELATIVE:.2e}")
            continue
        if key.endswith("/poses") or key.endswith("/boxes") or key.endswith("/masks") or (
                key.endswith("/rgbs")):
            steps = min(got.shape[1], expected.shape[1])  # the reference kept T for all
            got, expected = got[:, :steps], expected[:, :steps]
        if not np.array_equal(got, expected):
            problems.append(f"{key}: {int((got != expected).sum())} of {expected.size} differ")
    return problems


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--episodes", type=int, default=300)
    parser.add_argument("--write", type=Path, help="write today's arrays here instead")
    args = parser.parse_args()
    current = capture(args.episodes)
    if args.write:
        np.savez_compressed(args.write, **current)
        print(f"wrote {args.write}")
        return 0
    with np.load(REFERENCE) as data:
        reference = {k: data[k] for k in data.files}
    problems = compare(current, reference)
    for line in problems:
        print(line)
    print(f"{len(reference)} arrays compared over {args.episodes} episodes: "
          f"{'identical' if not problems else f'{len(problems)} differ'}")
    return 1 if problems else 0


if __name__ == "__main__":
    sys.exit(main())
