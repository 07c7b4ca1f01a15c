"""``evar recognizer collect|train|eval``: the query-box recognizer."""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

from evar.cli.parsing import add_export_arguments, announce_run, nonnegative_int, positive_int


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    """Register ``evar recognizer`` and its subcommands."""
    recognizer = subparsers.add_parser(
        "recognizer", help="collect frames, train and evaluate the query-box recognizer",
        description="The query-box recognizer: training frames, training, evaluation.")
    actions = recognizer.add_subparsers(dest="recognizer_action", metavar="ACTION",
                                        required=True)
    collect = actions.add_parser(
        "collect", help="roll out the fixation heuristic and store training frame shards",
        description=(
            "Sample episodes online in training apartments and roll each out with the paper's "
            "heuristic (fixation with 20 % random move_forward); keep every frame where the "
            "target is visible, with its box. Writes compressed shards and a manifest; "
            "re-running resumes."),
    )
    collect.add_argument("--out", required=True, type=Path, help="shard directory")
    collect.add_argument("--shards", type=positive_int, default=120,
                         help="shards (default 120: 56,978 frames of world v4)")
    collect.add_argument("--apartments-per-shard", type=positive_int, default=4,
                         help="training apartments visited per shard (default 4)")
    collect.add_argument("--episodes-per-apartment", type=positive_int, default=12,
                         help="episodes rolled out in each (default 12)")
    collect.add_argument("--height", type=positive_int, default=256,
                         help="frame height (default 256)")
    collect.add_argument("--width", type=positive_int, default=320,
                         help="frame width (default 320)")
    collect.add_argument("--seed", type=nonnegative_int, default=0,
                         help="collection seed (default 0)")
    collect.set_defaults(func=run_collect)
    train = actions.add_parser(
        "train", help="train a recognizer from a YAML config",
        description=(
            "Train on frame shards with SGD (the paper's lr 0.005, momentum 0.9, wd 5e-4, "
            "StepLR 5000 / 0.9, batch 30) and the config's EDL loss (the paper's, annealed KL, "
            "by default; see edl_fit, kl_weight, prior_weight, zero_evidence_correction), or "
            "cross-entropy for the softmax head. Logs to OUT/tensorboard, validates on first "
            "views every eval_every iterations, writes OUT/last.safetensors atomically. "
            "--resume continues a killed run exactly. Data-parallel with `torchrun "
            "--nproc_per_node N -m evar.cli.main recognizer train ...` (gloo: training runs "
            "on the CPU). The shipped configs' 2,400 iterations take about 1.5 h per "
            "recognizer on one core with native bf16 (AMX) and about 5.5 h on one AVX2 core "
            "beside the other run (fp32, an AMD EPYC: ~8 s per iteration)."),
    )
    train.add_argument("--config", required=True, type=Path, help="YAML config file")
    train.add_argument("--out", required=True, type=Path, help="run directory")
    train.add_argument("--resume", action="store_true",
                       help="continue the run in OUT/last.safetensors; where OUT holds none, "
                            "start one (either is said on stderr)")
    train.add_argument("--backbone-weights", type=Path,
                       help="local ImageNet ResNet state dict (.pth or .safetensors)")
    train.add_argument("--iterations", type=positive_int, help="override the config's iterations")
    train.add_argument("--time-budget-min", type=float, help="override the time budget")
    train.set_defaults(func=run_train)
    evaluate = actions.add_parser(
        "eval", help="single-view accuracy, uncertainty, AUROC and ECE on episodes",
        description=(
            "Evaluate on the first view of each episode: top-1/top-3 by difficulty and "
            "category, mean uncertainty by difficulty, AUROC of uncertainty for detecting "
            "errors, ECE; writes JSON and a reliability plot PNG next to it."),
    )
    which = evaluate.add_mutually_exclusive_group()
    which.add_argument("--checkpoint", type=Path,
                       help="a checkpoint file (default: the shipped recognizer --recognizer)")
    which.add_argument("--recognizer", choices=("evidential", "softmax"), default="evidential",
                       help="a shipped recognizer (default evidential)")
    evaluate.add_argument("--episodes", required=True,
                          help="a shipped split (val, val-shift, test) or an episodes file")
    evaluate.add_argument("--limit", type=positive_int, help="first N episodes only")
    evaluate.add_argument("--json", required=True, type=Path, help="output JSON")
    evaluate.set_defaults(func=run_eval)
    export = actions.add_parser(
        "export", help="write a shippable checkpoint (weights only, fp16 by default)",
        description=(
            "Copy a training checkpoint's weights, config and history without the optimiser "
            "state, as fp16 unless --fp32; check the result with `evar recognizer eval`."),
    )
    add_export_arguments(export, "training checkpoint")
    export.set_defaults(func=run_export)


