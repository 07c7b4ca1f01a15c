"""Fusing per-step opinions: the reduced Dempster-Shafer rule (paper Eq. 4), Table 2's rules
and three rules for correlated views (averaging belief fusion, ds on discounted opinions, ds
with its fused evidence recalibrated).

All rules are late fusion: they take the per-step opinions of one rollout, so a single rollout
serves every rule. Every rule is an online fold, registered once in :data:`FUSION_RULES`:
``start`` makes a state from the first step's opinion, ``update`` adds a step, ``read`` gives
the fused opinion. :func:`fuse` (all steps at once) and :class:`RunningFusion` (one step at a
time) both run that fold, so a rule is written in one place. A rule may take numeric
parameters (``ds_discount``'s ``w``, ``ds_calibrated``'s ``gamma`` and ``log_c``): each of
``start``, ``update`` and ``read`` takes, as keywords, those it names; :func:`bind_fusion`
checks their values and fixes them.
"""

from __future__ import annotations

import functools
import inspect
import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any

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
    finite, keeps the masses summing to 1 and is symmetric (both are certain there, so u = 0),
    but is not associative: folding three certain opinions in another order can end
    elsewhere once two of them conflict totally (only dogmatic opinions, e.g. a float32
    softmax that rounds to exact zeros, get there). Outputs are never NaN or infinite for
    finite opinions, in float32 or float64.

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


def check_discount(w: float) -> None:
    """Raise ValueError unless the discount factor ``w`` is in (0, 1]."""
    if not 0 < w <= 1:
        raise ValueError(f"the discount factor w must be in (0, 1], got {w}")


def discount(belief: Tensor, uncertainty: Tensor, w: float) -> Opinion:
    """The opinion of the same evidence scaled by ``w`` in (0, 1].

    With ``e`` the evidence behind ``(b, u)`` and ``W`` its prior weight (``S = sum e + W``),
    the evidence ``w e`` gives ``b' = w b / D`` and ``u' = u / D`` with ``D = w (1 - u) + u``:
    ``W`` and K cancel, so the records' opinions suffice. ``w = 1`` is the identity; a
    dogmatic opinion (``u = 0``, e.g. softmax) is unchanged; smaller ``w`` moves the opinion
    towards vacuous. Unlike subjective logic's trust discounting (``b' = w b``), it keeps the
    ratios of the beliefs.

    Raises:
        ValueError: if ``w`` is not in (0, 1].
    """
    check_discount(w)
    scale = w * (1 - uncertainty) + uncertainty
    return Opinion(w * belief / scale.unsqueeze(-1), uncertainty / scale)


def check_evidence_map(gamma: float, log_c: float) -> None:
    """Raise ValueError unless ``gamma`` is positive and both are finite."""
    if not gamma > 0 or not math.isfinite(gamma) or not math.isfinite(log_c):
        raise ValueError(f"the evidence map needs a finite gamma > 0 and a finite log_c, got "
                         f"gamma = {gamma}, log_c = {log_c}")


def evidence_map(belief: Tensor, uncertainty: Tensor, *, gamma: float, log_c: float
                 ) -> Opinion:
    """The opinion whose total evidence is ``c E**gamma``, the classes' shares of it kept.

    With prior weight K (a Dirichlet with lambda = 1), ``(b, u)`` holds the evidence
    ``E = K (1 - u) / u`` shared among the classes as ``b / (1 - u)``; the mapped opinion is
    ``u' = K / (K + c E**gamma)`` and ``b' = (1 - u') b / (1 - u)``. ``u'`` grows with ``u``,
    so the answer and the ranking of opinions by uncertainty are unchanged and only their
    confidence moves: ``gamma = 1, log_c = 0`` is the identity, ``gamma < 1`` compresses the
    many orders of magnitude that ``ds`` gives to the evidence of ten views (it treats them as
    independent). Computed in log space, so ``u`` near 0 never overflows. A vacuous opinion
    (``u = 1``) and a dogmatic one (``u = 0``, e.g. softmax) are returned unchanged.

    Raises:
        ValueError: if ``gamma`` is not positive and finite or ``log_c`` is not finite.
    """
    check_evidence_map(gamma, log_c)
    tiny = torch.finfo(uncertainty.dtype).tiny
    log_k = torch.log(torch.tensor(float(belief.shape[-1]), dtype=uncertainty.dtype))
    unc = uncertainty.clamp(min=tiny, max=1.0)
    log_evidence = log_k + torch.log1p(-unc) - torch.log(unc)  # -inf where vacuous
    mapped_unc = torch.sigmoid(log_k - (log_c + gamma * log_evidence))
    share = belief / (1 - uncertainty).clamp(min=tiny).unsqueeze(-1)
    dogmatic = uncertainty < tiny
    return Opinion(torch.where(dogmatic.unsqueeze(-1), belief,
                               share * (1 - mapped_unc).unsqueeze(-1)),
                   torch.where(dogmatic, uncertainty, mapped_unc))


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


