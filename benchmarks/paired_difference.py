"""Paired difference of two agents' top-1 at T on the same episodes (docs/RESULTS.md).

Two evaluations of the same episodes file (``evar eval --json A.json`` keeps each rollout's
records in ``A.json.parts``): for one recognizer, each episode's views are fused with ``ds``
up to T, and per difficulty the script prints B's top-1 minus A's with the standard error
of that paired difference, sqrt(var(d) / n) over the n episodes, d = correct_B - correct_A
(0 or +-1 per episode), and how often the two took the same action. Both agents must be
deterministic (one rollout: seed 0 is read).

    python benchmarks/paired_difference.py docs/results/test-full.json \\
        docs/results/test-ours.json --agent-a fixation --json docs/results/paired-ours-fixation.json
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

from evar.data import portable_path
from evar.errors import EvarError
from evar.evaluation.metrics import fused_by_step
from evar.evaluation.rollout import Records, evaluation_records
from evar.fileio import atomic_write_json
from evar.recognition.metrics import topk_correct
from evar.task import LEVELS


def correct_at_t(evaluation: Path, recognizer: str, agent: str | None
                 ) -> tuple[str, Records, np.ndarray]:
    """(agent, records, whether the ds-fused answer at T is right per episode) of ``agent``
    (default: the only one) in ``evaluation``'s rows for ``recognizer``; a vacuous opinion
    (no view of the target) is never right, as in the rows' top-1."""
    name, records = evaluation_records(evaluation, recognizer=recognizer, agent=agent)
    belief, _ = fused_by_step(records, "ds")
    return name, records, topk_correct(belief[:, -1], records.labels)


def _percent(x: np.ndarray) -> float | None:
    """The mean of ``x`` in points; None for no episodes (a level the split lacks)."""
    return 100 * float(x.mean()) if len(x) else None


def _stderr(d: np.ndarray) -> float | None:
    """The standard error of the mean of ``d`` in points; None below two episodes."""
    return 100 * float(d.std(ddof=1) / np.sqrt(len(d))) if len(d) > 1 else None


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("a", type=Path, help="evar eval JSON of the reference agent")
    parser.add_argument("b", type=Path, help="evar eval JSON of the agent compared with it")
    parser.add_argument("--agent-a", help="the agent in A's file (default: its only one)")
    parser.add_argument("--agent-b", help="the agent in B's file (default: its only one)")
    parser.add_argument("--recognizer", default="evidential")
    parser.add_argument("--json", type=Path, help="write the differences here")
    args = parser.parse_args(argv)
    try:
        name_a, records_a, a = correct_at_t(args.a, args.recognizer, args.agent_a)
        name_b, records_b, b = correct_at_t(args.b, args.recognizer, args.agent_b)
        if list(records_a.episode_ids) != list(records_b.episode_ids):
            raise EvarError(f"{args.a} and {args.b} did not evaluate the same episodes")
    except (EvarError, OSError, KeyError, ValueError) as error:
        print(f"error: {error}", file=sys.stderr)
        return 2
    d = b.astype(float) - a.astype(float)
    groups = {level: records_a.difficulty == i for i, level in enumerate(LEVELS)}
    groups["all"] = np.ones(len(d), bool)
    same_action = records_a.actions == records_b.actions  # [episodes, steps]
    result = {"a": name_a, "b": name_b, "a_file": portable_path(args.a),
              "b_file": portable_path(args.b),
              "recognizer": args.recognizer, "fusion": "ds",
              "episodes": {g: int(m.sum()) for g, m in groups.items()},
              "top1_a": {g: _percent(a[m]) for g, m in groups.items()},
              "top1_b": {g: _percent(b[m]) for g, m in groups.items()},
              "difference": {g: _percent(d[m]) for g, m in groups.items()},
              "stderr": {g: _stderr(d[m]) for g, m in groups.items()},
              "only_b_right": int((d > 0).sum()), "only_a_right": int((d < 0).sum()),
              # how alike the two agents act: the same action at a step, in a whole episode
              "same_action_steps": 100 * float(same_action.mean()),
              "same_action_episodes": 100 * float(same_action.all(1).mean())}
    if name_a == name_b:  # one agent, two evaluations (e.g. two policy checkpoints)
        name_a, name_b = f"{name_a} ({args.a.stem})", f"{name_b} ({args.b.stem})"
    print(f"{name_b} - {name_a} ({args.recognizer}, ds, T = 10), top-1 points:")
    for g in groups:
        difference, stderr = result["difference"][g], result["stderr"][g]
        if difference is None:
            print(f"  {g:9s} no episodes")
            continue
        print(f"  {g:9s} {difference:+5.1f} +- "
              f"{'n/a' if stderr is None else f'{stderr:.1f}'} ({result['episodes'][g]} episodes)")
    print(f"  episodes only {name_b} gets right: {result['only_b_right']}, only {name_a}: "
          f"{result['only_a_right']}")
    print(f"  the same action at {result['same_action_steps']:.1f} % of the steps, in every "
          f"step of {result['same_action_episodes']:.1f} % of the episodes")
    if args.json:
        atomic_write_json(args.json, result)
    return 0


if __name__ == "__main__":
    sys.exit(main())
