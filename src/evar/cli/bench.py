"""``evar bench ...``: throughput benchmarks."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from evar.cli.parsing import (
    add_compile_argument,
    compile_mode,
    int_list,
    nonnegative_int,
    positive_float,
    positive_int,
)
from evar.devices import DEVICES
from evar.evidence import FUSION_RULES
from evar.fileio import atomic_write_json, check_output_file


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    """Register ``evar bench`` and its subcommands."""
    bench = subparsers.add_parser(
        "bench", help="measure throughput (fusion, world, recognizer, policy)",
        description="Throughput benchmarks. Each prints a table and, with --json, writes it.",
    )
    kinds = bench.add_subparsers(dest="bench_kind", metavar="KIND", required=True)
    fusion = kinds.add_parser(
        "fusion", help="fused opinions per second vs a plain elementwise kernel",
        description=(
            "Fuse T per-step opinions over K classes for several batch sizes and report fused "
            "opinions per second, next to the throughput of a plain torch elementwise kernel "
            "over the same bytes in the same run (ratio = fusion time / kernel time)."
        ),
    )
    fusion.add_argument("--rule", default="ds", choices=sorted(FUSION_RULES),
                        help="fusion rule to time (default: ds)")
    fusion.add_argument("--batches", type=int_list, default=[1, 1_000, 1_000_000],
                        help="comma-separated batch sizes (default: 1,1000,1000000)")
    fusion.add_argument("--steps", type=positive_int, default=10,
                        help="steps T per episode (default 10)")
    fusion.add_argument("--classes", type=positive_int, default=27, help="classes K (default 27)")
    fusion.add_argument("--min-time", type=positive_float, default=0.5,
                        help="seconds to spend timing each case (default 0.5)")
    fusion.add_argument("--json", metavar="PATH", help="write the results as JSON to PATH")
    fusion.set_defaults(func=run_fusion)
    world = kinds.add_parser(
        "world", help="apartment builds, env steps, training resets and render throughput",
        description=(
            "Build apartments and time them; sample episodes in one apartment and step the env "
            "through them with random actions (env_steps_per_s, one process and an "
            "AsyncVectorEnv of 2); in the same run, render every observation the env made with "
            "our renderer alone (RGB + the target's visible mask: render_fps) and the same "
            "poses with a bare mujoco.Renderer doing RGB + segmentation renders "
            "(render_ceiling_per_s); and time consecutive resets of the training env "
            "(train_resets_per_s, apartment builds included)."),
    )
    world.add_argument("--height", type=positive_int, default=256,
                       help="image height (default 256)")
    world.add_argument("--width", type=positive_int, default=320, help="image width (default 320)")
    world.add_argument("--seed", type=nonnegative_int, default=2,
                       help="apartment seed (default 2: train-00002, six rooms, about the size "
                            "of the prototype apartment the world was designed on; the JSON "
                            "records its objects and geoms)")
    world.add_argument("--apartments", type=positive_int, default=5,
                       help="apartments to build for the build time (default 5)")
    world.add_argument("--episodes", type=positive_int, default=20,
                       help="episodes to sample and step through (10 renders each; default 20)")
    world.add_argument("--resets", type=positive_int, default=200,
                       help="training-env resets to time (default 200)")
    world.add_argument("--motion-episodes", type=positive_int, default=300,
                       help="first test episodes over which the fixation agent's blocked "
                            "moves and identical frames are counted (default 300)")
    world.add_argument("--json", metavar="PATH", help="write the results as JSON to PATH")
    world.set_defaults(func=run_world)
    policy = kinds.add_parser(
        "policy", help="PPO env-steps/s (1 and 2 processes), learner vs sb3-contrib",
        description=(
            "Env-steps per second of the whole PPO training loop (collection, the "
            "recognizer's reward and updates) with 1 and 2 processes, and of the learner "
            "alone (a zero reward instead of the recognizer) beside sb3-contrib's "
            "RecurrentPPO (MultiInputLstmPolicy) on the same environment, number of "
            "environments, rollout length and input size: with its default network and "
            "with the paper's encoder and one shared recurrent layer (needs the dev "
            "extra)."),
    )
    policy.add_argument("--config", type=Path, default=Path("configs/policy/default.yaml"),
                        help="policy config (default configs/policy/default.yaml: the shipped "
                             "one unless that path exists here)")
    policy.add_argument("--updates", type=positive_int, default=8,
                        help="timed updates per measurement, after a warm-up one (default 8)")
    policy.add_argument("--one-process", action="store_true",
                        help="skip the 2-process measurement")
    policy.add_argument("--json", metavar="PATH", help="write the results as JSON to PATH")
    policy.set_defaults(func=run_policy)
    recognizer = kinds.add_parser(
        "recognizer", help="recognizer images/s (inference, training) vs plain torchvision",
        description=(
            "Images per second of the query-box recognizer for inference (batch 1 and 32, "
            "through evar's predictor on uint8 frames; eager and, with --compile, compiled) "
            "and a training step, at the default (ResNet-18, 256x320) and paper (ResNet-50, "
            "640x800) profiles, next to the plain torchvision ResNet on the same input."),
    )
    recognizer.add_argument("--profiles", default="default,paper",
                            help="comma-separated: default, paper (default both)")
    recognizer.add_argument("--fp32", action="store_true",
                            help="plain fp32 (default: channels_last + bf16 autocast where the "
                                 "CPU (or GPU) has native bf16, else fp32; $EVAR_BF16=on|off "
                                 "forces on the CPU)")
    recognizer.add_argument("--repeats", type=positive_int, default=3,
                            help="timed repeats (default 3)")
    recognizer.add_argument("--device", choices=DEVICES, default="cpu",
                            help="where the networks run (default cpu; cuda: the current GPU, "
                                 "to check the paper profile there)")
    add_compile_argument(recognizer)
    recognizer.add_argument("--json", metavar="PATH", help="write the results as JSON to PATH")
    recognizer.set_defaults(func=run_recognizer)


def _publish(args: argparse.Namespace, result: dict[str, Any], table: str) -> int:
    """Print a benchmark's table and, with ``--json``, write its result (atomically)."""
    print(table)
    if args.json:
        print(f"wrote {atomic_write_json(args.json, result)}")
    return 0