State = Any
"""A rule's running state (an :class:`Opinion` or a dict of running sums)."""


@dataclass(frozen=True)
class FusionRule:
    """An online fusion rule: ``read(update(...update(start(b1, u1), b2, u2)..., bT, uT))``.

    Attributes:
        start: ``(belief[..., K], unc[...]) -> state`` for the first step.
        update: ``(state, belief, unc) -> state`` adding one step.
        read: ``state -> Opinion``, the opinion fused so far.
        summary: one line for ``--help`` and the docs.
        defaults: the rule's numeric parameters and their default values; each of ``start``,
            ``update`` and ``read`` takes those it names as keyword-only arguments.
        check: ``(**params) -> None``, raising ValueError for values outside the rule's
            domain.
    """

    start: Callable[..., State]
    update: Callable[..., State]
    read: Callable[..., Opinion]
    summary: str
    defaults: Mapping[str, float] = field(default_factory=dict)
    check: Callable[..., None] | None = None

    @property
    def fold_params(self) -> frozenset[str]:
        """The parameters ``start`` or ``update`` take: where there are none, one fold serves
        every parameter value and only ``read`` differs."""
        return _keywords(self.start) | _keywords(self.update)


def _keywords(function: Callable[..., Any]) -> frozenset[str]:
    return frozenset(name for name, parameter in inspect.signature(function).parameters.items()
                     if parameter.kind is inspect.Parameter.KEYWORD_ONLY)


FUSION_RULES: dict[str, FusionRule] = {}
"""The registry of fusion rules: name -> :class:`FusionRule`, in registration order."""

DEFAULT_FUSIONS: tuple[str, ...] = ("ds", "max", "last", "average", "vote", "sl_average",
                                     "ds_discount", "ds_calibrated")
"""The rules ``evar eval`` derives by default: the paper's Table 2, then the three rules for
correlated views."""


def register_fusion(name: str, rule: FusionRule) -> FusionRule:
    """Add ``rule`` to :data:`FUSION_RULES` under ``name`` (a name is registered once)."""
    if name in FUSION_RULES and FUSION_RULES[name] is not rule:
        raise ValueError(f"a fusion rule named {name!r} is already registered")
    FUSION_RULES[name] = rule
    return rule


def fusion_rule(name: str) -> FusionRule:
    """Look up a fusion rule by name; raises :class:`UnknownNameError` listing valid names."""
    try:
        return FUSION_RULES[name]
    except KeyError:
        raise UnknownNameError("fusion rule", name, list(FUSION_RULES)) from None


def bind_fusion(name: str, params: Mapping[str, float] | None = None) -> FusionRule:
    """The rule ``name`` with its parameters fixed: ``params`` over the rule's defaults.

    Raises:
        UnknownNameError: for an unknown rule.
        ValueError: for a parameter the rule does not take, or a value outside its domain.
    """
    rule = fusion_rule(name)
    params = dict(params or {})
    unknown = sorted(set(params) - set(rule.defaults))
    if unknown:
        takes = ", ".join(rule.defaults) or "none"
        raise ValueError(f"fusion rule {name!r} takes no parameter {unknown[0]!r} "
                         f"(parameters: {takes})")
    if not rule.defaults:
        return rule
    values = {**rule.defaults, **params}
    if rule.check is not None:
        rule.check(**values)

    def bound(function: Callable[..., Any]) -> Callable[..., Any]:
        taken = {name: values[name] for name in _keywords(function)}
        return functools.partial(function, **taken) if taken else function

    return FusionRule(bound(rule.start), bound(rule.update), bound(rule.read), rule.summary)


