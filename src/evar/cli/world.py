"""``evar world ...``: look at the embedded world."""

from __future__ import annotations

import argparse
from pathlib import Path


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    """Register ``evar world`` and its subcommands."""
    world = subparsers.add_parser(
        "world", help="inspect the procedural MuJoCo world",
        description="Inspect the embedded procedural world (apartments, categories, views).")
    actions = world.add_subparsers(dest="world_action", metavar="ACTION", required=True)
    preview = actions.add_parser(
        "preview", help="write PNG previews of categories, an apartment map and views",
        description=(
            "Write categories.png (every category: several variants from two views each), "
            "apartment_map.png (rooms, walls, furniture, occupancy grid, object labels) and "
            "views.png (views from sampled poses, a visible object's mask outlined in red)."),
    )
    preview.add_argument("--out", required=True, type=Path, help="output directory")
    preview.add_argument("--seed", type=int, default=1, help="apartment seed (default 1)")
    preview.add_argument("--split", choices=("train", "val", "test"), default="train",
                         help="apartment split; test uses the held-out style (default train)")
    preview.add_argument("--variants", type=int, default=4,
                         help="variants per category on the contact sheet (default 4)")
    preview.set_defaults(func=run_preview)


def run_preview(args: argparse.Namespace) -> int:
    """Write the preview PNGs and list them."""
    from evar.errors import ConfigError
    from evar.world.preview import write_preview

    if args.variants < 1 or args.seed < 0:
        raise ConfigError("--variants must be >= 1 and --seed >= 0")
    for path in write_preview(args.out, seed=args.seed, split=args.split,
                              variants=args.variants):
        print(f"wrote {path}")
    return 0
