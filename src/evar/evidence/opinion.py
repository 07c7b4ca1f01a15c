"""Subjective-logic opinions from Dirichlet evidence (paper Eq. 2)."""

from __future__ import annotations

from typing import NamedTuple

import torch
from torch import Tensor


class Opinion(NamedTuple):
    """A multinomial opinion: ``belief`` (Tensor[..., K]) and ``uncertainty`` (Tensor[...]).

    ``belief.sum(-1) + uncertainty == 1`` and every mass lies in [0, 1].
    """

    belief: Tensor
    uncertainty: Tensor


def opinion(evidence: Tensor) -> Opinion:
    """Opinion from non-negative evidence: ``b = e / S``, ``u = K / S``, ``S = sum(e + 1)``.

    Args:
        evidence: Tensor[..., K] of non-negative evidence (e.g. ``exp`` of clamped logits).

    Returns:
        ``Opinion(belief[..., K], uncertainty[...])``.

    Raises:
        ValueError: if ``evidence`` has no class axis, or holds NaN, infinite or negative values.
    """
    if evidence.ndim == 0 or evidence.shape[-1] == 0:
        raise ValueError(f"evidence needs a trailing class axis, got shape {tuple(evidence.shape)}")
    if not torch.isfinite(evidence).all():
        raise ValueError("evidence contains NaN or infinite values")
    if (evidence < 0).any():
        raise ValueError("evidence must be non-negative; apply an activation (exp, softplus, relu)")
    num_classes = evidence.shape[-1]
    strength = evidence.sum(dim=-1) + num_classes
    return Opinion(evidence / strength.unsqueeze(-1), num_classes / strength)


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
