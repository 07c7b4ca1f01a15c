"""Evidential deep learning losses: the paper's (Eq. 6-8; Sensoy et al. 2018, log form) and
its variants (KL off, Pandey & Yu's zero-evidence correction, R-EDL)."""

from __future__ import annotations

from typing import Literal

import torch
import torch.nn.functional as F
from torch import Tensor

from evar.errors import UnknownNameError

Activation = Literal["exp", "softplus", "relu", "none"]
EDL_ACTIVATIONS: tuple[str, ...] = ("exp", "softplus", "relu", "none")
EDL_FITS: tuple[str, ...] = ("log", "redl")
"""The fit terms of :func:`edl_loss`: ``log`` (the paper's) and ``redl`` (R-EDL)."""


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


def kl_to_prior(alpha: Tensor, prior_weight: float = 1.0) -> Tensor:
    """``KL(Dir(alpha) || Dir(lambda, ..., lambda))`` for ``alpha`` Tensor[..., K]; returns
    Tensor[...]. ``lambda = 1`` (the default) is the uniform Dirichlet of the paper's Eq. 7."""
    num_classes = alpha.shape[-1]
    strength = alpha.sum(dim=-1)
    prior = alpha.new_tensor(float(prior_weight))
    return (
        torch.lgamma(strength)
        - torch.lgamma(alpha).sum(dim=-1)
        - torch.lgamma(prior * num_classes)
        + num_classes * torch.lgamma(prior)
        + ((alpha - prior) * (torch.digamma(alpha) - torch.digamma(strength).unsqueeze(-1))
           ).sum(-1)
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
    fit: str = "log",
    kl_weight: float = 1.0,
    prior_weight: float = 1.0,
    zero_evidence_correction: bool = False,
) -> Tensor:
    """An EDL loss: a fit term plus the annealed KL regulariser, optionally corrected.

    With ``alpha = e + lambda`` (``lambda = prior_weight``, 1 in the paper), ``S = sum(alpha)``,
    ``y`` the one-hot target:

    - ``fit="log"``: ``log S - log alpha_y`` (the log form of Sensoy et al. 2018; the paper's
      Eq. 6 with ``lambda = 1``).
    - ``fit="redl"``: ``sum_k (y_k - alpha_k / S)^2``, the squared error of the projected
      probability ``(e + lambda) / (sum e + lambda K)`` without the variance term (R-EDL, Chen
      et al., ICLR 2024).
    - KL: ``kl_weight * min(1, step / annealing_steps) * KL(Dir(alpha~) || Dir(lambda))``
      with ``alpha~ = lambda y + (1 - y) alpha`` (the true class's evidence removed; the
      paper's Eq. 7-8 with ``lambda = 1``); ``kl_weight = 0`` turns it off. ``step`` may count
      epochs (as Sensoy et al.) or iterations.
    - ``zero_evidence_correction`` adds ``-nu * z_y`` with ``z_y`` the true class's output
      before the activation (for ``exp``, clamped like the evidence, so nothing pushes a
      logit past the clamp) and ``nu = lambda K / S`` (the vacuity, ``K / S`` for
      ``lambda = 1``) detached (Pandey & Yu, ICML 2023): a gradient for samples whose
      evidence sits where the activation is flat. Undefined for ``activation="none"``.

    Args:
        outputs: Tensor[B, K] logits (or evidence with ``activation="none"``).
        target: Tensor[B] class indices.
        step: current epoch or iteration (>= 0).
        annealing_steps: steps until the KL weight reaches ``kl_weight`` (> 0).
        activation, clamp: see :func:`evidence_from_logits`.
        reduction: ``mean`` | ``sum`` | ``none`` over the batch.
        fit: one of :data:`EDL_FITS`.
        kl_weight: the KL weight once annealed (>= 0).
        prior_weight: ``lambda`` (> 0).
        zero_evidence_correction: add Pandey & Yu's term.

    Returns:
        A scalar, or Tensor[B] with ``reduction="none"``.
    """
    if annealing_steps <= 0:
        raise ValueError(f"annealing_steps must be > 0, got {annealing_steps}")
    if step < 0:
        raise ValueError(f"step must be >= 0, got {step}")
    if kl_weight < 0 or not prior_weight > 0:
        raise ValueError(f"kl_weight must be >= 0 and prior_weight > 0, got {kl_weight} and "
                         f"{prior_weight}")
    if outputs.ndim != 2 or target.shape != outputs.shape[:1]:
        raise ValueError(
            f"outputs must be [B, K] and target [B]; got {tuple(outputs.shape)} and "
            f"{tuple(target.shape)}"
        )
    evidence = evidence_from_logits(outputs, activation, clamp=clamp)
    alpha = evidence + prior_weight
    strength = alpha.sum(dim=-1)
    one_hot = F.one_hot(target.long(), alpha.shape[-1]).to(alpha.dtype)
    if fit == "log":
        loss = torch.log(strength) - torch.log((alpha * one_hot).sum(dim=-1))
    elif fit == "redl":
        loss = ((one_hot - alpha / strength.unsqueeze(-1)) ** 2).sum(dim=-1)
    else:
        raise UnknownNameError("EDL fit term", fit, EDL_FITS)
    weight = kl_weight * min(1.0, float(step) / float(annealing_steps))
    if weight:
        alpha_tilde = prior_weight * one_hot + (1 - one_hot) * alpha
        loss = loss + weight * kl_to_prior(alpha_tilde, prior_weight)
    if zero_evidence_correction:
        if activation == "none":
            raise ValueError("the zero-evidence correction needs the outputs before the "
                             "activation; activation='none' gives evidence")
        # past exp's clamp the evidence is flat: the logit is not pushed beyond it
        logits = outputs.clamp(max=clamp) if activation == "exp" else outputs
        vacuity = (prior_weight * alpha.shape[-1] / strength).detach()
        loss = loss - vacuity * (logits * one_hot).sum(dim=-1)
    if reduction == "mean":
        return loss.mean()
    if reduction == "sum":
        return loss.sum()
    if reduction == "none":
        return loss
    raise UnknownNameError("reduction", reduction, ("mean", "sum", "none"))
