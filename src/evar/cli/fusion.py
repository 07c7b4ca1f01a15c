"""``evar fusion calibrate``: choose a fusion rule's parameters on validation rollouts."""

from __future__ import annotations

import argparse
from pathlib import Path

from evar.cli.parsing import add_compile_argument, compile_mode, nonnegative_int, positive_int


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    """Register ``evar fusion`` and its subcommand."""
    fusion = subparsers.add_parser(
        "fusion", help="choose fusion parameters (ds_discount's w, ds_calibrated's gamma "
                       "and c) on validation rollouts",
        description="Fusion rules that take parameters, and choosing them.")
    actions = fusion.add_subparsers(dest="fusion_action", metavar="ACTION", required=True)
    calibrate = actions.add_parser(
        "calibrate", help="choose ds_discount's and ds_calibrated's parameters on validation "
                          "rollouts",
        description=(
            "Roll a moving agent over validation episodes (never test: test episodes are "
            "refused; a passive agent has nothing to fuse), recognise every view, and choose, "
            "from that one set of rollouts, the parameters of the two fusion rules that take "
            "some: ds_discount's factor w (31 log-spaced values from 0.001 to 1) by which it "
            "scales each view's evidence before ds, and ds_calibrated's map c E^gamma of ds's "
            "fused evidence E (gamma from 0.02 to 1, ln c from -12 to 12). Each rule gets "
            "the grid point whose fused top projected probability b + u/K at t = 10 has the "
            "lowest ECE (15 bins). Writes a small JSON tied to the recognizer checkpoint's "
            "sha256 (atomically), which `evar eval` reads."),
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
    """Choose the rules' parameters and write the calibration file."""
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
    previous = _previous_params(out)
    atomic_write_json(out, result)
    for rule, entry in result["rules"].items():
        print(f"{rule} {_params_text(entry['params'])}: ECE {entry['ece']:.4f} (ds: "
              f"{result['ece_ds']:.4f}) on {result['episodes_evaluated']} {args.agent} rollouts")
    replaced = "" if not previous else (
        f" (replacing {'; '.join(f'{r} {_params_text(p)}' for r, p in previous.items())}: "
        "evar eval's rows of these rules for this recognizer now use the new parameters)")
    print(f"wrote {out}{replaced}")
    return 0


def _params_text(params: dict[str, float]) -> str:
    return ", ".join(f"{name} = {value:.3g}" for name, value in params.items())


def _previous_params(path: Path) -> dict[str, dict[str, float]]:
    """Each rule's parameters in the calibration file at ``path`` about to be replaced (none
    where there is no readable file)."""
    from evar.errors import DataFileError
    from evar.evaluation.calibration import read_calibration

    try:
        return {rule: entry["params"] for rule, entry in read_calibration(path)["rules"].items()}
    except DataFileError:
        return {}
