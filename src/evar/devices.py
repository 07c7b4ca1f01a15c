"""Where tensors live: the CPU (every default) or a CUDA GPU.

evar trains and evaluates on the CPU. Inference (:class:`~evar.recognition.inference.
Predictor`) and ``evar bench recognizer`` also run on a CUDA GPU when asked (``device="cuda"``),
so that a machine with one can check the paper's profile (ResNet-50 at 640x800).
"""

from __future__ import annotations

import torch

from evar.errors import ConfigError

DEVICES: tuple[str, ...] = ("cpu", "cuda")


def torch_device(name: str | torch.device) -> torch.device:
    """The device ``name`` (``cpu`` or ``cuda``, the current GPU).

    Raises:
        ConfigError: for another name, or ``cuda`` where torch sees no CUDA GPU.
    """
    if isinstance(name, torch.device):
        name = name.type
    if name not in DEVICES:
        raise ConfigError(f"device must be one of {', '.join(DEVICES)}, got {name!r}")
    if name == "cuda" and not torch.cuda.is_available():
        raise ConfigError("device cuda: torch sees no CUDA GPU here (torch.cuda.is_available() "
                          "is False); use device cpu")
    return torch.device(name)


def synchronize(device: torch.device) -> None:
    """Wait for the device's queued work (a no-op on the CPU): before reading a clock."""
    if device.type == "cuda":
        torch.cuda.synchronize(device)