def run_fusion(args: argparse.Namespace) -> int:
    """Run the fusion benchmark and print its table."""
    if args.json:
        check_output_file(args.json)  # before the work
    from evar.bench.fusion import bench_fusion, format_fusion

    result = bench_fusion(rule=args.rule, batches=args.batches, steps=args.steps,
                          num_classes=args.classes, min_total_s=args.min_time)
    return _publish(args, result, format_fusion(result))


def run_world(args: argparse.Namespace) -> int:
    """Run the world benchmark and print its summary."""
    if args.json:
        check_output_file(args.json)  # before the work
    from evar.bench.world import bench_world, format_world

    result = bench_world(seed=args.seed, height=args.height, width=args.width,
                         episodes=args.episodes, apartments=args.apartments,
                         resets=args.resets, motion_episodes=args.motion_episodes)
    return _publish(args, result, format_world(result))


def run_recognizer(args: argparse.Namespace) -> int:
    """Run the recognizer benchmark."""
    if args.json:
        check_output_file(args.json)  # before the work

    from evar.bench.recognizer import PROFILES, bench_recognizer, format_recognizer
    from evar.devices import torch_device
    from evar.errors import UnknownNameError
    from evar.recognition.inference import resolve_compile

    profiles = [p for p in args.profiles.split(",") if p]
    for name in profiles:
        if name not in PROFILES:
            raise UnknownNameError("profile", name, list(PROFILES))
    from evar.recognition.precision import default_bf16_on

    native = default_bf16_on(torch_device(args.device))
    result = bench_recognizer(profiles, repeats=args.repeats,
                              fast=False if args.fp32 else native,
                              compile=resolve_compile(compile_mode(args)), device=args.device)
    return _publish(args, result, format_recognizer(result))


def run_policy(args: argparse.Namespace) -> int:
    """Run the policy benchmark."""
    if args.json:
        check_output_file(args.json)  # before the work
    from evar.agents.ppo import load_ppo_config
    from evar.bench.policy import bench_policy, format_policy

    result = bench_policy(load_ppo_config(args.config), updates=args.updates,
                          two_processes=not args.one_process)
    return _publish(args, result, format_policy(result))

