"""The check for a machine with a CUDA GPU, prepared to run in a few minutes (nothing depends on
it; evar trains and evaluates on the CPU).

1. The predictor on the GPU agrees with the CPU on the same frames (beliefs within 1e-3, fp32).
2. ``evar bench recognizer`` on the GPU for the default (ResNet-18, 256x320) and the paper's
   (ResNet-50, 640x800) profile, eager, bf16 where the GPU has it; and the default profile on
   the same machine's CPU, the baseline of the same run.
3. torch.distributed over nccl with one rank: a CUDA tensor all-reduced and broadcast.

It needs torch, torchvision, numpy and tqdm, not MuJoCo or gymnasium (it imports only the
recognition layer), so it runs from a checkout with ``PYTHONPATH=src``::

    PYTHONPATH=src python3 benchmarks/device_check.py --json OUT.json

Exits 1 if a check fails, 2 without a CUDA GPU.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np
import torch
import torch.distributed as dist

from evar.bench.recognizer import bench_recognizer, format_recognizer
from evar.recognition.inference import Predictor
from evar.recognition.model import build_recognizer
from evar.recognition.precision import default_bf16_on


def predictor_agrees(tolerance: float = 1e-3) -> dict[str, Any]:
    """The largest belief and uncertainty difference between CPU and GPU inference (fp32)."""
    torch.manual_seed(0)
    model = build_recognizer().eval()
    rng = np.random.default_rng(0)
    frames = rng.integers(0, 256, (8, 256, 320, 3), dtype=np.uint8)
    boxes = np.array([[40, 30, 200, 220]] * 8, np.float32) + rng.uniform(0, 20, (8, 4))
    cpu = Predictor(model, batch_size=8, bf16=False)(frames, boxes)
    gpu = Predictor(model, batch_size=8, bf16=False, device="cuda")(frames, boxes)
    worst = max(float(np.abs(cpu[k] - gpu[k]).max()) for k in ("belief", "uncertainty"))
    return {"max_difference": worst, "tolerance": tolerance, "ok": worst <= tolerance}


def nccl_round_trip() -> dict[str, Any]:
    """All-reduce and broadcast a CUDA tensor in a one-rank nccl group."""
    os.environ.setdefault("MASTER_ADDR", "127.0.0.1")
    os.environ.setdefault("MASTER_PORT", "29511")
    dist.init_process_group("nccl", rank=0, world_size=1)
    try:
        tensor = torch.arange(4.0, device="cuda")
        dist.all_reduce(tensor)
        dist.broadcast(tensor, 0)
        torch.cuda.synchronize()
        ok = tensor.cpu().tolist() == [0.0, 1.0, 2.0, 3.0]
    finally:
        dist.destroy_process_group()
    return {"backend": "nccl", "ok": ok}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--json", type=Path, help="write the results as JSON here")
    parser.add_argument("--repeats", type=int, default=5, help="timed repeats (default 5)")
    args = parser.parse_args(argv)
    if not torch.cuda.is_available():
        print("no CUDA GPU visible to torch", file=sys.stderr)
        return 2
    began = time.perf_counter()
    result: dict[str, Any] = {"torch": torch.__version__, "gpu": torch.cuda.get_device_name(),
                              "predictor": predictor_agrees()}
    print(f"{result['gpu']}, torch {result['torch']}; predictor GPU vs CPU: "
          f"{result['predictor']['max_difference']:.2e}")
    bf16 = default_bf16_on(torch.device("cuda"))
    result["gpu_bench"] = bench_recognizer(("default", "paper"), repeats=args.repeats,
                                           fast=bf16, device="cuda")
    print(format_recognizer(result["gpu_bench"]))
    result["cpu_bench"] = bench_recognizer(("default",), repeats=args.repeats, fast=False)
    print(format_recognizer(result["cpu_bench"]))
    result["nccl"] = nccl_round_trip()
    print(f"nccl one-rank round trip: {'ok' if result['nccl']['ok'] else 'FAILED'}")
    result["seconds"] = round(time.perf_counter() - began, 1)
    if args.json:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(result, indent=2))
        print(f"wrote {args.json}")
    return 0 if result["predictor"]["ok"] and result["nccl"]["ok"] else 1


if __name__ == "__main__":
    sys.exit(main())
