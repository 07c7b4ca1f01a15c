"""``evar demo``: the main job on the embedded default."""

from __future__ import annotations

import argparse

import torch

from evar.evidence import FUSION_RULES, fuse, opinion

CLASSES = ("chair", "stool", "seating")


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    """Register ``evar demo``."""
    demo = subparsers.add_parser(
        "demo", help="run the main job on the embedded default world",
        description=(
            "Until the world and the agents exist, prints a worked example: three views of one "
            "chair, each an evidential opinion, fused by every rule, then runs a short fusion "
            "benchmark."
        ),
    )
    demo.set_defaults(func=run_demo)


def _row(name: str, belief: torch.Tensor, uncertainty: torch.Tensor) -> str:
    masses = "  ".join(f"{value:6.3f}" for value in belief.tolist())
    return f"{name:<18}{masses}  {float(uncertainty):6.3f}  -> {CLASSES[int(belief.argmax())]}"


def run_demo(args: argparse.Namespace) -> int:
    """Print the worked fusion example and a short benchmark."""
    from evar.bench.fusion import bench_fusion, format_fusion

    views = {
        "t=1 far, occluded": [0.8, 1.2, 0.4],
        "t=2 closer": [6.0, 2.0, 0.5],
        "t=3 side view": [14.0, 1.0, 3.0],
    }
    evidence = torch.tensor(list(views.values()), dtype=torch.float64)
    beliefs, uncertainties = opinion(evidence)
    header = "".join(f"{name:>8}" for name in CLASSES)
    print("Three views of one chair; evidence -> opinion (b = e/S, u = K/S, S = sum(e + 1))\n")
    print(f"{'':<18}{header}  {'u':>6}")
    for (name, _), belief, unc in zip(views.items(), beliefs, uncertainties, strict=True):
        print(_row(name, belief, unc))
    print("\nFused over the three views:")
    for rule in FUSION_RULES:
        fused = fuse(beliefs.unsqueeze(1), uncertainties.unsqueeze(1), rule)
        print(_row(f"  {rule}", fused.belief[0], fused.uncertainty[0]))
    print("\nThe first view alone would say 'stool' with u = "
          f"{float(uncertainties[0]):.2f}; ds fusion lets the confident later views decide.\n")
    print(format_fusion(bench_fusion(batches=[1, 1_000, 100_000], min_total_s=0.2)))
    return 0
