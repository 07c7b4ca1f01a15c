"""``evar policy train|curves|export``: train the paper's agent with PPO on a frozen
recognizer's reward, plot runs' learning curves, and export a policy for shipping."""

from __future__ import annotations

import argparse
import os
from pathlib import Path

from evar.cli.parsing import add_export_arguments, announce_run, positive_int


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    """Register ``evar policy`` and its subcommands."""
    policy = subparsers.add_parser(
        "policy", help="train the PPO agent (GRU actor-critic) on the recognizer's reward",
        description="Train and inspect the learned agents.")
    actions = policy.add_subparsers(dest="policy_action", metavar="ACTION", required=True)
    train = actions.add_parser(
        "train", help="train (or resume) a policy with PPO",
        description=(
            "Train the paper's policy (first view, current view and query mask -> 4 conv "
            "blocks -> GRU -> actor and critic) with PPO on training episodes, rewarded by the "
            "frozen recognizer: 'uncertainty' gives r = b_y (the belief in the true class of "
            "each new view), 'binary' 1 when its top class is right, 'fused' (not in the "
            "paper) the rise of the ds-fused b_y over the views so far. The budget is the "
            "config's total_env_steps. Checkpoints OUT/last.safetensors atomically every "
            "checkpoint_every updates; --resume continues a killed run exactly (at the "
            "policy encoder's recorded precision: bf16 or fp32, EVAR_BF16). Logs to "
            "OUT/tensorboard and validates on a fixed val subset (the initialisation too, "
            "before the first update) into OUT/history.json, keeping PPO's best validation's "
            "checkpoint as OUT/best.safetensors; a warm start (--init bc-TEACHER or "
            "--init-from) also stays as OUT/init.safetensors. The shipped config's 14,400 "
            "env-steps took 36 min of PPO per run on an AVX2 core without native bf16, "
            "after 33 min of behaviour cloning and DAgger (two runs side by side). "
            "Under torchrun each process collects its own rollouts and gradients are "
            "averaged (DD-PPO)."),
    )
    train.add_argument("--config", required=True, type=Path,
                       help="YAML config, e.g. configs/policy/default.yaml (the shipped "
                            "recipe)")
    train.add_argument("--reward", choices=("uncertainty", "binary", "fused"),  # REWARDS
                       help="override the config's reward: uncertainty (the paper's r = b_y "
                            "of each new view), binary (1 when its top class is right: the "
                            "paper's ablation) or fused (the rise of the ds-fused b_y; not in "
                            "the paper)")
    train.add_argument("--out", required=True, type=Path, help="run directory")
    train.add_argument("--resume", action="store_true",
                       help="continue the run in OUT (same config, except total_env_steps, "
                            "and the same encoder precision); where OUT holds none, start one "
                            "(either is said on stderr)")
    train.add_argument("--total-env-steps", type=positive_int,
                       help="override the config's budget")
    train.add_argument(
        "--init", choices=("none", "bc-fixation", "bc-oracle", "bc-confident"),
        default="none",
        help="how a new run initialises the policy: 'none' (random, the paper's) or "
             "'bc-TEACHER': first behaviour-clone a teacher (fixation's rollouts of "
             "bc_episodes training-pool episodes labelled by the teacher, bc_epochs epochs of "
             "cross-entropy on its actions, then dagger_rounds DAgger rounds where the clone "
             "drives and the teacher labels), checkpoint that with its record, then continue "
             "with PPO. Teachers: 'fixation' (the heuristic; at the shipped config about 13 "
             "min on one AMX core, 42 min on one AVX2 core), 'oracle' and 'confident' "
             "(look-ahead teachers: at every state "
             "the action whose next view, fused with the views so far, gives the frozen "
             "recognizer the highest belief in the true class, or the highest top belief; "
             "five more renders and recognizer passes per step). A resumed run never "
             "repeats it")
    train.add_argument(
        "--init-from", type=Path, metavar="CHECKPOINT",
        help="start a new run from a policy checkpoint's network instead (e.g. "
             "checkpoints/policy-uncertainty.safetensors, to continue training a shipped "
             "policy under another config); its architecture must be the config's")
    train.set_defaults(func=run_train)
    curves = actions.add_parser(
        "curves", help="plot and tabulate the learning curves of policy runs",
        description=(
            "Read each run's checkpoint (a run directory's last.safetensors, or a policy "
            ".safetensors file), plot the mean training return and val top-1 against env "
            "steps into one PNG, and print each run's last validation."))
    curves.add_argument("runs", nargs="+", type=Path, metavar="RUN",
                        help="run directory or policy checkpoint; its name labels the line")
    curves.add_argument("--out", required=True, type=Path, help="PNG to write")
    curves.set_defaults(func=run_curves)
    export = actions.add_parser(
        "export", help="write a shippable policy checkpoint (no optimiser state, fp16)",
        description=(
            "Copy a training checkpoint's network and metadata (config, recognizer sha256, "
            "progress, history, returns, init) without Adam's state, as fp16 unless --fp32 "
            "(a tensor with values beyond fp16's range, such as a large BatchNorm variance, "
            "stays fp32 and is named); "
            "`evar eval --agents ours --policy-checkpoint ours=OUT` evaluates it."))
    add_export_arguments(export, "training checkpoint (a run's last.safetensors)")
    export.set_defaults(func=run_export)


