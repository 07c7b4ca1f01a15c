"""Fusing per-step opinions: the reduced Dempster-Shafer rule (paper Eq. 4) and Table 2's rules.

All rules are late fusion: they take the per-step opinions of one rollout, so a single rollout
serves every rule.
"""

from __future__ import annotations

from collections.abc import Callable

import torch
from torch import Tensor

from evar.errors import UnknownNameError
from evar.evidence.opinion import Opinion


def ds_combine(belief_a: Tensor, unc_a: Tensor, belief_b: Tensor, unc_b: Tensor) -> Opinion:
    """Combine two opinions with the paper's reduced Dempster-Shafer rule.

    ``b_k = (a_k b_k + a_k u_b + b_k u_a) / N`` and ``u = u_a u_b / N`` with
    ``N = 1 - sum_{i != q} a_i b_q`` (the mass left after removing conflict). For valid opinions
    (masses summing to 1) ``N`` equals the sum of the numerators; we divide by that sum, which is
    the same number in exact arithmetic and keeps ``sum(b) + u == 1`` to rounding.

    Total conflict: ``N == 0`` happens only when both opinions are certain (``u = 0``) and put
    their belief on disjoint classes; Dempster's rule is then undefined. Wherever ``N`` is below
    the dtype's smallest normal number we return the mean of the two opinions instead, which is
    finite, keeps the masses summing to 1, is symmetric, and keeps ``u <= min(u_a, u_b)``.
    Outputs are never NaN or infinite for finite opinions, in float32 or float64.

    Args:
        belief_a, belief_b: Tensor[..., K] beliefs (broadcastable against each other).
        unc_a, unc_b: Tensor[...] uncertainties.

    Returns:
        ``Opinion(belief[..., K], uncertainty[...])``.
    """
    ua, ub = unc_a.unsqueeze(-1), unc_b.unsqueeze(-1)
    belief_num = belief_a * belief_b + belief_a * ub + belief_b * ua
    unc_num = unc_a * unc_b
    mass = belief_num.sum(dim=-1) + unc_num
    defined = mass >= torch.finfo(mass.dtype).tiny
    safe_mass = torch.where(defined, mass, torch.ones_like(mass))
    belief = torch.where(
        defined.unsqueeze(-1), belief_num / safe_mass.unsqueeze(-1), (belief_a + belief_b) / 2
    )
    uncertainty = torch.where(defined, unc_num / safe_mass, (unc_a + unc_b) / 2)
    return Opinion(belief, uncertainty)


def _check_steps(beliefs: Tensor, uncertainties: Tensor) -> None:
    if beliefs.ndim < 2:
        raise ValueError(f"beliefs must be [T, ..., K], got shape {tuple(beliefs.shape)}")
    if uncertainties.shape != beliefs.shape[:-1]:
        raise ValueError(
            f"uncertainties must be shaped like beliefs without K: expected "
            f"{tuple(beliefs.shape[:-1])}, got {tuple(uncertainties.shape)}"
        )
    if beliefs.shape[0] == 0:
        raise ValueError("cannot fuse zero steps (T = 0)")


def _fuse_ds(beliefs: Tensor, uncertainties: Tensor) -> Opinion:
    fused = Opinion(beliefs[0], uncertainties[0])
    for step in range(1, beliefs.shape[0]):
        fused = ds_combine(fused.belief, fused.uncertainty, beliefs[step], uncertainties[step])
    return fused


def _fuse_max(beliefs: Tensor, uncertainties: Tensor) -> Opinion:
    best = beliefs.amax(dim=-1).argmax(dim=0, keepdim=True)  # [1, ...]
    belief = beliefs.gather(0, best.unsqueeze(-1).expand(1, *beliefs.shape[1:])).squeeze(0)
    return Opinion(belief, uncertainties.gather(0, best).squeeze(0))


def _fuse_last(beliefs: Tensor, uncertainties: Tensor) -> Opinion:
    return Opinion(beliefs[-1], uncertainties[-1])


def _fuse_average(beliefs: Tensor, uncertainties: Tensor) -> Opinion:
    return Opinion(beliefs.mean(dim=0), uncertainties.mean(dim=0))


def _vote_winner(votes: Tensor, summed_belief: Tensor) -> Tensor:
    """Class with most votes; ties go to the larger summed belief (then the lower index)."""
    most = votes.amax(dim=-1, keepdim=True)
    tied_belief = torch.where(votes == most, summed_belief, torch.full_like(summed_belief, -1.0))
    return tied_belief.argmax(dim=-1)


def _fuse_vote(beliefs: Tensor, uncertainties: Tensor) -> Opinion:
    num_classes = beliefs.shape[-1]
    choice = torch.nn.functional.one_hot(beliefs.argmax(dim=-1), num_classes).to(beliefs.dtype)
    winner = _vote_winner(choice.sum(dim=0), beliefs.sum(dim=0))  # [...]
    voted = (choice.gather(-1, winner.unsqueeze(0).unsqueeze(-1).expand(*choice.shape[:-1], 1))
             .squeeze(-1))  # [T, ...] 1 where the step voted for the winner
    count = voted.sum(dim=0)
    belief = (beliefs * voted.unsqueeze(-1)).sum(dim=0) / count.unsqueeze(-1)
    return Opinion(belief, (uncertainties * voted).sum(dim=0) / count)


