"""``evar episodes make|stats``: sample episode splits and describe them."""

from __future__ import annotations

import argparse
from pathlib import Path

from evar.cli.parsing import nonnegative_int, positive_int
from evar.task import SPLITS


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    """Register ``evar episodes`` and its subcommands."""
    episodes = subparsers.add_parser(
        "episodes", help="sample and inspect episode splits",
        description="Sample episode splits as the paper did, and print their statistics.")
    actions = episodes.add_subparsers(dest="episodes_action", metavar="ACTION", required=True)
    make = actions.add_parser(
        "make", help="sample a split's episodes into a .json.gz file",
        description=(
            "Sample episodes: a random start pose (a level camera or one look down) in a split "
            "apartment, a target of the 27 categories 3-6 m away with >= 300 visible pixels, "
            "measured at 640x800. "
            "Defaults: test = 90 apartments x 30 episodes, val = 50 x 20, train = 500 x 10; "
            "the test split then tops every category up to 40 episodes with the same "
            "sampling restricted to it (--category-floor). "
            "The output is written atomically; an existing file is replaced only on success."),
    )
    make.add_argument("--split", required=True, choices=SPLITS)
    make.add_argument("--count", type=positive_int, help="episodes (default: the split's default)")
    make.add_argument("--apartments", type=positive_int,
                      help="apartments to spread them over (default: the split's default)")
    make.add_argument("--seed", type=nonnegative_int, default=0, help="sampling seed (default 0)")
    make.add_argument("--category-floor", type=nonnegative_int,
                      help="top up each category to this many episodes (default: test 40, "
                           "val and train 0)")
    make.add_argument("--workers", type=positive_int, default=2, help="processes (default 2)")
    make.add_argument("--out", required=True, type=Path, help="output PATH.json.gz")
    make.set_defaults(func=run_make)
    stats = actions.add_parser(
        "stats", help="counts by category and difficulty, distance/visibility histograms",
        description="Describe an episodes file next to the paper's test-set figures.")
    stats.add_argument("path", help="a shipped split (val, val-shift, test, test-open, train) "
                                    "or an episodes file (.json.gz or .json)")
    stats.add_argument("--json", metavar="PATH", help="also write the statistics as JSON")
    stats.set_defaults(func=run_stats)


def run_make(args: argparse.Namespace) -> int:
    """Sample and write a split."""
    import time

    from evar.fileio import check_output_file
    from evar.task import GENERATOR_VERSION, REFERENCE_RESOLUTION
    from evar.world.episodes.records import save_episodes
    from evar.world.episodes.sampling import make_episodes

    check_output_file(args.out)  # before sampling
    start = time.perf_counter()
    episodes = make_episodes(args.split, count=args.count, apartments=args.apartments,
                             seed=args.seed, workers=args.workers,
                             category_floor=args.category_floor)
    meta = {"split": args.split, "seed": args.seed, "count": len(episodes),
            "apartments": len({e.apartment_seed for e in episodes}),
            "generator": GENERATOR_VERSION, "reference_resolution": list(REFERENCE_RESOLUTION),
            "command": f"evar episodes make --split {args.split}"
                       + (f" --count {args.count}" if args.count else "")
                       + (f" --apartments {args.apartments}" if args.apartments else "")
                       + (f" --category-floor {args.category_floor}"
                          if args.category_floor is not None else "")
                       + f" --seed {args.seed}"}
    path = save_episodes(args.out, episodes, meta)
    elapsed = time.perf_counter() - start
    print(f"wrote {len(episodes)} episodes to {path} in {elapsed:.0f} s "
          f"({len(episodes) / elapsed:.1f} episodes/s)")
    return 0


def run_stats(args: argparse.Namespace) -> int:
    """Print (and optionally write) the statistics of an episodes file."""
    from evar.data import episodes_path
    from evar.fileio import atomic_write_json
    from evar.world.episodes.records import load_episodes
    from evar.world.episodes.stats import episode_stats, format_stats

    stats = episode_stats(load_episodes(episodes_path(args.path)))
    print(format_stats(stats))
    if args.json:
        print(f"wrote {atomic_write_json(args.json, stats)}")
    return 0
