"""``evar policy train``: train the paper's agent with PPO on a frozen recognizer's reward."""

from __future__ import annotations

import argparse
import os
from pathlib import Path

from evar.cli.parsing import positive_int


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
            "each new view), 'binary' 1 when its top class is right. The budget is the "
            "config's total_env_steps. Checkpoints OUT/last.safetensors atomically every "
            "checkpoint_every updates; --resume continues a killed run exactly (at the "
            "policy encoder's recorded precision: bf16 or fp32, EVAR_BF16). Logs to "
            "OUT/tensorboard and validates on a fixed val subset into OUT/history.json. "
            "Under torchrun each process collects its own rollouts and gradients are "
            "averaged (DD-PPO)."),
    )
    train.add_argument("--config", required=True, type=Path,
                       help="YAML config (configs/policy/default.yaml)")
    train.add_argument("--reward", choices=("uncertainty", "binary"),
                       help="override the config's reward")
    train.add_argument("--out", required=True, type=Path, help="run directory")
    train.add_argument("--resume", action="store_true",
                       help="continue the run in OUT (same config, except total_env_steps, "
                            "and the same encoder precision)")
    train.add_argument("--total-env-steps", type=positive_int,
                       help="override the config's budget")
    train.add_argument(
        "--init", choices=("none", "bc-fixation"), default="none",
        help="how a new run initialises the policy: 'none' (random, the paper's) or "
             "'bc-fixation': first behaviour-clone the fixation heuristic (roll it out on "
             "bc_episodes training-pool episodes, bc_epochs epochs of cross-entropy on its "
             "actions; a few minutes at the default config), checkpoint that with its "
             "record, then continue with PPO. A resumed run never repeats it")
    train.set_defaults(func=run_train)


def run_train(args: argparse.Namespace) -> int:
    """Train (or resume) a policy."""
    from evar.agents.ppo import load_ppo_config, train_policy, validation

    config = load_ppo_config(args.config, reward=args.reward,
                             total_env_steps=args.total_env_steps)
    result = train_policy(config, args.out, validate=validation(config), resume=args.resume,
                          init=args.init)
    if os.environ.get("RANK", "0") == "0":
        last = result["history"][-1] if result["history"] else {}
        print(f"{result['env_steps']} env steps in {result['updates']} updates; val top-1 "
              f"{last.get('top1', float('nan')):.1f} %; checkpoint "
              f"{args.out / 'last.safetensors'}")
    return 0
