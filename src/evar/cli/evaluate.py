"""``evar eval``: roll agents over episodes and write the metrics JSON."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from evar.cli.parsing import (
    add_compile_argument,
    compile_mode,
    name_path_pairs,
    positive_int,
    seed_list,
)

SHIPPED_RECOGNIZERS = ("evidential", "softmax")


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    """Register ``evar eval``."""
    from evar.agents.base import agent_names
    from evar.evidence import DEFAULT_FUSIONS, FUSION_RULES

    parser = subparsers.add_parser(
        "eval", help="roll agents over episodes; top-1/top-3 by difficulty and by step",
        description=(
            "Roll each agent over every episode for T = 10 steps, record each step's opinion, "
            "visibility, pixels and distance, and derive every fusion rule from the same "
            "rollout; several recognizers recognise the same rollouts. Agents whose actions do "
            "not depend on the seed (single-view, fixation, and the greedy learned ones: ours, "
            "ours-binary) are rolled out once for all seeds. "
            "Writes one JSON object per (recognizer, agent, fusion). Finished chunks are kept "
            "in JSON.parts/ so an interrupted run resumes (tied to the episodes file and the "
            "checkpoints' contents: another evaluation's parts are refused); the JSON is "
            "written atomically at the end. The recognizer's passes dominate the time: "
            "a moving agent (fixation, or a PPO policy) over the whole test split "
            "(2,924 episodes) with both recognizers and 2 workers took about 50 min on 2 AVX2 "
            "cores (fp32; an AMD EPYC) and about 7.5 min on a 2-core CPU with native bf16 "
            "(AMX; on world v3's split)."),
    )
    parser.add_argument("--episodes", default="test",
                        help="a shipped split (val, val-shift, test, test-open) or an "
                             "episodes file (default test)")
    parser.add_argument("--agents", default=",".join(agent_names(default_only=True)),
                        help=f"comma-separated agents of {', '.join(agent_names())} (default "
                             f"{','.join(agent_names(default_only=True))})")
    parser.add_argument("--policy-checkpoint", type=name_path_pairs, default={},
                        metavar="NAME=PATH[,NAME=PATH]",
                        help="a learned agent's checkpoint instead of its shipped one")
    which = parser.add_mutually_exclusive_group()
    which.add_argument("--recognizer", default="evidential",
                       help="comma-separated shipped recognizers: evidential, softmax "
                            "(default evidential); several recognise the same rollouts")
    which.add_argument("--recognizer-checkpoint",
                       help="comma-separated checkpoint files instead of the shipped ones, "
                            "at most one per head (evidential, softmax): rows are told apart "
                            "by their recognizer's head")
    parser.add_argument("--fusions",
                        help=f"comma-separated fusion rules of {', '.join(FUSION_RULES)} "
                             f"(default {','.join(DEFAULT_FUSIONS)}; by default ds_discount "
                             "and ds_calibrated are left out, with a note, for a recognizer "
                             "without a fusion calibration; named here, they need one)")
    parser.add_argument("--fusion-calibration", default="", metavar="PATH[,PATH]",
                        help="calibration files written by `evar fusion calibrate` (each "
                             "names its recognizer); default: CHECKPOINT.fusion.json next to "
                             "each recognizer checkpoint, where there is one")
    parser.add_argument("--seeds", type=seed_list, default=[0],
                        help="comma-separated seeds, e.g. 0,1,2,3,4 (default 0)")
    parser.add_argument("--limit", type=positive_int, help="first N episodes only")
    parser.add_argument("--workers", type=positive_int, default=2,
                        help="processes, each with its own world and recognizers; results do "
                             "not depend on it (default 2, as every other command)")
    parser.add_argument("--json", required=True, type=Path, help="output JSON")
    parser.add_argument("--discard-stale-parts", action="store_true",
                        help="delete JSON.parts/ left by an evaluation of other episodes or "
                             "checkpoints (e.g. a retrained model) instead of refusing")
    add_compile_argument(parser)
    parser.set_defaults(func=run_eval)


def recognizer_checkpoints(names: str, files: str | None) -> list[Path]:
    """``--recognizer-checkpoint`` files, else the shipped checkpoints of ``--recognizer``."""
    from evar.data import recognizer_checkpoint
    from evar.errors import UnknownNameError

    if files:
        return [Path(c) for c in files.split(",") if c]
    checkpoints = []
    for name in (n for n in names.split(",") if n):
        if name not in SHIPPED_RECOGNIZERS:
            raise UnknownNameError("shipped recognizer", name, SHIPPED_RECOGNIZERS)
        checkpoints.append(recognizer_checkpoint(name))
    return checkpoints


def run_eval(args: argparse.Namespace) -> int:
    """Evaluate and print a summary table."""
    from evar.data import episodes_path
    from evar.evaluation.calibration import CALIBRATED_RULES, find_calibrations
    from evar.evaluation.runner import evaluate
    from evar.evaluation.tables import three_decimals
    from evar.evidence import DEFAULT_FUSIONS
    from evar.fileio import atomic_write_json, check_output_file
    from evar.recognition.checkpoint import world_note

    mode = compile_mode(args)
    check_output_file(args.json)  # before any rollout
    checkpoints = recognizer_checkpoints(args.recognizer, args.recognizer_checkpoint)
    for checkpoint in checkpoints:
        if (note := world_note(checkpoint)) is not None:
            print(note, file=sys.stderr)
    calibration_files = [Path(p) for p in args.fusion_calibration.split(",") if p]
    rows = evaluate(episodes_path(args.episodes), [a for a in args.agents.split(",") if a],
                    checkpoints, seeds=args.seeds,
                    fusions=([f for f in args.fusions.split(",") if f]
                             if args.fusions is not None else list(DEFAULT_FUSIONS)),
                    calibration_files=calibration_files,
                    require_calibration=args.fusions is not None,
                    policy_checkpoints=args.policy_checkpoint,
                    limit=args.limit, workers=args.workers, compile=mode,
                    parts_dir=args.json.with_name(args.json.name + ".parts"),
                    discard_stale=args.discard_stale_parts)
    atomic_write_json(args.json, rows)
    print(f"{'recognizer':<12}{'agent':<12}{'fusion':<12}{'easy':>7}{'moderate':>9}"
          f"{'hard':>7}{'all':>7}{'change':>8}{'ECE':>7}{'AURC':>7}")
    for row in rows:
        t, sel = row["top1"], row["selective"]
        print(f"{row['recognizer']:<12}{row['agent']:<12}{row['fusion']:<12}{t['easy']:>7.1f}"
              f"{t['moderate']:>9.1f}{t['hard']:>7.1f}{t['all']:>7.1f}"
              f"{row['change']['all']:>+8.1f}{sel['ece']:>7.3f}{sel['aurc']:>7.3f}")
    open_rows = [row for row in rows if "open_set" in row]
    if open_rows:
        print(f"open set: {open_rows[0]['open_set']['unknown_episodes']} unknown targets; "
              "top-1 above is on the known ones")
        print(f"{'recognizer':<12}{'agent':<12}{'fusion':<12}{'AUROC u':>9}{'entropy':>9}"
              f"{'FPR@95':>8}{'t=1':>7}")
    for row in open_rows:
        o = row["open_set"]
        print(f"{row['recognizer']:<12}{row['agent']:<12}{row['fusion']:<12}"
              + "".join(f"{three_decimals(o[key]):>{width}}" for key, width in
                        (("auroc", 9), ("auroc_entropy", 9), ("fpr95", 8),
                         ("auroc_single_view", 7))))
    tuned = [rule for rule in CALIBRATED_RULES if rule in DEFAULT_FUSIONS]
    if args.fusions is None and tuned:
        for checkpoint, found in zip(checkpoints, find_calibrations(checkpoints,
                                                                    calibration_files),
                                     strict=True):
            missing = [rule for rule in tuned if found is None or rule not in found["rules"]]
            if missing:
                print(f"{', '.join(missing)} left out for {checkpoint}: no fusion calibration "
                      f"(evar fusion calibrate --recognizer-checkpoint {checkpoint})")
    print(f"wrote {args.json}")
    return 0