def run_train(args: argparse.Namespace) -> int:
    """Train (or resume) a policy."""
    from evar.agents.ppo import load_ppo_config, train_policy, validation

    config = load_ppo_config(args.config, reward=args.reward,
                             total_env_steps=args.total_env_steps)
    announce_run(args.out, args.resume)
    result = train_policy(config, args.out, validate=validation(config), resume=args.resume,
                          init=args.init, init_from=args.init_from)
    if os.environ.get("RANK", "0") == "0":
        last = result["history"][-1] if result["history"] else {}
        print(f"{result['env_steps']} env steps in {result['updates']} updates; val top-1 "
              f"{last.get('top1', float('nan')):.1f} %; checkpoint "
              f"{args.out / 'last.safetensors'}")
    return 0


def run_curves(args: argparse.Namespace) -> int:
    """Plot the learning curves of several runs and print their last validations."""
    from evar.agents.ppo import LAST, best_validation, read_policy
    from evar.evaluation.figures import learning_curves

    runs = []
    for run in args.runs:
        path, label = (run / LAST, run.name) if run.is_dir() else (run, run.stem)
        runs.append((label, read_policy(path)[1]))
    learning_curves(runs, args.out)
    print("| run | env steps | init | val top-1 (last) | first view | b_y at T | "
          "best val top-1 (update) |\n|---|---|---|---|---|---|---|")
    for label, meta in runs:
        history = meta["history"]
        last = history[-1] if history else {}
        cells = [f"{last[key]:{spec}}" if key in last else "-" for key, spec in
                 (("top1", ".1f"), ("top1_first_view", ".1f"), ("b_y_final", ".3f"))]
        try:
            best = best_validation(history)
            cells.append(f"{best['top1']:.1f} ({best['update']})")
        except ValueError:  # no validation after update 0
            cells.append("-")
        print(f"| {label} | {meta['env_steps']} (update {meta['update']}) | "
              f"{meta['init']['kind']} | " + " | ".join(cells) + " |")
    unrecorded = [label for label, meta in runs if not meta["returns"]]
    if unrecorded:
        print(f"no training returns recorded in {', '.join(unrecorded)} (a best checkpoint "
              "written before they were kept with it)")
    print(f"wrote {args.out}")
    return 0


def run_export(args: argparse.Namespace) -> int:
    """Export a policy checkpoint for shipping."""
    import torch

    from evar.agents.ppo import export_policy, read_policy
    from evar.fileio import check_not_source

    check_not_source(args.checkpoint, args.out)
    path = export_policy(args.checkpoint, args.out, half=not args.fp32)
    kept = [k.removeprefix("model.") for k, v in read_policy(path)[0].items()
            if not args.fp32 and v.dtype == torch.float32]
    note = f"; kept at fp32, beyond fp16's range: {', '.join(kept)}" if kept else ""
    print(f"wrote {path} ({path.stat().st_size / 1e6:.1f} MB, "
          f"{'fp32' if args.fp32 else 'fp16'}{note})")
    return 0
