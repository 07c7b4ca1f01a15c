"""Train a query-box recognizer on frame shards (``evar recognizer train``).

Reads top to bottom: set-up (config, distributed, data, model, optimiser), resume, then the
loop: batch by iteration index, augment, forward, loss, step, log, validate, checkpoint.
The batch and its augmentation depend only on ``(seed, iteration)``, so a run resumed from a
checkpoint continues exactly as if it had never stopped.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import asdict
from pathlib import Path
from typing import Any

import numpy as np
import torch
import torch.distributed as dist
import torch.nn.functional as F
from torch.utils.tensorboard import SummaryWriter
from tqdm import tqdm

from evar.distributed import rank_and_world
from evar.errors import ConfigError
from evar.evidence import edl_loss
from evar.fileio import atomic_write_json
from evar.interrupts import deferred_interrupts
from evar.recognition.checkpoint import read_checkpoint, restore_optimizer, save_checkpoint
from evar.recognition.config import TrainConfig
from evar.recognition.evaluate import evaluate_views
from evar.recognition.model import QueryBoxRecognizer, build_recognizer
from evar.recognition.shards import FrameSet, open_frames

LAST = "last.safetensors"


def augment(images: np.ndarray, boxes: np.ndarray, rng: np.random.Generator,
            config: TrainConfig, model: QueryBoxRecognizer | None = None
            ) -> tuple[torch.Tensor, torch.Tensor]:
    """Flip, colour-jitter (hue and saturation, then brightness and contrast) and box-jitter a
    batch, keeping boxes consistent with images.

    For a ``crop``-input ``model`` the frames are cut around the jittered boxes first
    (:meth:`~QueryBoxRecognizer.crop_frames`) and the crops are flipped and jittered: the same
    augmentation, without converting the rest of each frame. Pass the result to the model
    with ``cropped=True`` then.

    Args:
        images: uint8[B, H, W, 3]. boxes: float32[B, 4] xyxy pixels.

    Returns:
        float images [B, 3, H, W] (or crops) in [0, 1] and their boxes.
    """
    batch, height, width = images.shape[:3]
    flip = torch.from_numpy(rng.random(batch) < config.hflip)
    jitter = config.color_jitter
    gain = torch.from_numpy(1 + rng.uniform(-1, 1, (batch, 1, 1, 1)) * jitter) if jitter else None
    bias = torch.from_numpy(rng.uniform(-1, 1, (batch, 1, 1, 1)) * jitter / 2) if jitter else None
    noise = (torch.from_numpy(rng.uniform(-1, 1, (batch, 4)).astype(np.float32))
             if config.box_jitter else None)
    hue = (np.asarray(rng.uniform(-1, 1, batch)) * config.hue_jitter
           if config.hue_jitter else None)
    saturation = (1 + np.asarray(rng.uniform(-1, 1, batch)) * config.saturation_jitter
                  if config.saturation_jitter else None)
    b = torch.from_numpy(boxes.astype(np.float32).copy())
    if model is not None and model.config.input == "crop":
        if noise is not None:
            b = _jitter_boxes(b, noise, config.box_jitter, height, width)
        x, b = model.crop_frames(images, b)
        x, b = _flip(x, b, flip)
    else:
        x = torch.from_numpy(np.ascontiguousarray(images)).permute(0, 3, 1, 2).float() / 255.0
        x, b = _flip(x, b, flip)
        if noise is not None:
            b = _jitter_boxes(b, noise, config.box_jitter, height, width)
    if hue is not None or saturation is not None:
        x = shift_colours(x, hue, saturation)
    if gain is not None and bias is not None:
        mean = x.mean(dim=(1, 2, 3), keepdim=True)
        x = ((x - mean) * gain.float() + mean + bias.float()).clamp(0, 1)
    return x, b


LUMA = (0.213, 0.715, 0.072)
"""Red, green and blue weights of luminance in the colour matrices of :func:`shift_colours`
(W3C Filter Effects, ``hueRotate`` and ``saturate``)."""


def colour_matrices(hue: np.ndarray, saturation: np.ndarray) -> torch.Tensor:
    """[B, 3, 3] RGB matrices that scale saturation by ``saturation[b]`` and then rotate hue
    by ``hue[b]`` turns about the grey axis (W3C Filter Effects' ``saturate`` and
    ``hueRotate``); every row sums to 1, so greys stay grey."""
    w = torch.tensor(LUMA, dtype=torch.float64)
    grey = w.expand(3, 3)                      # each row: the luminance weights
    eye = torch.eye(3, dtype=torch.float64)
    angle = torch.from_numpy(np.asarray(hue, np.float64)) * 2 * np.pi
    cos, sin = angle.cos()[:, None, None], angle.sin()[:, None, None]
    rotate_sin = torch.tensor([[-0.213, -0.715, 0.928], [0.143, 0.140, -0.283],
                               [-0.787, 0.715, 0.072]], dtype=torch.float64)
    rotation = grey + cos * (eye - grey) + sin * rotate_sin
    s = torch.from_numpy(np.asarray(saturation, np.float64))[:, None, None]
    return (rotation @ (grey + s * (eye - grey))).float()


def shift_colours(x: torch.Tensor, hue: np.ndarray | None, saturation: np.ndarray | None
                  ) -> torch.Tensor:
    """Images [B, 3, H, W] in [0, 1] with each one's saturation scaled by ``saturation[b]``
    and its hue rotated by ``hue[b]`` (a fraction of the colour circle) by one colour matrix
    per image (:func:`colour_matrices`), clamped to [0, 1]. An apartment style is a
    palette, so this teaches colour-invariance."""
    batch = len(x)
    matrices = colour_matrices(np.zeros(batch) if hue is None else hue,
                               np.ones(batch) if saturation is None else saturation)
    return torch.einsum("bij,bjhw->bihw", matrices, x).clamp_(0, 1)


def _flip(x: torch.Tensor, b: torch.Tensor, flip: torch.Tensor
          ) -> tuple[torch.Tensor, torch.Tensor]:
    """Mirror the images where ``flip`` [B] holds, and their boxes with them."""
    if flip.any():
        width = x.shape[-1]
        x[flip] = x[flip].flip(-1)
        b[flip] = torch.stack([width - b[flip, 2], b[flip, 1], width - b[flip, 0], b[flip, 3]], 1)
    return x, b


def _jitter_boxes(b: torch.Tensor, noise: torch.Tensor, amount: float, height: int,
                  width: int) -> torch.Tensor:
    """Scale and shift each box by up to ``amount`` of its size, kept >= 1 px in the image."""
    size = torch.stack([b[:, 2] - b[:, 0], b[:, 3] - b[:, 1]], 1).repeat(1, 2)
    b = b + noise * size * amount / 2
    b = torch.stack([b[:, 0].clamp(0, width - 1), b[:, 1].clamp(0, height - 1),
                     b[:, 2].clamp(1, width), b[:, 3].clamp(1, height)], 1)
    b[:, 2] = torch.maximum(b[:, 2], b[:, 0] + 1)
    b[:, 3] = torch.maximum(b[:, 3], b[:, 1] + 1)
    return b


def batch_indices(seed: int, iteration: int, size: int, batch: int) -> np.ndarray:
    """The frames of iteration ``iteration``: a pure function of its arguments."""
    return np.random.default_rng([seed, iteration]).choice(size, batch, replace=size < batch)


def loss_fn(model: QueryBoxRecognizer, logits: torch.Tensor, labels: torch.Tensor,
            iteration: int, config: TrainConfig) -> torch.Tensor:
    """The config's EDL loss for the evidential head (with the model's own clamp and prior
    weight, so loss and opinions agree), cross-entropy for softmax."""
    if model.config.head == "softmax":
        return F.cross_entropy(logits, labels)
    return edl_loss(logits, labels, iteration, annealing_steps=config.kl_annealing_steps,
                    clamp=model.config.evidence_clamp, fit=config.edl_fit,
                    kl_weight=config.kl_weight, prior_weight=model.config.prior_weight,
                    zero_evidence_correction=config.zero_evidence_correction)


def build_training(config: TrainConfig) -> tuple[QueryBoxRecognizer, torch.optim.SGD, Any]:
    """The model, its SGD optimiser and the StepLR schedule of a config."""
    model = build_recognizer(backbone=config.backbone, head=config.head,
                             evidence_clamp=config.evidence_clamp,
                             backbone_weights=config.backbone_weights, input=config.input,
                             crop_size=config.crop_size, crop_context=config.crop_context,
                             crop_min=config.crop_min, prior_weight=config.prior_weight)
    if config.channels_last:
        model = model.to(memory_format=torch.channels_last)
    params = [p for p in model.parameters() if p.requires_grad]
    optimizer = torch.optim.SGD(params, lr=config.lr, momentum=config.momentum,
                                weight_decay=config.weight_decay)
    scheduler = torch.optim.lr_scheduler.StepLR(optimizer, config.lr_step, config.lr_gamma)
    return model, optimizer, scheduler


def _resume(out: Path, config: TrainConfig, model: QueryBoxRecognizer,
            optimizer: torch.optim.Optimizer, scheduler: Any, resume: bool
            ) -> tuple[int, list[dict[str, Any]], float]:
    """Restore model, optimiser and schedule from ``out/last.safetensors`` when resuming;
    returns the iteration, the validation history and the minutes trained so far."""
    if not (out / LAST).exists():
        return 0, [], 0.0
    if not resume:
        raise ConfigError(f"{out} already holds a run; pass --resume or use a new --out")
    tensors, meta = read_checkpoint(out / LAST)
    # what a resume may change: none of it changes the trajectory
    extendable = ("iterations", "time_budget_min", "threads", "checkpoint_every",
                  "checkpoint_minutes")
    saved = asdict(TrainConfig()) | meta["train_config"].get("config", {})  # newer fields:
    before = {k: v for k, v in saved.items() if k not in extendable}       # their defaults
    now = {k: v for k, v in asdict(config).items() if k not in extendable}
    if before != now:
        changed = sorted(k for k in now if before.get(k) != now[k])
        raise ConfigError(f"{out / LAST} was trained with another config (differs in "
                          f"{', '.join(changed)}); resume needs the same one, except "
                          f"{', '.join(extendable)}, or a new --out")
    model.load_state_dict({k.removeprefix("model."): v for k, v in tensors.items()
                           if k.startswith("model.")})
    restore_optimizer(tensors, optimizer)
    scheduler.load_state_dict(meta["scheduler"])
    # the schedule's state holds the rate it last set; the optimiser's groups must get it
    # back too, or a run resumed after a decay trains at the config's initial rate
    for group, lr in zip(optimizer.param_groups, scheduler.get_last_lr(), strict=True):
        group["lr"] = lr
    return (int(meta["iteration"]), list(meta["train_config"].get("history", [])),
            float(meta["train_config"].get("minutes", 0.0)))


def _step(net: torch.nn.Module, model: QueryBoxRecognizer, frames: FrameSet,
          optimizer: torch.optim.Optimizer, config: TrainConfig, iteration: int, rank: int,
          world: int) -> tuple[torch.Tensor, Any, torch.Tensor]:
    """One optimiser step on this process's share of iteration ``iteration``'s batch."""
    rng = np.random.default_rng([config.seed, iteration, 1])
    index = batch_indices(config.seed, iteration, len(frames), config.batch_size)
    index = index[rank::world]
    images, boxes = augment(frames.images[index], frames.boxes[index], rng, config, model)
    labels = torch.from_numpy(frames.labels[index].astype(np.int64))
    if config.channels_last:
        images = images.contiguous(memory_format=torch.channels_last)
    with torch.autocast("cpu", dtype=torch.bfloat16, enabled=bool(config.bf16)):
        output = net(images, boxes, cropped=model.config.input == "crop")
    loss = loss_fn(model, output.logits.float(), labels, iteration, config)
    optimizer.zero_grad(set_to_none=True)
    loss.backward()
    optimizer.step()
    return loss, output, labels


def _log_validation(model: QueryBoxRecognizer, views: dict[str, np.ndarray],
                    config: TrainConfig, iteration: int, writer: SummaryWriter,
                    history: list[dict[str, Any]], out: Path) -> None:
    metrics = evaluate_views(model, views, channels_last=config.channels_last, bf16=config.bf16)
    model.train()
    history.append({"iteration": iteration, "top1": metrics["top1"],
                    "uncertainty": metrics["uncertainty"],
                    "auroc": metrics["auroc_uncertainty_error"], "ece": metrics["ece"]})
    for level, value in metrics["top1"].items():
        writer.add_scalar(f"val/top1_{level}", value, iteration)
    writer.add_scalar("val/auroc_uncertainty_error", metrics["auroc_uncertainty_error"],
                      iteration)
    writer.add_scalar("val/ece", metrics["ece"], iteration)
    atomic_write_json(out / "history.json", history)


ValViews = Callable[[int, int], dict[str, np.ndarray]]
"""``(height, width) -> views``: the validation first views (``images``, ``boxes``,
``labels``, ``difficulty``) at the frames' resolution; rendering them is the agents layer's
job (:func:`evar.agents.first_views.validation_views`)."""


def train(config: TrainConfig, out: str | Path, *, val_views: ValViews | None = None,
          resume: bool = False, progress: bool = True) -> dict[str, Any]:
    """Train; the checkpoint (model, optimiser, schedule, history) is ``out/last.safetensors``.

    ``val_views`` gives the views validated on every ``eval_every`` iterations (into
    ``history.json`` and TensorBoard); without it nothing is validated."""
    out = Path(out)
    config = config.with_precision()  # so that the checkpoint records what ran
    rank, world = rank_and_world()
    if config.batch_size % world:
        raise ConfigError(f"batch_size {config.batch_size} must divide by {world} processes")
    if config.threads:
        torch.set_num_threads(config.threads)
    torch.manual_seed(config.seed)
    frames: FrameSet = open_frames(Path(config.data), max_shards=config.max_shards)
    height, width = frames.images.shape[1:3]
    model, optimizer, scheduler = build_training(config)
    start, history, minutes_before = _resume(out, config, model, optimizer, scheduler, resume)
    net: torch.nn.Module = model
    if world > 1:
        net = torch.nn.parallel.DistributedDataParallel(model)
    views = val_views(height, width) if rank == 0 and val_views is not None else None
    writer = SummaryWriter(str(out / "tensorboard")) if rank == 0 else None
    began = time.perf_counter()
    bar = tqdm(total=config.iterations, initial=start, desc="train", unit="it",
               disable=not progress or rank != 0)

    def minutes() -> float:
        return minutes_before + (time.perf_counter() - began) / 60

    last_checkpoint = time.perf_counter()

    def checkpoint(iteration: int) -> None:
        nonlocal last_checkpoint
        last_checkpoint = time.perf_counter()
        if rank == 0:
            save_checkpoint(out / LAST, model, resolution=(height, width), iteration=iteration,
                            train_config={"config": asdict(config), "history": history,
                                          "minutes": minutes()},
                            optimizer=optimizer, scheduler=scheduler)

    iteration = start
    model.train()
    # a SIGINT or SIGTERM waits for the end of the iteration, which is checkpointed
    with deferred_interrupts(enabled=world == 1) as interrupt:
        while iteration < config.iterations:
            loss, output, labels = _step(net, model, frames, optimizer, config, iteration, rank,
                                         world)
            scheduler.step()
            iteration += 1
            bar.update(1)
            if writer is not None and iteration % config.log_every == 0:
                accuracy = (output.belief.argmax(1) == labels).float().mean().item()
                for key, value in (("loss", loss.item()), ("top1", accuracy),
                                   ("lr", scheduler.get_last_lr()[0])):
                    writer.add_scalar(f"train/{key}", value, iteration)
                bar.set_postfix(loss=f"{loss.item():.3f}", acc=f"{accuracy:.2f}")
            over_budget = (config.time_budget_min is not None
                           and minutes() > config.time_budget_min)
            done = iteration == config.iterations or over_budget
            if writer is not None and views is not None and (
                    iteration % config.eval_every == 0 or done):
                _log_validation(model, views, config, iteration, writer, history, out)
            overdue = time.perf_counter() - last_checkpoint > 60 * config.checkpoint_minutes
            if (iteration % config.checkpoint_every == 0 or done or overdue
                    or interrupt.pending):
                checkpoint(iteration)
            if done:  # a finished run ends normally, as a policy's does
                break
            interrupt.raise_if_pending()
    bar.close()
    if writer is not None:
        writer.close()
    if world > 1:
        dist.barrier()
    return {"iterations": iteration, "history": history, "minutes": minutes()}
