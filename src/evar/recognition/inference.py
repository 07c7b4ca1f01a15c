"""Batch inference of a recognizer on uint8 frames: the one path that evaluation, the demo
and the filmstrips use.

:class:`Predictor` folds BatchNorm, switches to channels_last, to bf16 autocast where the CPU
has native bf16 (:mod:`evar.recognition.precision`; fp32 elsewhere) and, when asked,
compiles the network with ``torch.compile`` (Inductor with weight freezing: about 3x the eager
rate on a CPU with AMX, after a one-off compile of ~30 s per process). Compiled inference runs
fixed-size batches (the last one padded) so that the graph compiles once. With
``device="cuda"`` it runs on the GPU (bf16 autocast where the GPU supports it).
"""

from __future__ import annotations

import os
import shutil
import sysconfig
import warnings
from pathlib import Path
from typing import Literal

import numpy as np
import torch
from torch._inductor import config as inductor_config

from evar.devices import torch_device
from evar.errors import ConfigError
from evar.evidence import projected_probability
from evar.recognition.model import QueryBoxRecognizer, RecognizerOutput
from evar.recognition.precision import default_bf16_on, isolate_kernel_cache

CompileMode = Literal["auto", "on", "off"]
COMPILE_MODES: tuple[str, ...] = ("auto", "on", "off")
COMPILE_ENV = "EVAR_COMPILE"


def compile_mode_default() -> str:
    """``$EVAR_COMPILE`` if set (``auto``, ``on`` or ``off``), else ``auto``."""
    mode = os.environ.get(COMPILE_ENV, "auto").strip().lower()
    if mode not in COMPILE_MODES:
        raise ConfigError(f"{COMPILE_ENV}={mode!r}: expected one of {', '.join(COMPILE_MODES)}")
    return mode


def resolve_compile(mode: str) -> bool:
    """Whether to compile: ``on``/``off`` as said; ``auto`` when a C++ compiler is on PATH and
    Python's headers are installed (Inductor builds C++ kernels on the CPU)."""
    if mode not in COMPILE_MODES:
        raise ConfigError(f"compile mode {mode!r}: expected one of {', '.join(COMPILE_MODES)}")
    if mode == "auto":
        headers = Path(sysconfig.get_paths()["include"]) / "Python.h"
        return headers.is_file() and any(shutil.which(name)
                                         for name in ("g++", "c++", "clang++"))
    return mode == "on"