def _as_opinion(belief: Tensor, uncertainty: Tensor) -> Opinion:
    return Opinion(belief, uncertainty)


def _identity(state: Opinion) -> Opinion:
    return state


def _ds_update(state: Opinion, belief: Tensor, uncertainty: Tensor) -> Opinion:
    return ds_combine(state.belief, state.uncertainty, belief, uncertainty)


def _max_update(state: Opinion, belief: Tensor, uncertainty: Tensor) -> Opinion:
    """Keep the step whose top belief is highest (the earliest on ties)."""
    better = belief.amax(dim=-1) > state.belief.amax(dim=-1)
    return Opinion(torch.where(better.unsqueeze(-1), belief, state.belief),
                   torch.where(better, uncertainty, state.uncertainty))


def _replace(state: Opinion, belief: Tensor, uncertainty: Tensor) -> Opinion:
    return Opinion(belief, uncertainty)


def _sums_start(belief: Tensor, uncertainty: Tensor) -> dict[str, Tensor]:
    return {"belief": belief, "unc": uncertainty, "steps": torch.ones_like(uncertainty)}


def _sums_update(state: dict[str, Tensor], belief: Tensor, uncertainty: Tensor
                 ) -> dict[str, Tensor]:
    return {"belief": state["belief"] + belief, "unc": state["unc"] + uncertainty,
            "steps": state["steps"] + 1}


def _mean_read(state: dict[str, Tensor]) -> Opinion:
    return Opinion(state["belief"] / state["steps"].unsqueeze(-1), state["unc"] / state["steps"])


def _vote_winner(votes: Tensor, summed_belief: Tensor) -> Tensor:
    """Class with most votes; ties go to the larger summed belief (then the lower index)."""
    most = votes.amax(dim=-1, keepdim=True)
    tied_belief = torch.where(votes == most, summed_belief, torch.full_like(summed_belief, -1.0))
    return tied_belief.argmax(dim=-1)


def _vote_start(belief: Tensor, uncertainty: Tensor) -> dict[str, Tensor]:
    num_classes = belief.shape[-1]
    zeros = {"belief": torch.zeros_like(belief), "votes": torch.zeros_like(belief),
             "belief_by_vote": belief.new_zeros((*belief.shape, num_classes)),
             "unc_by_vote": torch.zeros_like(belief)}
    return _vote_update(zeros, belief, uncertainty)


def _vote_update(state: dict[str, Tensor], belief: Tensor, uncertainty: Tensor
                 ) -> dict[str, Tensor]:
    """Per class voted for: the votes and the sums of the voters' opinions. A vacuous view
    (no belief: a target not yet seen) casts no vote."""
    choice = torch.nn.functional.one_hot(belief.argmax(dim=-1), belief.shape[-1]).to(belief.dtype)
    choice = choice * (belief.amax(dim=-1, keepdim=True) > 0).to(belief.dtype)
    return {"belief": state["belief"] + belief, "votes": state["votes"] + choice,
            "belief_by_vote": state["belief_by_vote"]
            + choice.unsqueeze(-1) * belief.unsqueeze(-2),  # [..., K voted, K]
            "unc_by_vote": state["unc_by_vote"] + choice * uncertainty.unsqueeze(-1)}


def _vote_read(state: dict[str, Tensor]) -> Opinion:
    """The mean opinion of the steps that voted for the winning class (vacuous where no step
    voted)."""
    winner = _vote_winner(state["votes"], state["belief"])
    num_classes = state["votes"].shape[-1]
    count = state["votes"].gather(-1, winner.unsqueeze(-1))  # [..., 1]
    index = winner.unsqueeze(-1).unsqueeze(-1).expand(*winner.shape, 1, num_classes)
    summed = state["belief_by_vote"].gather(-2, index).squeeze(-2)
    unc = state["unc_by_vote"].gather(-1, winner.unsqueeze(-1)).squeeze(-1)
    voters = count.clamp(min=1)
    return Opinion(summed / voters,
                   torch.where(count.squeeze(-1) > 0, unc / voters.squeeze(-1), 1.0))


