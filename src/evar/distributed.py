"""Multi-process training under ``torchrun``: one process group set up from its environment."""

from __future__ import annotations

import datetime
import os

import torch.distributed as dist

COLLECTIVE_TIMEOUT = datetime.timedelta(hours=6)
"""How long a rank waits in a collective: long enough for rank 0's warm start (behaviour
cloning a look-ahead teacher on one core takes hours) before the first broadcast; a rank that
dies does not leave the others waiting, since ``torchrun`` then stops them all."""


def rank_and_world() -> tuple[int, int]:
    """This process's rank and the number of processes (``WORLD_SIZE`` set by ``torchrun``;
    ``(0, 1)`` without it). Joins the process group once, over gloo: evar's trainers keep
    their tensors on the CPU, also on a machine with a GPU."""
    world = int(os.environ.get("WORLD_SIZE", "1"))
    if world > 1 and not dist.is_initialized():
        dist.init_process_group("gloo", timeout=COLLECTIVE_TIMEOUT)
    return (dist.get_rank(), world) if world > 1 else (0, 1)