class Predictor:
    """Opinions of one recognizer for batches of uint8 images [N, H, W, 3] and boxes [N, 4].

    Runs a :meth:`~QueryBoxRecognizer.fused` copy (``model`` itself is left as it is, unless
    it is fused already) on ``device`` (``cpu`` or ``cuda``); ``bf16`` defaults to what the
    device runs natively. With ``compile="auto"`` a compilation that fails (on the first
    batch) falls back to eager with one warning; errors after that are raised.
    """

    def __init__(self, model: QueryBoxRecognizer, *, batch_size: int = 32,
                 channels_last: bool = True, bf16: bool | None = None,
                 compile: CompileMode | str = "off",
                 device: str | torch.device = "cpu") -> None:
        if batch_size < 1:
            raise ConfigError(f"batch_size must be >= 1, got {batch_size}")
        self.device = torch_device(device)
        self.head = model.config.head
        self.num_classes = model.config.num_classes
        self.batch_size = batch_size
        self.channels_last = channels_last
        self.bf16 = default_bf16_on(self.device) if bf16 is None else bf16
        self._strict = compile == "on"
        net = model if model.is_fused else model.fused()  # BatchNorm folded: ~1.4x faster
        net = net.to(self.device)
        self._eager = net.to(memory_format=torch.channels_last) if channels_last else net
        # weights are frozen into the graph (oneDNN prepacks them): read by Dynamo from the
        # global Inductor config at trace time, so it is patched around each call
        compiled = resolve_compile(compile)
        if compiled:
            isolate_kernel_cache()
        self._compiled = torch.compile(self._eager, dynamic=False) if compiled else None
        self._verified = False  # set once a compiled batch has run

    @property
    def compiled(self) -> bool:
        """Whether batches go through the compiled graph."""
        return self._compiled is not None

    @torch.no_grad()
    def __call__(self, images: np.ndarray, boxes: np.ndarray) -> dict[str, np.ndarray]:
        """``belief`` [N, K], ``uncertainty`` [N], ``probability`` [N, K] (evidential: the
        projected probability b + u / K = alpha / S, whatever the prior weight; softmax: the
        softmax) and ``error_score`` [N] (evidential: u; softmax:
        one minus the top probability), all float32."""
        if len(images) != len(boxes):
            raise ValueError(f"{len(images)} images but {len(boxes)} boxes")
        if len(images) == 0:
            empty = np.zeros((0, self.num_classes), np.float32)
            return {"belief": empty, "uncertainty": np.zeros(0, np.float32),
                    "probability": empty.copy(), "error_score": np.zeros(0, np.float32)}
        parts: dict[str, list[np.ndarray]] = {"belief": [], "uncertainty": [], "probability": []}
        for start in range(0, len(images), self.batch_size):
            x = torch.from_numpy(np.ascontiguousarray(images[start:start + self.batch_size]))
            b = torch.from_numpy(np.asarray(boxes[start:start + self.batch_size], np.float32))
            x, b = x.to(self.device), b.to(self.device)
            out = self._forward(x.permute(0, 3, 1, 2).float() / 255.0, b)
            belief, uncertainty = out.belief.float().cpu(), out.uncertainty.float().cpu()
            probability = (projected_probability(belief, uncertainty)
                           if out.evidence is not None else belief)
            parts["belief"].append(belief.numpy())
            parts["uncertainty"].append(uncertainty.numpy())
            parts["probability"].append(probability.numpy())
        result = {k: np.concatenate(v) for k, v in parts.items()}
        if self.head == "softmax":
            result["error_score"] = 1.0 - result["probability"].max(axis=1)
        else:
            result["error_score"] = result["uncertainty"]
        return result

    def _forward(self, x: torch.Tensor, boxes: torch.Tensor) -> RecognizerOutput:
        count = len(x)
        if self._compiled is not None and count < self.batch_size:  # one static shape
            pad = self.batch_size - count
            x = torch.cat([x, x[-1:].expand(pad, -1, -1, -1)])
            boxes = torch.cat([boxes, boxes[-1:].expand(pad, -1)])
        if self.channels_last:
            x = x.contiguous(memory_format=torch.channels_last)
        with torch.autocast(self.device.type, dtype=torch.bfloat16, enabled=self.bf16):
            out = self._run(x, boxes)
        evidence = None if out.evidence is None else out.evidence[:count]
        return RecognizerOutput(out.logits[:count], evidence, out.belief[:count],
                                out.uncertainty[:count])

    def _run(self, x: torch.Tensor, boxes: torch.Tensor) -> RecognizerOutput:
        if self._compiled is None:
            return self._eager(x, boxes)
        try:
            with inductor_config.patch(freezing=True):
                out = self._compiled(x, boxes)
        except ValueError:  # bad input (NaN, shapes): the model's own message
            raise
        except Exception as error:  # a compiler failure on the first batch: eager is exact
            if self._strict or self._verified:
                raise
            warnings.warn(f"torch.compile failed ({type(error).__name__}: {error}); running "
                          "eager", RuntimeWarning, stacklevel=3)
            self._compiled = None
            return self._eager(x, boxes)
        self._verified = True
        return out


def predict(model: QueryBoxRecognizer, images: np.ndarray, boxes: np.ndarray, *,
            batch_size: int = 32, channels_last: bool = True, bf16: bool | None = None
            ) -> dict[str, np.ndarray]:
    """One-off eager :class:`Predictor` call (see its ``__call__`` for the outputs)."""
    return Predictor(model, batch_size=batch_size, channels_last=channels_last,
                     bf16=bf16)(images, boxes)