def _discounted_start(belief: Tensor, uncertainty: Tensor, *, w: float) -> Opinion:
    return discount(belief, uncertainty, w)


def _discounted_update(state: Opinion, belief: Tensor, uncertainty: Tensor, *, w: float
                       ) -> Opinion:
    return ds_combine(state.belief, state.uncertainty, *discount(belief, uncertainty, w))


def _mapped_read(state: Opinion, *, gamma: float, log_c: float) -> Opinion:
    return evidence_map(*state, gamma=gamma, log_c=log_c)


def _abf_start(belief: Tensor, uncertainty: Tensor) -> dict[str, Tensor]:
    dogmatic = uncertainty < torch.finfo(uncertainty.dtype).tiny
    return {"belief": belief, "unc": torch.where(dogmatic, 0.0, uncertainty),
            "steps": torch.ones_like(uncertainty), "dogmatic": dogmatic.to(uncertainty.dtype)}


def _abf_update(state: dict[str, Tensor], belief: Tensor, uncertainty: Tensor
                ) -> dict[str, Tensor]:
    """Averaging belief fusion of the ``n`` steps so far (fused ``b_n, u_n``) with one more.

    Over steps ``i``: ``b = sum(b_i / u_i) / sum(1 / u_i)`` and ``u = n / sum(1 / u_i)`` (the
    evidence averaged), here as ``b = (n b_n u + b u_n) / (n u + u_n)`` and
    ``u = (n + 1) u_n u / (n u + u_n)``, which never divide by a small u. Dogmatic opinions
    (u = 0) are the limit: once one is seen, the fused opinion is the mean of the dogmatic
    ones and u = 0.
    """
    n, b_n, u_n, d = state["steps"], state["belief"], state["unc"], state["dogmatic"]
    new_dogmatic = uncertainty < torch.finfo(uncertainty.dtype).tiny
    old_dogmatic = d > 0
    both_open = ~new_dogmatic & ~old_dogmatic
    denom = torch.where(both_open, n * uncertainty + u_n, torch.ones_like(u_n))
    open_belief = (n.unsqueeze(-1) * b_n * uncertainty.unsqueeze(-1)
                   + belief * u_n.unsqueeze(-1)) / denom.unsqueeze(-1)
    open_unc = u_n * ((n + 1) * uncertainty / denom)
    dogmatic_belief = (d.unsqueeze(-1) * b_n + belief) / (d + 1).unsqueeze(-1)
    fused_belief = torch.where(both_open.unsqueeze(-1), open_belief,
                               torch.where(new_dogmatic.unsqueeze(-1),
                                           torch.where(old_dogmatic.unsqueeze(-1),
                                                       dogmatic_belief, belief), b_n))
    return {"belief": fused_belief, "unc": torch.where(both_open, open_unc, 0.0),
            "steps": n + 1, "dogmatic": d + new_dogmatic.to(d.dtype)}


def _abf_read(state: dict[str, Tensor]) -> Opinion:
    return Opinion(state["belief"], state["unc"])


register_fusion("ds", FusionRule(_as_opinion, _ds_update, _identity,
                                 "reduced Dempster-Shafer combination (paper Eq. 4)"))
register_fusion("max", FusionRule(_as_opinion, _max_update, _identity,
                                  "the step whose top belief is highest"))
register_fusion("last", FusionRule(_as_opinion, _replace, _identity, "the latest step"))
register_fusion("average", FusionRule(_sums_start, _sums_update, _mean_read,
                                      "the mean of the steps' opinions"))
register_fusion("vote", FusionRule(_vote_start, _vote_update, _vote_read,
                                   "majority class of the steps (ties: summed belief), the mean "
                                   "opinion of its voters"))
register_fusion("none", FusionRule(_as_opinion, _replace, _identity,
                                   "identity: the recognizer's own output at step t (for "
                                   "recognizers that fuse features over steps)"))
