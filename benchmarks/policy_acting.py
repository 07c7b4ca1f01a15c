"""How a policy acts in evaluation (docs/RESULTS.md, "The learned policy").

For each policy checkpoint: val top-1 of the ds-fused answer at T on the first N val
episodes (seed 0, the config's recognizer) with the policy acting greedily and sampling, the
evidence for evaluating learned agents greedily. With ``--same-actions A B``: the share of
steps, and of episodes, where two checkpoints (e.g. a run and its fp16 export) take the same
greedy action on those episodes; exit status 1 if they agree on fewer than
``--min-agreement`` percent of the steps (default 100: all).

    python benchmarks/policy_acting.py --episodes 100 runs/policy/bc-uncertainty/last.safetensors
    python benchmarks/policy_acting.py --same-actions runs/policy/bc-uncertainty/last.safetensors \
        checkpoints/policy-uncertainty.safetensors
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
from pathlib import Path

from evar.errors import EvarError


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("checkpoints", nargs="*", type=Path, help="policy checkpoints")
    parser.add_argument("--episodes", type=int, default=100, help="first N val episodes")
    parser.add_argument("--config", default="configs/policy/default.yaml",
                        help="policy config (its recognizer and val split)")
    parser.add_argument("--same-actions", nargs=2, type=Path, metavar=("A", "B"),
                        help="compare two checkpoints' greedy actions")
    parser.add_argument("--min-agreement", type=float, default=100.0, metavar="PCT",
                        help="with --same-actions, exit 1 if fewer steps agree (default 100)")
    args = parser.parse_args(argv)
    from evar.agents.learned import OursAgent
    from evar.agents.loop import run_episodes
    from evar.agents.ppo import load_policy, load_ppo_config, validation
    from evar.data import episodes_path
    from evar.world.episodes.records import load_episodes

    try:
        config = dataclasses.replace(load_ppo_config(args.config), val_limit=args.episodes)
        for path in args.checkpoints:
            net = load_policy(path)[0]
            for greedy in (True, False):
                top1 = validation(config, greedy=greedy)(net)["top1"]
                print(f"{path}: {'greedy' if greedy else 'sampled'} val top-1 {top1:.1f} % "
                      f"({args.episodes} episodes)")
        if args.same_actions:
            episodes = load_episodes(episodes_path(config.val_episodes))[:args.episodes]
            a, b = (run_episodes(episodes, OursAgent(p), height=config.height,
                                 width=config.width, seed=0).actions
                    for p in args.same_actions)
            print(f"same greedy action at {100 * (a == b).mean():.1f} % of steps, "
                  f"{100 * (a == b).all(1).mean():.1f} % of episodes wholly identical")
            if 100 * (a == b).mean() < args.min_agreement:
                return 1
    except EvarError as error:
        print(f"error: {error}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