FusionFn = Callable[[Tensor, Tensor], Opinion]

FUSION_RULES: dict[str, FusionFn] = {
    "ds": _fuse_ds,
    "max": _fuse_max,
    "last": _fuse_last,
    "average": _fuse_average,
    "vote": _fuse_vote,
}
"""Registry of fusion rules (paper Table 2): name -> ``fn(beliefs[T,...,K], unc[T,...])``."""


def fusion_rule(name: str) -> FusionFn:
    """Look up a fusion rule by name; raises :class:`UnknownNameError` listing valid names."""
    try:
        return FUSION_RULES[name]
    except KeyError:
        raise UnknownNameError("fusion rule", name, list(FUSION_RULES)) from None


def fuse(beliefs: Tensor, uncertainties: Tensor, rule: str = "ds") -> Opinion:
    """Fuse T per-step opinions into one.

    Rules: ``ds`` folds :func:`ds_combine` over the steps (order-invariant); ``max`` takes the
    single step whose top belief is highest; ``last`` the final step; ``average`` the mean of the
    per-step opinions; ``vote`` the majority class of the per-step argmaxes (ties broken by the
    summed belief) and returns the mean opinion of the steps that voted for it.

    Args:
        beliefs: Tensor[T, ..., K].
        uncertainties: Tensor[T, ...].
        rule: one of :data:`FUSION_RULES`.

    Returns:
        ``Opinion(belief[..., K], uncertainty[...])``.
    """
    fn = fusion_rule(rule)
    _check_steps(beliefs, uncertainties)
    return fn(beliefs, uncertainties)


class RunningFusion:
    """Online form of :func:`fuse`: feed one step at a time, read the fused opinion any time.

    ``RunningFusion(rule)``; ``update(belief[..., K], unc[...])`` returns the opinion fused over
    all steps so far, equal to ``fuse(stack(steps), rule)``. State is O(batch * K) except for
    ``vote``, which keeps per-class sums (O(batch * K * K)).
    """

    def __init__(self, rule: str = "ds") -> None:
        fusion_rule(rule)  # validate early
        self.rule = rule
        self.reset()

    def reset(self) -> None:
        """Forget every step seen."""
        self.steps = 0
        self._state: dict[str, Tensor] = {}
        self._fused: Opinion | None = None

    @property
    def value(self) -> Opinion:
        """The opinion fused over the steps seen so far."""
        if self._fused is None:
            raise ValueError("RunningFusion.value read before any update()")
        return self._fused

    def update(self, belief: Tensor, uncertainty: Tensor) -> Opinion:
        """Add one step's opinion and return the fused opinion so far."""
        if uncertainty.shape != belief.shape[:-1]:
            raise ValueError(
                f"uncertainty shape {tuple(uncertainty.shape)} does not match belief "
                f"shape {tuple(belief.shape)} without K"
            )
        self.steps += 1
        previous = self._fused
        if self.rule in ("average", "vote"):
            fused = self._accumulate(belief, uncertainty)
        elif previous is None or self.rule == "last":
            fused = Opinion(belief, uncertainty)
        elif self.rule == "ds":
            fused = ds_combine(previous.belief, previous.uncertainty, belief, uncertainty)
        else:  # max
            better = belief.amax(dim=-1) > previous.belief.amax(dim=-1)
            fused = Opinion(
                torch.where(better.unsqueeze(-1), belief, previous.belief),
                torch.where(better, uncertainty, previous.uncertainty),
            )
        self._fused = fused
        return fused

    def _accumulate(self, belief: Tensor, uncertainty: Tensor) -> Opinion:
        state = self._state
        if not state:
            state["belief"] = torch.zeros_like(belief)
            state["unc"] = torch.zeros_like(uncertainty)
            if self.rule == "vote":
                num_classes = belief.shape[-1]
                state["votes"] = torch.zeros_like(belief)
                state["belief_by_vote"] = belief.new_zeros((*belief.shape, num_classes))
                state["unc_by_vote"] = torch.zeros_like(belief)
        state["belief"] = state["belief"] + belief
        state["unc"] = state["unc"] + uncertainty
        if self.rule == "average":
            return Opinion(state["belief"] / self.steps, state["unc"] / self.steps)
        num_classes = belief.shape[-1]
        choice = torch.nn.functional.one_hot(belief.argmax(dim=-1), num_classes).to(belief.dtype)
        state["votes"] = state["votes"] + choice
        by_vote = choice.unsqueeze(-1) * belief.unsqueeze(-2)  # [..., K voted, K]
        state["belief_by_vote"] = state["belief_by_vote"] + by_vote
        state["unc_by_vote"] = state["unc_by_vote"] + choice * uncertainty.unsqueeze(-1)
        winner = _vote_winner(state["votes"], state["belief"])
        count = state["votes"].gather(-1, winner.unsqueeze(-1))  # [..., 1]
        index = winner.unsqueeze(-1).unsqueeze(-1).expand(*winner.shape, 1, num_classes)
        summed = state["belief_by_vote"].gather(-2, index).squeeze(-2)
        unc = state["unc_by_vote"].gather(-1, winner.unsqueeze(-1)).squeeze(-1)
        return Opinion(summed / count, unc / count.squeeze(-1))