def run_collect(args: argparse.Namespace) -> int:
    """Collect (or finish collecting) a shard directory."""
    from evar.agents.frames import CollectConfig, collect

    config = CollectConfig(shards=args.shards, apartments_per_shard=args.apartments_per_shard,
                           episodes_per_apartment=args.episodes_per_apartment,
                           height=args.height, width=args.width, seed=args.seed)
    frames = collect(args.out, config)
    print(f"{frames} frames in {args.out}")
    return 0


def run_train(args: argparse.Namespace) -> int:
    """Train (or resume) a run."""
    from evar.agents.first_views import validation_views
    from evar.recognition.config import load_train_config
    from evar.recognition.train import train

    config = load_train_config(
        args.config, iterations=args.iterations, time_budget_min=args.time_budget_min,
        backbone_weights=str(args.backbone_weights) if args.backbone_weights else None)
    announce_run(args.out, args.resume)
    result = train(config, args.out, val_views=validation_views(config, args.out),
                   resume=args.resume)
    if os.environ.get("RANK", "0") != "0":
        return 0
    last = result["history"][-1] if result["history"] else {}
    print(f"stopped at iteration {result['iterations']} after {result['minutes']:.1f} min; "
          f"val top-1 {last.get('top1', {})}; checkpoint {args.out / 'last.safetensors'}")
    return 0


def run_eval(args: argparse.Namespace) -> int:
    """Evaluate a checkpoint on episodes' first views."""
    from evar.agents.first_views import cached_first_views
    from evar.data import episodes_path, portable_path, recognizer_checkpoint
    from evar.errors import ConfigError
    from evar.fileio import atomic_write_json, check_output_file
    from evar.recognition.checkpoint import check_task_classes, load_recognizer, world_note
    from evar.recognition.evaluate import evaluate_views, reliability_plot
    from evar.task import NUM_CLASSES, OPEN_SET_CATEGORIES
    from evar.world.episodes.records import load_episodes

    check_output_file(args.json)
    episodes = episodes_path(args.episodes)
    unknown = sum(e.target_category in OPEN_SET_CATEGORIES
                  for e in load_episodes(episodes)[:args.limit])  # validated before the model
    if unknown:
        raise ConfigError(f"{episodes}: {unknown} episodes target open-set objects, which no "
                          "recognizer knows (first-view top-1 would count them wrong); `evar "
                          "eval --episodes test-open` scores their rejection (open_set rows)")
    checkpoint = args.checkpoint or recognizer_checkpoint(args.recognizer)
    model, meta = load_recognizer(checkpoint, num_classes=NUM_CLASSES)
    if (note := world_note(checkpoint)) is not None:
        print(note, file=sys.stderr)
    check_task_classes(checkpoint, meta)
    height, width = meta["resolution"]
    views = cached_first_views(episodes, height, width, limit=args.limit)
    metrics = evaluate_views(model, views)
    metrics |= {"checkpoint": portable_path(checkpoint), "recognizer": model.config.head,
                "episodes_file": portable_path(episodes), "resolution": [height, width]}
    atomic_write_json(args.json, metrics)
    plot = reliability_plot(metrics, args.json.with_suffix(".png"),
                            f"{model.config.head} recognizer on {episodes.name}")
    top1, unc = metrics["top1"], metrics["uncertainty"]
    print(f"top-1 easy/moderate/hard/all: {top1['easy']:.1f} / {top1['moderate']:.1f} / "
          f"{top1['hard']:.1f} / {top1['all']:.1f} %; uncertainty {unc['easy']:.3f} / "
          f"{unc['moderate']:.3f} / {unc['hard']:.3f}; AUROC(u -> error) "
          f"{metrics['auroc_uncertainty_error']:.3f}; ECE {metrics['ece']:.3f}")
    print(f"wrote {args.json} and {plot}")
    return 0


def run_export(args: argparse.Namespace) -> int:
    """Export a checkpoint for shipping."""
    from evar.fileio import check_not_source
    from evar.recognition.checkpoint import load_recognizer, save_checkpoint
    from evar.task import GENERATOR_VERSION

    check_not_source(args.checkpoint, args.out)
    model, meta = load_recognizer(args.checkpoint)
    path = save_checkpoint(args.out, model, resolution=tuple(meta["resolution"]),
                           iteration=meta["iteration"], train_config=meta["train_config"],
                           half=not args.fp32,
                           world=meta.get("versions", {}).get("world", GENERATOR_VERSION))
    print(f"wrote {path} ({path.stat().st_size / 1e6:.1f} MB, "
          f"{'fp32' if args.fp32 else 'fp16'}, iteration {meta['iteration']})")
    return 0
