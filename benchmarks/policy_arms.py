"""The PPO initialisation comparison (docs/RESULTS.md, "The learned policy"), and the choice
between a run's checkpoints.

Reads one `evar eval` JSON per training arm (or per checkpoint of one run), each evaluating
that policy as agent ``ours`` on the **val** split, and tabulates the evidential
recognizer's ds-fused top-1 at T = 10 by difficulty, with the binomial standard error of All
over the episodes; the arm with the higher val top-1 (All) is the one shipped. Writes the
table and the choice as JSON (``rows``, and ``chosen``: the arm with the higher val top-1).

    python benchmarks/policy_arms.py --json docs/results/policy-arms.json \
        scratch=runs/policy/val-scratch-uncertainty.json bc=runs/policy/val-bc-uncertainty.json
    python benchmarks/policy_arms.py --json docs/results/policy-checkpoint-uncertainty.json \
        last=runs/policy/bc-fit-uncertainty-val-last.json \
        best=runs/policy/bc-fit-uncertainty-val-best.json
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path
from typing import Any

from evar.errors import EvarError
from evar.fileio import atomic_write_json


def arm_row(name: str, path: Path) -> dict[str, Any]:
    """The evidential, ds-fused row of agent ``ours`` in the eval JSON ``path``."""
    if not path.is_file():
        raise EvarError(f"{path}: no such evaluation (run evar eval --episodes val first)")
    rows = [row for row in json.loads(path.read_text())
            if row["agent"] == "ours" and row["recognizer"] == "evidential"
            and row["fusion"] == "ds"]
    if not rows:
        raise EvarError(f"{path}: no evidential ds row of agent ours")
    row = rows[0]
    top1_all = row["top1"]["all"]
    if "val" not in Path(row["episodes_file"]).name:
        raise EvarError(f"{path}: evaluated {row['episodes_file']}; arms are chosen on val")
    return {"arm": name, "episodes": row["episodes"], "seeds": row["seeds"],
            "top1": row["top1"],
            "stderr_top1_all": math.sqrt(top1_all * (100 - top1_all) / row["episodes"]),
            "policy_checkpoint": row["policy_checkpoint"]}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("arms", nargs="+", metavar="NAME=JSON",
                        help="an arm's name and its val evaluation")
    parser.add_argument("--json", type=Path, help="write the table and the choice here")
    args = parser.parse_args(argv)
    try:
        pairs = [arm.split("=", 1) for arm in args.arms]
        if any(len(pair) != 2 for pair in pairs):
            raise EvarError("each arm is NAME=JSON")
        rows = [arm_row(name, Path(path)) for name, path in pairs]
    except EvarError as error:
        print(f"error: {error}", file=sys.stderr)
        return 2
    print("| arm (val, evidential, ds, T = 10) | easy | moderate | hard | all |\n"
          "|---|---|---|---|---|")
    for row in rows:
        top1 = row["top1"]
        print(f"| {row['arm']} | {top1['easy']:.1f} | {top1['moderate']:.1f} | "
              f"{top1['hard']:.1f} | {top1['all']:.1f} +- {row['stderr_top1_all']:.1f} |")
    best = max(rows, key=lambda r: r["top1"]["all"])
    print("shipped arm (best val top-1):", best["arm"])
    if args.json:
        atomic_write_json(args.json, {"rows": rows, "chosen": best["arm"]})
    return 0


if __name__ == "__main__":
    sys.exit(main())
