"""Training configuration: a frozen dataclass, read from YAML at the edge."""

from __future__ import annotations

from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

from evar.configfile import load_yaml_config
from evar.errors import ConfigError, UnknownNameError, check_field_types, require_fields
from evar.evidence import EDL_FITS
from evar.recognition.model import BACKBONES, HEADS, INPUTS
from evar.recognition.precision import default_bf16


@dataclass(frozen=True)
class TrainConfig:
    """How to train a recognizer (the paper's optimiser by default).

    Attributes:
        data: shard directory made by ``evar recognizer collect``.
        max_shards: train on its first N shards only (0: all).
        val_episodes: episodes whose first views give the validation accuracy.
        val_limit: validate on the first N of them.
        backbone: ``resnet18`` or ``resnet50``.
        head: ``evidential`` (EDL loss with annealed KL) or ``softmax`` (cross-entropy).
        backbone_weights: optional local ImageNet state dict (then stages 1-3 are frozen).
        input, crop_size, crop_context, crop_min: ``full`` frame or a ``crop`` around the
            query box (see :class:`~evar.recognition.model.RecognizerConfig`).
        iterations: optimiser steps.
        time_budget_min: stop (with a checkpoint) once the run, resumes included, has
            trained this many minutes; None: no limit.
        batch_size: images per step (paper: 30).
        lr, momentum, weight_decay: SGD (paper: 0.005, 0.9, 5e-4).
        lr_step, lr_gamma: StepLR every ``lr_step`` iterations by ``lr_gamma`` (5000, 0.9).
        kl_annealing_steps: iterations until the KL weight reaches ``kl_weight``.
        edl_fit: the evidential head's fit term: ``log`` (``log S - log alpha_y``, the log
            form of Sensoy et al.; with the defaults below, the paper's loss, Eq. 6-8) or
            ``redl`` (R-EDL, Chen et al. 2024: squared error of the projected probability
            ``(e + lambda) / (sum e + lambda K)``, no variance term).
        kl_weight: the KL term's weight once annealed (1: the paper; 0: no KL term).
        prior_weight: the Dirichlet prior weight per class ``lambda`` (``alpha = e + lambda``;
            1: the paper; R-EDL's relaxation uses another). The model is built with it, so
            the checkpoint's ``model_config`` records it and inference gives
            ``u = lambda K / S``.
        zero_evidence_correction: add ``-nu * z_y`` (``nu = lambda K / S`` detached, ``z_y``
            the true class's logit) to the loss: Pandey & Yu (ICML 2023), a gradient in the
            zero-evidence regions of the activation.
        evidence_clamp: logits are clamped from above at ``evidence_clamp`` before ``exp``
            (no lower clamp: docs/RESULTS.md).
        hflip, box_jitter, color_jitter: augmentation (flip chance; box scale/shift as a
            fraction of its size; brightness/contrast amplitude).
        hue_jitter, saturation_jitter: colour augmentation against the test split's held-out
            palettes (each image's hue rotated by up to this fraction of the colour circle,
            at most 0.5; its saturation scaled by 1 +- up to this); 0: off, the paper's.
        eval_every, checkpoint_every, log_every: in iterations.
        checkpoint_minutes: also checkpoint once this many minutes of wall clock passed
            since the last checkpoint (a slow CPU loses at most that much to a kill; the
            batches depend only on the iteration, so the trajectory is the same).
        channels_last: the channels-last memory format (faster on every CPU measured).
        bf16: bf16 autocast on the forward pass; None (the default): where the CPU computes
            bf16 natively (AMX, AVX512-BF16; :func:`~evar.recognition.precision.default_bf16`,
            so ``$EVAR_BF16`` overrides it), fp32 elsewhere, where emulated bf16 trained 11x
            slower (an AVX2 AMD EPYC core: 130 s against 12 s per batch of 30 at 256x320).
        threads: torch threads (0: torch's default).
        seed: data order, augmentation and initialisation.
    """

    data: str = "runs/frames-256x320"
    max_shards: int = 0
    val_episodes: str = "data/episodes/val.json.gz"
    val_limit: int = 1000
    backbone: str = "resnet18"
    head: str = "evidential"
    backbone_weights: str | None = None
    input: str = "full"
    crop_size: int = 128
    crop_context: float = 2.0
    crop_min: float = 48.0
    iterations: int = 12000
    time_budget_min: float | None = None
    batch_size: int = 30
    lr: float = 0.005
    momentum: float = 0.9
    weight_decay: float = 5e-4
    lr_step: int = 5000
    lr_gamma: float = 0.9
    kl_annealing_steps: int = 2000
    edl_fit: str = "log"
    kl_weight: float = 1.0
    prior_weight: float = 1.0
    zero_evidence_correction: bool = False
    evidence_clamp: float = 10.0
    hflip: float = 0.5
    box_jitter: float = 0.1
    color_jitter: float = 0.2
    hue_jitter: float = 0.0
    saturation_jitter: float = 0.0
    eval_every: int = 1000
    checkpoint_every: int = 250
    checkpoint_minutes: float = 10.0
    log_every: int = 20
    channels_last: bool = True
    bf16: bool | None = None
    threads: int = 0
    seed: int = 0

    def __post_init__(self) -> None:
        check_field_types(self)
        if self.backbone not in BACKBONES:
            raise ConfigError(f"backbone must be one of {', '.join(BACKBONES)}, got "
                              f"{self.backbone!r}")
        if self.input not in INPUTS:
            raise ConfigError(f"input must be one of {', '.join(INPUTS)}, got {self.input!r}")
        if self.head not in HEADS:
            raise ConfigError(f"head must be one of {', '.join(HEADS)}, got {self.head!r}")
        require_fields(self, ("iterations", "batch_size", "lr_step", "kl_annealing_steps",
                              "eval_every", "checkpoint_every", "log_every", "val_limit"),
                       at_least=1)
        require_fields(self, ("lr", "lr_gamma", "evidence_clamp", "prior_weight",
                              "checkpoint_minutes"))
        if self.edl_fit not in EDL_FITS:
            raise UnknownNameError("edl_fit", self.edl_fit, EDL_FITS)
        if self.kl_weight < 0:
            raise ConfigError(f"kl_weight must be >= 0, got {self.kl_weight}")
        require_fields(self, ("max_shards",), at_least=0)
        if not 0 <= self.hflip <= 1 or self.box_jitter < 0 or self.color_jitter < 0:
            raise ConfigError("hflip must be in [0, 1]; box_jitter and color_jitter >= 0")
        if not 0 <= self.hue_jitter <= 0.5 or not 0 <= self.saturation_jitter <= 1:
            raise ConfigError(f"hue_jitter must be in [0, 0.5] and saturation_jitter in [0, 1], "
                              f"got {self.hue_jitter} and {self.saturation_jitter}")
        if not 0 <= self.momentum < 1 or self.weight_decay < 0:
            raise ConfigError(f"momentum must be in [0, 1) and weight_decay >= 0, got "
                              f"{self.momentum} and {self.weight_decay}")
        if self.threads < 0 or self.seed < 0:
            raise ConfigError(f"threads and seed must be >= 0, got {self.threads} and "
                              f"{self.seed}")
        if self.time_budget_min is not None and not self.time_budget_min > 0:  # NaN too
            raise ConfigError(f"time_budget_min must be > 0, got {self.time_budget_min}")

    def with_precision(self) -> TrainConfig:
        """This config with ``bf16`` decided: an unset one becomes
        :func:`~evar.recognition.precision.default_bf16` (native bf16 on this CPU)."""
        return self if self.bf16 is not None else replace(self, bf16=default_bf16())


def load_train_config(path: str | Path, **overrides: Any) -> TrainConfig:
    """Read a YAML file into a :class:`TrainConfig` (see :func:`load_yaml_config`)."""
    return load_yaml_config(path, TrainConfig, **overrides)
