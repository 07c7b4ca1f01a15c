"""The EDL loss comparison (docs/RESULTS.md, "EDL that does not cost accuracy").

Reads the validation history of runs trained on the same frames with the same seed, and
tabulates them at one iteration count (equal budget): val top-1 by difficulty, AUROC of u for
the recognizer's own errors, and ECE. Prints the table, the two best runs by val top-1 (the
ones continued to the full budget), and writes the figures as JSON.

    python benchmarks/loss_comparison.py --at 800 --json docs/results/loss-comparison.json \
        runs/compare-default runs/compare-edl-no-kl ...
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

from evar.errors import EvarError
from evar.fileio import atomic_write_json


def entry_at(run: Path, iteration: int) -> dict[str, Any]:
    """The validation entry of ``run`` at ``iteration``; raises if it was not validated."""
    path = run / "history.json"
    if not path.is_file():
        raise EvarError(f"{path}: no validation history (has the run started?)")
    for entry in json.loads(path.read_text()):
        if entry["iteration"] == iteration:
            return entry
    raise EvarError(f"{path}: no validation at iteration {iteration} (not reached yet, or "
                    "eval_every does not divide it)")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("runs", nargs="+", type=Path, help="run directories")
    parser.add_argument("--at", type=int, required=True, help="iteration to compare at")
    parser.add_argument("--json", type=Path, help="write the table here")
    args = parser.parse_args(argv)
    try:
        rows = [{"run": run.name, **entry_at(run, args.at)} for run in args.runs]
    except EvarError as error:
        print(f"error: {error}", file=sys.stderr)
        return 2
    print(f"| run (val, iteration {args.at}) | top-1 easy | moderate | hard | all | "
          "AUROC(u->error) | ECE |\n|---|---|---|---|---|---|---|")
    for row in rows:
        top1 = row["top1"]
        print(f"| {row['run']} | {top1['easy']:.1f} | {top1['moderate']:.1f} | "
              f"{top1['hard']:.1f} | {top1['all']:.1f} | {row['auroc']:.3f} | "
              f"{row['ece']:.3f} |")
    best = sorted(rows, key=lambda r: -r["top1"]["all"])[:2]
    print("best two by val top-1:", ", ".join(r["run"] for r in best))
    if args.json:
        atomic_write_json(args.json, {"iteration": args.at, "rows": rows,
                                      "best_two": [r["run"] for r in best]})
    return 0


if __name__ == "__main__":
    sys.exit(main())
