"""``evar report``: the paper's tables from an ``evar eval`` JSON."""

from __future__ import annotations

import argparse
import json
from pathlib import Path


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    """Register ``evar report``."""
    parser = subparsers.add_parser(
        "report", help="write Tables 1 and 2 (Markdown) from an `evar eval` JSON",
        description=(
            "Write Table 1 (recognizer x policy by difficulty, top-1/top-3, change t=1 -> 10) "
            "and Table 2 (fusion rules) in the paper's layout, with the paper's numbers beside "
            "ours, to OUT/tables.md, print them, and draw the paper's figures (success and "
            "uncertainty by step and difficulty, per category, distance and action shares) as "
            "PNGs in OUT."),
    )
    parser.add_argument("results", type=Path, help="JSON written by `evar eval`")
    parser.add_argument("--out", required=True, type=Path, help="output directory")
    parser.set_defaults(func=run_report)


def run_report(args: argparse.Namespace) -> int:
    """Write and print the tables."""
    from evar.errors import DataFileError
    from evar.evaluation.tables import report_markdown
    from evar.fileio import atomic_write_bytes

    try:
        rows = json.loads(args.results.read_text())
    except FileNotFoundError:
        raise DataFileError(f"{args.results}: results file does not exist") from None
    except json.JSONDecodeError as error:
        raise DataFileError(f"{args.results}: not valid JSON ({error})") from None
    if not isinstance(rows, list) or not all(isinstance(r, dict) and "top1" in r for r in rows):
        raise DataFileError(f"{args.results}: not an `evar eval` results list")
    from evar.evaluation.figures import write_figures

    text = report_markdown(rows)
    path = atomic_write_bytes(args.out / "tables.md", text.encode())
    print(text)
    print(f"wrote {path}")
    for figure in write_figures(rows, args.out):
        print(f"wrote {figure}")
    return 0
