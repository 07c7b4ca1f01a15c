"""``evar report``: the paper's tables from one or more ``evar eval`` JSON files."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from evar.cli.parsing import nonnegative_int


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    """Register ``evar report``."""
    parser = subparsers.add_parser(
        "report", help="write Tables 1 and 2 (Markdown) from an `evar eval` JSON",
        description=(
            "Write Table 1 (recognizer x policy by difficulty, top-1/top-3, change t=1 -> 10) "
            "and Table 2 (fusion rules) in the paper's layout, with the paper's numbers beside "
            "ours, the calibration and selective tables, and for a split with open-set "
            "targets (test-open) the open-set table per recognizer, to OUT/tables.md, print "
            "them, draw the paper's figures (success and "
            "uncertainty by step and difficulty, per category, distance and action shares), "
            "replay a few episodes per difficulty as filmstrips (PNG and GIF), and write the "
            "static OUT/index.html."),
    )
    parser.add_argument("results", type=Path, nargs="+",
                        help="JSON written by `evar eval` (several: their rows together, e.g. "
                             "one per recognizer)")
    parser.add_argument("--out", required=True, type=Path, help="output directory")
    parser.add_argument("--filmstrips", type=nonnegative_int, default=2,
                        help="episode filmstrips per difficulty level (default 2; 0: none)")
    parser.set_defaults(func=run_report)


def run_report(args: argparse.Namespace) -> int:
    """Write and print the tables."""
    from evar.errors import DataFileError
    from evar.evaluation.metrics import MEASURES, OPTIONAL_MEASURES, REQUIRED_ROW_KEYS
    from evar.evaluation.tables import report_markdown
    from evar.fileio import check_writable, nan_for_null

    rows = []
    for path in args.results:
        try:
            part = json.loads(path.read_text())
        except FileNotFoundError:
            raise DataFileError(f"{path}: results file does not exist") from None
        except (OSError, UnicodeDecodeError) as error:  # a directory, unreadable, gzip
            raise DataFileError(f"{path}: cannot read the results file ({error})") from None
        except json.JSONDecodeError as error:
            raise DataFileError(f"{path}: not valid JSON ({error})") from None
        if not isinstance(part, list) or not all(isinstance(r, dict) and "top1" in r
                                                 for r in part):
            raise DataFileError(f"{path}: not an `evar eval` results list")
        if not part:
            raise DataFileError(f"{path}: holds no results rows")
        for index, row in enumerate(part):
            missing = [k for k in REQUIRED_ROW_KEYS if k not in row]
            if missing:
                raise DataFileError(f"{path}: row {index} lacks {', '.join(missing)} (written "
                                    "by another evar version? rerun evar eval)")
        rows += [{k: nan_for_null(v) if k in MEASURES + OPTIONAL_MEASURES else v
                  for k, v in row.items()} for row in part]
    keys = [(r.get("recognizer"), r.get("agent"), r.get("fusion")) for r in rows]
    repeated = sorted({k for k in keys if keys.count(k) > 1}, key=str)
    if repeated:
        raise DataFileError(f"rows repeat across the results files: {repeated[0]} (give each "
                            "recognizer's results once)")
    splits = sorted({(str(r.get("episodes_file")), r["episodes"]) for r in rows})
    if len(splits) > 1:
        raise DataFileError("the results files evaluated different episodes ("
                            + "; ".join(f"{n} of {f}" for f, n in splits)
                            + "): a table compares agents on the same episodes")
    from evar.evaluation.report import build_report

    check_writable(args.out)  # before any figure or filmstrip

    print(report_markdown(rows))
    written = build_report(rows, args.out, filmstrips_per_level=args.filmstrips)
    print(f"wrote {len(written)} files; open {written[-1]}")
    return 0
