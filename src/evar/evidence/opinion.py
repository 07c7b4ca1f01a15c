"""Subjective-logic opinions from Dirichlet evidence (paper Eq. 2)."""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
import torch
from torch import Tensor


class Opinion(NamedTuple):
    """A multinomial opinion: ``belief`` (Tensor[..., K]) and ``uncertainty`` (Tensor[...]).

    ``belief.sum(-1) + uncertainty == 1`` and every mass lies in [0, 1].
    """

    belief: Tensor
    uncertainty: Tensor


def opinion(evidence: Tensor, *, prior_weight: float = 1.0) -> Opinion:
    """Opinion from non-negative evidence: ``b = e / S``, ``u = lambda K / S``,
    ``S = sum(e + lambda)``.

    ``lambda`` is the Dirichlet prior weight per class (``alpha = e + lambda``): 1 in the paper
    (Eq. 2, ``u = K / S``); R-EDL (Chen et al., ICLR 2024) treats it as a hyperparameter. The
    projected probability ``b + u / K`` is then ``alpha / S`` for every ``lambda``.

    Args:
        evidence: Tensor[..., K] of non-negative evidence (e.g. ``exp`` of clamped logits).
        prior_weight: ``lambda`` > 0.

    Returns:
        ``Opinion(belief[..., K], uncertainty[...])``.

    Raises:
        ValueError: if ``evidence`` has no class axis, or holds NaN, infinite or negative
            values, or ``prior_weight`` is not positive.
    """
    if not prior_weight > 0:
        raise ValueError(f"prior_weight must be > 0, got {prior_weight}")
    if evidence.ndim == 0 or evidence.shape[-1] == 0:
        raise ValueError(f"evidence needs a trailing class axis, got shape {tuple(evidence.shape)}")
    if not torch.isfinite(evidence).all():
        raise ValueError("evidence contains NaN or infinite values")
    if (evidence < 0).any():
        raise ValueError("evidence must be non-negative; apply an activation (exp, softplus, relu)")
    prior = prior_weight * evidence.shape[-1]
    strength = evidence.sum(dim=-1) + prior
    return Opinion(evidence / strength.unsqueeze(-1), prior / strength)


def projected_probability(belief: Tensor, uncertainty: Tensor) -> Tensor:
    """``b + u / K`` (uniform base rate): ``alpha / S`` for an opinion from evidence."""
    return belief + uncertainty.unsqueeze(-1) / belief.shape[-1]


def vacuous_opinion(
    batch_shape: tuple[int, ...] | torch.Size,
    num_classes: int,
    *,
    dtype: torch.dtype = torch.float32,
    device: torch.device | str | None = None,
) -> Opinion:
    """The opinion that knows nothing: every belief 0, uncertainty 1 (the identity of ``ds``)."""
    belief = torch.zeros((*batch_shape, num_classes), dtype=dtype, device=device)
    return Opinion(belief, torch.ones(tuple(batch_shape), dtype=dtype, device=device))


def answers(belief: np.ndarray) -> np.ndarray:
    """The class each opinion names, belief [..., K] -> [...]: its highest belief (the first
    of tied ones), or -1 (no answer, never right) for a vacuous opinion, whose beliefs are
    all 0."""
    return np.where(belief.max(-1) > 0, belief.argmax(-1), -1)
