"""How closely behaviour cloning fits the fixation heuristic (docs/RESULTS.md, "The learned
policy"; the cloning settings of configs/policy/default.yaml).

Rolls fixation over training-pool episodes (the first ``--episodes`` to clone, the next
``--held`` held out), clones a fresh policy network for ``--epochs`` epochs at ``--lr`` on
minibatches of ``--batch`` episodes, and every ``--every`` epochs prints the share of steps
where the network's most likely action is fixation's, on the cloned and the held-out
episodes, split by whether the query box was off-centre (beyond fixation's tolerance: the
heuristic then turns or tilts towards it, a rule of the box alone) or centred (it walks, or
looks around when blocked; "stuck" is that last case alone).

    python benchmarks/imitation_fit.py --lr 3e-4 --batch 16 --json runs/imitation-fit-3e-4.json
    python benchmarks/imitation_fit.py --lr 2e-3 --batch 8 --json runs/imitation-fit-2e-3.json
    python benchmarks/imitation_fit.py --lr 2e-3 --batch 8 --frame-change \
        --json runs/imitation-fit-2e-3-change.json
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path
from typing import Any

import torch

from evar.agents.heuristics import FixationAgent
from evar.agents.imitation import (
    Demonstrations,
    behaviour_clone,
    demonstrations,
    training_episodes,
)
from evar.agents.policy_net import PolicyConfig, PolicyNetwork, mask_extent
from evar.errors import EvarError
from evar.fileio import atomic_write_json
from evar.task import MOVE_FORWARD


@torch.no_grad()
def agreement(net: PolicyNetwork, demos: Demonstrations) -> dict[str, float]:
    """Shares of steps whose most likely action is the heuristic's: all, box off-centre,
    box centred, and stuck (centred, yet the heuristic looks around instead of walking:
    an earlier forward move barely changed its view)."""
    net.eval()
    images, previous, start = demos.batch(torch.arange(len(demos)))
    logits, _, _ = net(images, previous, net.initial_hidden(len(demos)), start)
    hits = logits.argmax(-1).T == demos.labels
    extent = mask_extent(demos.masks.flatten(0, 1).float()).view(*demos.labels.shape, 4)
    tol_x, tol_y = FixationAgent().tolerance
    off = (extent[..., 0].abs() > tol_x) | (extent[..., 1].abs() > tol_y)
    stuck = ~off & (demos.labels != MOVE_FORWARD)  # centred, yet fixation does not walk
    return {"all": float(hits.float().mean()), "off_centre": float(hits[off].float().mean()),
            "centred": float(hits[~off].float().mean()), "off_centre_share":
            float(off.float().mean()), "stuck": float(hits[stuck].float().mean()),
            "stuck_share": float(stuck.float().mean())}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--episodes", type=int, default=400, help="cloned episodes (400)")
    parser.add_argument("--held", type=int, default=200, help="held-out episodes (200)")
    parser.add_argument("--epochs", type=int, default=20, help="epochs (20)")
    parser.add_argument("--every", type=int, default=5, help="report every N epochs (5)")
    parser.add_argument("--lr", type=float, default=3e-4, help="Adam learning rate (3e-4)")
    parser.add_argument("--batch", type=int, default=16, help="episodes per minibatch (16)")
    parser.add_argument("--box-features", action="store_true",
                        help="the network with PolicyConfig.box_features")
    parser.add_argument("--frame-change", action="store_true",
                        help="the network with PolicyConfig.frame_change")
    parser.add_argument("--seed", type=int, default=1, help="episode order and init (1)")
    parser.add_argument("--json", type=Path, help="write the curve here")
    args = parser.parse_args(argv)
    try:
        if min(args.episodes, args.held, args.epochs, args.every, args.batch) < 1:
            raise EvarError("--episodes, --held, --epochs, --every and --batch must be >= 1")
        torch.manual_seed(0)
        net = PolicyNetwork(PolicyConfig(box_features=args.box_features,
                                         frame_change=args.frame_change))
        chosen = training_episodes(args.episodes + args.held, args.seed)
        began = time.perf_counter()
        cloned = demonstrations(chosen[:args.episodes], net, height=256, width=320)
        held = demonstrations(chosen[args.episodes:], net, height=256, width=320)
    except EvarError as error:
        print(f"error: {error}", file=sys.stderr)
        return 2
    curve: list[dict[str, Any]] = []
    for done in range(args.every, args.epochs + 1, args.every):
        behaviour_clone(net, cloned, epochs=args.every, batch_episodes=args.batch, lr=args.lr,
                        eps=5e-5, seed=done // args.every - 1)
        point = {"epochs": done, "cloned": agreement(net, cloned),
                 "held_out": agreement(net, held),
                 "seconds": round(time.perf_counter() - began, 1)}
        curve.append(point)
        print(f"epoch {done:3d}  agreement cloned {point['cloned']['all']:.3f} "
              f"(off-centre {point['cloned']['off_centre']:.3f})  held-out "
              f"{point['held_out']['all']:.3f} (off-centre "
              f"{point['held_out']['off_centre']:.3f}, stuck {point['held_out']['stuck']:.3f})",
              flush=True)
    if args.json:
        atomic_write_json(args.json, {"lr": args.lr, "batch_episodes": args.batch,
                                      "box_features": args.box_features,
                                      "frame_change": args.frame_change,
                                      "episodes": args.episodes, "held_out": args.held,
                                      "seed": args.seed, "curve": curve})
    return 0


if __name__ == "__main__":
    sys.exit(main())