register_fusion("sl_average", FusionRule(_abf_start, _abf_update, _abf_read,
                                         "averaging belief fusion (subjective logic): the "
                                         "steps' evidence averaged, not summed"))
register_fusion("ds_discount", FusionRule(_discounted_start, _discounted_update, _identity,
                                          "ds on the steps' opinions with their evidence "
                                          "scaled by w (chosen on val rollouts)",
                                          defaults={"w": 1.0}, check=check_discount))
register_fusion("ds_calibrated", FusionRule(_as_opinion, _ds_update, _mapped_read,
                                            "ds, then its fused evidence E mapped to c E^gamma "
                                            "(chosen on val rollouts): ds's answers and "
                                            "ranking by u, recalibrated confidence",
                                            defaults={"gamma": 1.0, "log_c": 0.0},
                                            check=check_evidence_map))


def fuse(beliefs: Tensor, uncertainties: Tensor, rule: str = "ds",
         params: Mapping[str, float] | None = None) -> Opinion:
    """Fuse T per-step opinions into one by folding ``rule`` over the steps.

    Rules: ``ds`` folds :func:`ds_combine` over the steps (order-invariant, except after a
    total conflict: see there); ``max`` takes the
    single step whose top belief is highest; ``last`` the final step; ``average`` the mean of the
    per-step opinions; ``vote`` the majority class of the per-step argmaxes (ties broken by the
    summed belief) and returns the mean opinion of the steps that voted for it; ``none`` is the
    identity on the last step's output; ``sl_average`` is subjective logic's averaging belief
    fusion (the steps' evidence averaged: identical opinions fuse to themselves, for views
    that are not independent); ``ds_discount`` is ``ds`` on each step's opinion discounted by
    ``params["w"]`` (:func:`discount`; w = 1 is ``ds``); ``ds_calibrated`` is ``ds`` with the
    fused opinion passed through :func:`evidence_map` (``params["gamma"]``,
    ``params["log_c"]``; 1 and 0 are ``ds``).

    Args:
        beliefs: Tensor[T, ..., K].
        uncertainties: Tensor[T, ...].
        rule: a name in :data:`FUSION_RULES`.
        params: the rule's parameters (see :func:`bind_fusion`).

    Returns:
        ``Opinion(belief[..., K], uncertainty[...])``.
    """
    fold = bind_fusion(rule, params)
    return fold.read(fold_steps(beliefs, uncertainties, fold))


def fold_steps(beliefs: Tensor, uncertainties: Tensor, rule: FusionRule) -> State:
    """``rule``'s state after its ``start`` and ``update`` over the T steps of beliefs
    [T, ..., K] and uncertainties [T, ...] (``rule.read`` of it is :func:`fuse`'s answer).
    For a parametrised rule pass it bound (:func:`bind_fusion`), or unbound where its fold
    takes no parameter (:attr:`FusionRule.fold_params`), to read it with several."""
    _check_steps(beliefs, uncertainties)
    state = rule.start(beliefs[0], uncertainties[0])
    for step in range(1, beliefs.shape[0]):
        state = rule.update(state, beliefs[step], uncertainties[step])
    return state


class RunningFusion:
    """Online form of :func:`fuse`: feed one step at a time, read the fused opinion any time.

    ``RunningFusion(rule, params)``; ``update(belief[..., K], unc[...])`` returns the opinion
    fused over all steps so far, equal to ``fuse(stack(steps), rule, params)``. State is
    O(batch * K) except for ``vote``, which keeps per-class sums (O(batch * K * K)).
    """

    def __init__(self, rule: str = "ds", params: Mapping[str, float] | None = None) -> None:
        self.rule = rule
        self._fold = bind_fusion(rule, params)  # validates early
        self.reset()

    def reset(self) -> None:
        """Forget every step seen."""
        self.steps = 0
        self._state: State = None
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
        self._state = (self._fold.start(belief, uncertainty) if self.steps == 0
                       else self._fold.update(self._state, belief, uncertainty))
        self.steps += 1
        self._fused = self._fold.read(self._state)
        return self._fused
