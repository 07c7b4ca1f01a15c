"""Multi-process training under ``torchrun``: one process group set up from its environment."""

from __future__ import annotations

import os

import torch
import torch.distributed as dist


def rank_and_world() -> tuple[int, int]:
    """This process's rank and the number of processes (``WORLD_SIZE`` set by ``torchrun``;
    ``(0, 1)`` without it). Joins the process group once: nccl on a GPU, gloo on the CPU."""
    world = int(os.environ.get("WORLD_SIZE", "1"))
    if world > 1 and not dist.is_initialized():
        dist.init_process_group("nccl" if torch.cuda.is_available() else "gloo")
    return (dist.get_rank(), world) if world > 1 else (0, 1)
