"""Where the PPO learner's time goes (docs/RESULTS.md, "Speed of the training loop").

The learner as `evar bench policy` times it (in-process environments, a zero reward instead
of the recognizer): a few collect + update rounds timed, then one update and one collection
under ``torch.profiler``, each printed as a table of the operators by their own CPU time.

    python benchmarks/learner_profile.py [--config configs/policy/default.yaml]
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
import time

import torch
from torch.profiler import ProfilerActivity, profile

from evar.agents.ppo import collect, load_ppo_config, ppo_update, walk_seeds
from evar.bench.machine import cpu_model
from evar.bench.policy import learner
from evar.errors import EvarError


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--config", default="configs/policy/default.yaml")
    parser.add_argument("--updates", type=int, default=4, help="timed rounds (default 4)")
    parser.add_argument("--rows", type=int, default=20, help="operators per table")
    args = parser.parse_args(argv)
    try:
        config = dataclasses.replace(load_ppo_config(args.config), vector="sync")
    except EvarError as error:
        print(f"error: {error}", file=sys.stderr)
        return 2
    env, net, optimizer = learner(config, learner_only=True)
    try:
        rollout = collect(env, net, config, seed=0, restart=(walk_seeds(config, 0), 0))
        ppo_update(net, optimizer, rollout, config, 0, 1)  # warm-up
        collecting = updating = 0.0
        for update in range(1, args.updates + 1):
            start = time.perf_counter()
            rollout = collect(env, net, config, seed=update)
            collected = time.perf_counter()
            ppo_update(net, optimizer, rollout, config, update, 1)
            collecting += collected - start
            updating += time.perf_counter() - collected
        steps = config.steps_per_update * args.updates
        print(f"{cpu_model()}, {torch.get_num_threads()} threads: collection "
              f"{collecting / args.updates:.3f} s and update {updating / args.updates:.3f} s "
              f"per update of {config.steps_per_update} steps, "
              f"{steps / (collecting + updating):.1f} env-steps/s")
        for what, work in (("update", lambda: ppo_update(net, optimizer, rollout, config,
                                                         args.updates + 1, 1)),
                           ("collection", lambda: collect(env, net, config, seed=999))):
            with profile(activities=[ProfilerActivity.CPU]) as profiler:
                work()
            print(f"\none {what}:")
            print(profiler.key_averages().table(sort_by="self_cpu_time_total",
                                                row_limit=args.rows))
    finally:
        env.close()
    return 0


if __name__ == "__main__":
    sys.exit(main())
