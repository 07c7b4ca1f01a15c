"""``evar fusion calibrate``: choose a fusion rule's parameters on validation rollouts."""

from __future__ import annotations

import argparse
from pathlib import Path

from evar.cli.parsing import add_compile_argument, compile_mode, nonnegative_int, positive_int


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    """Register ``evar fusion`` and its subcommand."""
    fusion = subparsers.add_parser(
        "fusion", help="choose fusion parameters (ds_discount's w) on validation rollouts",
        description="Fusion rules that take parameters, and choosing them.")
    actions = fusion.add_subparsers(dest="fusion_action", metavar="ACTION", required=True)
    calibrate = actions.add_parser(
        "calibrate", help="choose ds_discount's evidence factor w on validation rollouts",
        description=(
            "Roll a moving agent over validation episodes (never test: test episodes are "
            "refused; a passive agent has nothing to fuse), recognise every view, and choose "
            "the factor w (31 log-spaced values from 0.001 to 1) by which ds_discount scales "
            "each view's evidence before ds: the w whose fused top projected probability "
            "b + u/K at t = 10 has the lowest ECE (15 bins). Writes a small JSON tied to the "
            "recognizer checkpoint's sha256 (atomically), which `evar eval` reads."),
    )
    calibrate.add_argument("--episodes", default="val-shift",
                           help="a shipped split (val-shift, val) or an episodes file "
                                "(default val-shift: on world v3 an evidence map chosen "
                                "under a style shift held on test better than val's)")
    calibrate.add_argument("--agent", default="fixation",
                           help="the moving agent whose rollouts are fused (default "
                                "fixation)")
    which = calibrate.add_mutually_exclusive_group()
    which.add_argument("--recognizer", default="evidential",
                       help="a shipped recognizer: evidential, softmax (default evidential)")
    which.add_argument("--recognizer-checkpoint", type=Path,
                       help="a checkpoint file instead of the shipped one")
    calibrate.add_argument("--limit", type=positive_int, help="first N episodes only")
    calibrate.add_argument("--seed", type=nonnegative_int, default=0,
                           help="rollout seed (default 0)")
    calibrate.add_argument("--json", "--out", dest="out", type=Path, metavar="PATH",
                           help="output JSON (--out is the older name; default "
                                "CHECKPOINT.fusion.json next to the "
                                "checkpoint, where `evar eval` finds it; required with "
                                "--limit, so a trial on a few episodes never replaces it)")
    add_compile_argument(calibrate)
    calibrate.set_defaults(func=run_calibrate)


def run_calibrate(args: argparse.Namespace) -> int:
    """Choose w and write the calibration file."""
    from evar.cli.evaluate import recognizer_checkpoints
    from evar.data import episodes_path
    from evar.errors import ConfigError
    from evar.evaluation.calibration import calibrate, calibration_path, fusing_agent
    from evar.fileio import atomic_write_json, check_output_file

    mode = compile_mode(args)
    if args.limit and not args.out:
        raise ConfigError("--limit calibrates on part of the split: name the file with --json "
                          "(the default, next to the checkpoint, is what evar eval uses)")
    fusing_agent(args.agent)  # an unknown or passive agent, before any rollout
    checkpoint = args.recognizer_checkpoint or recognizer_checkpoints(args.recognizer, None)[0]
    out = args.out or calibration_path(checkpoint)
    check_output_file(out)
    result = calibrate(episodes_path(args.episodes), args.agent, checkpoint, limit=args.limit,
                       seed=args.seed, compile=mode)
    previous = _previous_w(out)
    atomic_write_json(out, result)
    print(f"w = {result['params']['w']:.3g}: ECE {min(result['ece_by_w']):.4f} "
          f"(ds, w = 1: {result['ece_ds']:.4f}) on {result['episodes_evaluated']} "
          f"{args.agent} rollouts")
    replaced = "" if previous is None else f" (replacing w = {previous:.3g}: evar eval's " \
        "ds_discount rows for this recognizer now use the new w)"
    print(f"wrote {out}{replaced}")
    return 0


def _previous_w(path: Path) -> float | None:
    """The ``w`` of the calibration file at ``path`` about to be replaced, if any."""
    import json

    try:
        return float(json.loads(path.read_text())["params"]["w"])
    except (OSError, ValueError, KeyError, TypeError):
        return None
