"""``evar bench ...``: throughput benchmarks."""

from __future__ import annotations

import argparse

from evar.cli.parsing import int_list, positive_float
from evar.evidence import FUSION_RULES
from evar.fileio import atomic_write_json


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    """Register ``evar bench`` and its subcommands."""
    bench = subparsers.add_parser(
        "bench", help="measure throughput (fusion, ...)",
        description="Throughput benchmarks. Each prints a table and, with --json, writes it.",
    )
    kinds = bench.add_subparsers(dest="bench_kind", metavar="KIND", required=True)
    fusion = kinds.add_parser(
        "fusion", help="fused opinions per second vs a plain elementwise kernel",
        description=(
            "Fuse T per-step opinions over K classes for several batch sizes and report fused "
            "opinions per second, next to the throughput of a plain torch elementwise kernel "
            "over the same bytes in the same run (ratio = fusion time / kernel time)."
        ),
    )
    fusion.add_argument("--rule", default="ds", choices=sorted(FUSION_RULES),
                        help="fusion rule to time (default: ds)")
    fusion.add_argument("--batches", type=int_list, default=[1, 1_000, 1_000_000],
                        help="comma-separated batch sizes (default: 1,1000,1000000)")
    fusion.add_argument("--steps", type=int, default=10, help="steps T per episode (default 10)")
    fusion.add_argument("--classes", type=int, default=27, help="classes K (default 27)")
    fusion.add_argument("--min-time", type=positive_float, default=0.5,
                        help="seconds to spend timing each case (default 0.5)")
    fusion.add_argument("--json", metavar="PATH", help="write the results as JSON to PATH")
    fusion.set_defaults(func=run_fusion)


def run_fusion(args: argparse.Namespace) -> int:
    """Run the fusion benchmark and print its table."""
    from evar.bench.fusion import bench_fusion, format_fusion

    result = bench_fusion(rule=args.rule, batches=args.batches, steps=args.steps,
                          num_classes=args.classes, min_total_s=args.min_time)
    print(format_fusion(result))
    if args.json:
        print(f"wrote {atomic_write_json(args.json, result)}")
    return 0
