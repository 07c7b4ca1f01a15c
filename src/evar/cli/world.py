"""``evar world ...``: look at the embedded world."""

from __future__ import annotations

import argparse
from pathlib import Path

from evar.cli.parsing import nonnegative_int, positive_int
from evar.task import SPLITS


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
    preview.add_argument("--seed", type=nonnegative_int, default=1,
                         help="apartment seed (default 1)")
    preview.add_argument("--split", choices=SPLITS, default="train",
                         help="apartment split; test and test-open use the held-out style, "
                              "val-shift its own three, test-open adds open-set objects "
                              "(default train)")
    preview.add_argument("--variants", type=positive_int, default=4,
                         help="variants per category on the contact sheet (default 4)")
    preview.set_defaults(func=run_preview)
    audit = actions.add_parser(
        "audit", help="how much box geometry and target colour alone give the category away",
        description=(
            "The shortcut audit: k-nearest-neighbour classifiers fitted on one split's first "
            "views and scored on another's, using (a) the query box's geometry only (centre, "
            "width, height as image fractions) and (b) the box plus the mean and spread of the "
            "target's visible colour. Prints top-1 overall and per category; a world that tests "
            "recognition keeps both far below a recognizer's single-view top-1."),
    )
    audit.add_argument("--fit", default="val",
                       help="split name or episodes file to fit on (default val)")
    audit.add_argument("--score", default="test",
                       help="split name or episodes file to score on (default test)")
    audit.add_argument("--k", type=positive_int, default=15, help="neighbours (default 15)")
    audit.add_argument("--height", type=positive_int, default=256,
                       help="render height (default 256)")
    audit.add_argument("--width", type=positive_int, default=320, help="render width (default 320)")
    audit.add_argument("--json", type=Path, help="also write the result as JSON")
    audit.set_defaults(func=run_audit)


def run_preview(args: argparse.Namespace) -> int:
    """Write the preview PNGs and list them."""
    from evar.world.preview import write_preview

    for path in write_preview(args.out, seed=args.seed, split=args.split,
                              variants=args.variants):
        print(f"wrote {path}")
    return 0


def run_audit(args: argparse.Namespace) -> int:
    """Run the shortcut audit and print it."""
    from evar.data import episodes_path
    from evar.errors import ConfigError
    from evar.evaluation.audit import format_audit, shortcut_audit
    from evar.fileio import atomic_write_json, check_output_file
    from evar.world.episodes.records import load_episodes

    if args.json:
        check_output_file(args.json)
    fit = load_episodes(episodes_path(args.fit))
    score = load_episodes(episodes_path(args.score))
    shared = {e.episode_id for e in fit} & {e.episode_id for e in score}
    if shared:
        raise ConfigError(f"--fit and --score share {len(shared)} episodes: a classifier "
                          "scored on what it was fitted on says nothing; use disjoint splits "
                          "(default: fit on val, score on test)")
    result = shortcut_audit(fit, score, height=args.height, width=args.width, k=args.k,
                            progress=True)
    result |= {"fit": str(args.fit), "score": str(args.score)}
    print(format_audit(result))
    if args.json:
        print(f"wrote {atomic_write_json(args.json, result)}")
    return 0
