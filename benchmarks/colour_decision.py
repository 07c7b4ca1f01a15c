"""The colour stage's rule, written before its runs (docs/RESULTS.md, "Colour augmentation"):
the colour pair of recognizers replaces the shipped pair only if neither head loses more than
``--max-loss`` points of val top-1 (the gain it is for is on test, which chooses nothing).

Reads `evar recognizer eval --json` files of the same val split, one per head and pair:

    python benchmarks/colour_decision.py \\
        --shipped docs/results/evidential-val.json docs/results/softmax-val.json \\
        --colour docs/results/evidential-colour-val.json docs/results/softmax-colour-val.json \\
        --json docs/results/colour-decision.json
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

from evar.data import portable_path
from evar.fileio import atomic_write_json


def _by_head(paths: list[Path]) -> dict[str, tuple[str, float, Path]]:
    """head -> (episodes file, val top-1 over all episodes, file) of recognizer evaluations."""
    heads = {}
    for path in paths:
        result = json.loads(path.read_text())
        heads[result["recognizer"]] = (result["episodes_file"], float(result["top1"]["all"]),
                                       path)
    if len(heads) != len(paths):
        raise ValueError(f"two files of one head among {[str(p) for p in paths]}")
    return heads


def decide(shipped: list[Path], colour: list[Path], max_loss: float) -> dict[str, Any]:
    """Each head's val top-1 in both pairs and whether the colour pair is adopted.

    Raises:
        ValueError: when the files do not pair up head by head on one episodes file.
    """
    before, after = _by_head(shipped), _by_head(colour)
    if set(before) != set(after):
        raise ValueError(f"the pairs' heads differ: shipped {sorted(before)}, colour "
                         f"{sorted(after)}")
    heads = {}
    for head in sorted(before):
        (episodes, top1, path), (episodes_after, top1_after, path_after) = (before[head],
                                                                            after[head])
        if episodes != episodes_after:
            raise ValueError(f"{head}: evaluated on {episodes} and {episodes_after}")
        heads[head] = {"shipped": top1, "colour": top1_after, "change": top1_after - top1,
                       "shipped_file": portable_path(path),
                       "colour_file": portable_path(path_after)}
    adopted = all(h["change"] >= -max_loss for h in heads.values())
    return {"rule": f"adopt the colour pair only if no head loses more than {max_loss} "
                    "points of val top-1", "max_loss": max_loss, "heads": heads,
            "adopted": adopted}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--shipped", type=Path, nargs="+", required=True,
                        help="val evaluations of the shipped recognizers, one per head")
    parser.add_argument("--colour", type=Path, nargs="+", required=True,
                        help="val evaluations of the colour-augmented ones, one per head")
    parser.add_argument("--max-loss", type=float, default=1.0,
                        help="points of val top-1 a head may lose (default 1.0)")
    parser.add_argument("--json", type=Path, help="write the decision here")
    args = parser.parse_args(argv)
    try:
        result = decide(args.shipped, args.colour, args.max_loss)
    except (OSError, ValueError, KeyError, TypeError) as error:
        print(f"error: {error}", file=sys.stderr)
        return 2
    for head, h in result["heads"].items():
        print(f"{head:11s} val top-1 shipped {h['shipped']:.1f}, colour {h['colour']:.1f} "
              f"({h['change']:+.1f})")
    print(f"colour pair {'ADOPTED' if result['adopted'] else 'not adopted'} ({result['rule']})")
    if args.json:
        atomic_write_json(args.json, result)
    return 0


if __name__ == "__main__":
    sys.exit(main())
