"""Evidential deep learning loss (paper Eq. 6-8; Sensoy et al. 2018, log form)."""

from __future__ import annotations

from typing import Literal

import torch
import torch.nn.functional as F
from torch import Tensor

from evar.errors import UnknownNameError

Activation = Literal["exp", "softplus", "relu", "none"]
EDL_ACTIVATIONS: tuple[str, ...] = ("exp", "softplus", "relu", "none")


def evidence_from_logits(
    logits: Tensor, activation: str = "exp", *, clamp: float = 10.0
) -> Tensor:
    """Map network outputs to non-negative evidence.

    ``exp`` (the paper's choice) is applied to logits clamped from above at ``clamp``, so
    evidence stays below ``e^clamp`` (22026 for the default 10) and never overflows. There is
    no lower clamp on purpose: a clamp at ``-clamp`` has zero gradient below it, and the KL
    term then pushes a class's logit under it for good (we saw a from-scratch run collapse to
    zero evidence for every class that way). ``softplus`` and ``relu`` need no clamp;
    ``none`` means the input already is evidence.

    Args:
        logits: Tensor[..., K].
        activation: one of :data:`EDL_ACTIVATIONS`.
        clamp: upper bound on the logits before ``exp``.
    """
    if activation == "exp":
        return torch.exp(logits.clamp(max=clamp))
    if activation == "softplus":
        return F.softplus(logits)
    if activation == "relu":
        return F.relu(logits)
    if activation == "none":
        return logits
    raise UnknownNameError("evidence activation", activation, EDL_ACTIVATIONS)


def kl_to_uniform(alpha: Tensor) -> Tensor:
    """``KL(Dir(alpha) || Dir(1, ..., 1))`` for ``alpha`` Tensor[..., K]; returns Tensor[...]."""
    num_classes = alpha.shape[-1]
    strength = alpha.sum(dim=-1)
    return (
        torch.lgamma(strength)
        - torch.lgamma(alpha.new_tensor(float(num_classes)))
        - torch.lgamma(alpha).sum(dim=-1)
        + ((alpha - 1) * (torch.digamma(alpha) - torch.digamma(strength).unsqueeze(-1))).sum(-1)
    )


def edl_loss(
    outputs: Tensor,
    target: Tensor,
    step: int | float,
    *,
    annealing_steps: int | float = 10,
    activation: str = "exp",
    clamp: float = 10.0,
    reduction: Literal["mean", "sum", "none"] = "mean",
) -> Tensor:
    """The log-form EDL loss plus the annealed KL regulariser.

    ``L = log S - log alpha_y + lambda_t * KL(Dir(alpha~) || Dir(1))`` with ``alpha = e + 1``,
    ``alpha~ = y + (1 - y) * alpha`` (the true class's evidence removed) and
    ``lambda_t = min(1, step / annealing_steps)``; ``step`` may count epochs (as Sensoy et al.)
    or iterations.

    Args:
        outputs: Tensor[B, K] logits (or evidence with ``activation="none"``).
        target: Tensor[B] class indices.
        step: current epoch or iteration (>= 0).
        annealing_steps: steps until the KL weight reaches 1 (> 0).
        activation, clamp: see :func:`evidence_from_logits`.
        reduction: ``mean`` | ``sum`` | ``none`` over the batch.

    Returns:
        A scalar, or Tensor[B] with ``reduction="none"``.
    """
    if annealing_steps <= 0:
        raise ValueError(f"annealing_steps must be > 0, got {annealing_steps}")
    if step < 0:
        raise ValueError(f"step must be >= 0, got {step}")
    if outputs.ndim != 2 or target.shape != outputs.shape[:1]:
        raise ValueError(
            f"outputs must be [B, K] and target [B]; got {tuple(outputs.shape)} and "
            f"{tuple(target.shape)}"
        )
    evidence = evidence_from_logits(outputs, activation, clamp=clamp)
    alpha = evidence + 1
    one_hot = F.one_hot(target.long(), alpha.shape[-1]).to(alpha.dtype)
    fit = torch.log(alpha.sum(dim=-1)) - torch.log((alpha * one_hot).sum(dim=-1))
    alpha_tilde = one_hot + (1 - one_hot) * alpha
    weight = min(1.0, float(step) / float(annealing_steps))
    loss = fit + weight * kl_to_uniform(alpha_tilde)
    if reduction == "mean":
        return loss.mean()
    if reduction == "sum":
        return loss.sum()
    if reduction == "none":
        return loss
    raise UnknownNameError("reduction", reduction, ("mean", "sum", "none"))
