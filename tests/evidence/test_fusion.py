import itertools

import pytest
import torch
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from evar.errors import UnknownNameError
from evar.evidence import (
    FUSION_RULES,
    FusionRule,
    Opinion,
    RunningFusion,
    bind_fusion,
    discount,
    ds_combine,
    evidence_map,
    fold_steps,
    fuse,
    opinion,
    register_fusion,
    vacuous_opinion,
)
from tests.evidence.strategies import evidence, opinions, raw_opinions

F64 = torch.float64


def paper_formula(ba, ua, bb, ub):
    """Eq. 4 of the paper written literally, with the explicit conflict sum over i != q."""
    k = ba.shape[-1]
    conflict = sum(ba[i] * bb[q] for i, q in itertools.product(range(k), repeat=2) if i != q)
    norm = 1 - conflict
    return (ba * bb + ba * ub + bb * ua) / norm, ua * ub / norm


def test_ds_hand_computed_k3():
    # a = (0.5, 0.2, 0.1 | u 0.2), b = (0.3, 0.3, 0.0 | u 0.4)
    ba, ua = torch.tensor([0.5, 0.2, 0.1], dtype=F64), torch.tensor(0.2, dtype=F64)
    bb, ub = torch.tensor([0.3, 0.3, 0.0], dtype=F64), torch.tensor(0.4, dtype=F64)
    # conflict = sum_{i != q} a_i b_q = 0.8 * 0.6 - (0.15 + 0.06 + 0) = 0.27 -> N = 0.73
    # numerators: 0.15 + 0.2 + 0.06 = 0.41; 0.06 + 0.08 + 0.06 = 0.20; 0 + 0.04 + 0 = 0.04
    b, u = ds_combine(ba, ua, bb, ub)
    expected = torch.tensor([0.41, 0.20, 0.04], dtype=F64) / 0.73
    torch.testing.assert_close(b, expected, atol=1e-12, rtol=0)
    assert abs(float(u) - 0.08 / 0.73) < 1e-12


@given(opinions(), opinions())
def test_ds_matches_paper_formula_float64(a, b):
    fused_b, fused_u = ds_combine(*a, *b)
    ref_b, ref_u = paper_formula(*a, *b)
    assert torch.allclose(fused_b, ref_b, atol=1e-6, rtol=0)
    assert abs(float(fused_u - ref_u)) < 1e-6


@given(raw_opinions(), raw_opinions())
def test_ds_masses_valid_for_any_opinions(a, b):
    fused_b, fused_u = ds_combine(*a, *b)
    assert torch.isfinite(fused_b).all() and torch.isfinite(fused_u)
    assert abs(float(fused_b.sum() + fused_u) - 1) < 1e-9
    assert torch.all((fused_b >= 0) & (fused_b <= 1)) and 0 <= float(fused_u) <= 1
    assert float(fused_u) <= min(float(a[1]), float(b[1])) + 1e-12


@given(raw_opinions(), raw_opinions())
def test_ds_commutative(a, b):
    ab, ba = ds_combine(*a, *b), ds_combine(*b, *a)
    assert torch.allclose(ab.belief, ba.belief, atol=1e-12)
    assert torch.allclose(ab.uncertainty, ba.uncertainty, atol=1e-12)


@given(opinions(), opinions(), opinions())
def test_ds_associative(a, b, c):
    left = ds_combine(*ds_combine(*a, *b), *c)
    right = ds_combine(*a, *ds_combine(*b, *c))
    assert torch.allclose(left.belief, right.belief, atol=1e-9)
    assert torch.allclose(left.uncertainty, right.uncertainty, atol=1e-9)


@given(raw_opinions())
def test_vacuous_is_identity(a):
    vb, vu = vacuous_opinion((), 3, dtype=F64)
    for fused in (ds_combine(*a, vb, vu), ds_combine(vb, vu, *a)):
        assert torch.allclose(fused.belief, a[0], atol=1e-12)
        assert torch.allclose(fused.uncertainty, a[1], atol=1e-12)


@given(st.floats(0.01, 0.99), st.floats(0.01, 0.99), st.integers(0, 2), st.integers(0, 2))
def test_lower_uncertainty_wins_between_single_class_opinions(ua, ub, ka, kb):
    assume(ka != kb and abs(ua - ub) >= 1e-6)
    ba = torch.zeros(3, dtype=F64)
    ba[ka] = 1 - ua
    bb = torch.zeros(3, dtype=F64)
    bb[kb] = 1 - ub
    fused = ds_combine(ba, torch.tensor(ua, dtype=F64), bb, torch.tensor(ub, dtype=F64))
    assert int(fused.belief.argmax()) == (ka if ua < ub else kb)


@pytest.mark.parametrize("dtype", [torch.float32, torch.float64])
@pytest.mark.parametrize("scale", [0.0, 1e-30, 1e-45])
def test_total_conflict_is_finite_and_defined(dtype, scale):
    # two certain opinions on different classes: Dempster's rule is undefined (N = 0)
    ba = torch.tensor([1.0, 0.0, 0.0], dtype=dtype)
    bb = torch.tensor([0.0, 1.0, 0.0], dtype=dtype)
    u = torch.tensor(scale, dtype=dtype)
    fused = ds_combine(ba - u, u, bb - u, u)
    assert torch.isfinite(fused.belief).all() and torch.isfinite(fused.uncertainty)
    assert abs(float(fused.belief.sum() + fused.uncertainty) - 1) < 1e-5
    if scale == 0.0:  # documented fallback: the mean of the two opinions
        torch.testing.assert_close(fused.belief, torch.tensor([0.5, 0.5, 0.0], dtype=dtype))


@pytest.mark.parametrize("dtype", [torch.float32, torch.float64])
def test_near_total_conflict_float32_no_nan_in_fold(dtype):
    logits = torch.tensor([[80.0, -80, -80], [-80, 80, -80]] * 5, dtype=dtype)
    b, u = opinion(torch.exp(logits.clamp(-10, 10)).to(dtype) ** 8)
    fused = fuse(b, u, "ds")
    assert torch.isfinite(fused.belief).all() and torch.isfinite(fused.uncertainty).all()


@settings(max_examples=30)
@given(st.lists(evidence(), min_size=10, max_size=10), st.permutations(list(range(10))))
def test_ds_fold_permutation_invariant(steps, order):
    b, u = opinion(torch.stack(steps))
    fused = fuse(b, u, "ds")
    permuted = fuse(b[list(order)], u[list(order)], "ds")
    assert torch.allclose(fused.belief, permuted.belief, atol=1e-9)
    assert torch.allclose(fused.uncertainty, permuted.uncertainty, atol=1e-9)


def _steps():
    # T = 3 steps, batch 1, K = 3
    b = torch.tensor([[[0.6, 0.1, 0.1]], [[0.1, 0.5, 0.1]], [[0.1, 0.45, 0.3]]], dtype=F64)
    return b, 1 - b.sum(-1)


def test_rules_hand_computed():
    b, u = _steps()
    torch.testing.assert_close(fuse(b, u, "last").belief, b[-1])
    torch.testing.assert_close(fuse(b, u, "max").belief, b[0])  # top belief 0.6 at t=1
    torch.testing.assert_close(fuse(b, u, "average").belief, b.mean(0))
    torch.testing.assert_close(fuse(b, u, "average").uncertainty, u.mean(0))
    vote = fuse(b, u, "vote")  # class 1 wins 2 votes to 1; mean of steps 2 and 3
    torch.testing.assert_close(vote.belief, (b[1] + b[2]) / 2)
    torch.testing.assert_close(vote.uncertainty, (u[1] + u[2]) / 2)


def test_vote_tie_broken_by_summed_belief():
    # steps vote 0, 1, 2, 2, 0, 1 -> three-way tie; summed belief largest for class 2
    picks = [(0, 0.5), (1, 0.4), (2, 0.6), (2, 0.7), (0, 0.4), (1, 0.4)]
    b = torch.zeros(6, 1, 3, dtype=F64)
    for step, (k, mass) in enumerate(picks):
        b[step, 0, k] = mass
    fused = fuse(b, 1 - b.sum(-1), "vote")
    assert int(fused.belief.argmax()) == 2


def test_vacuous_views_cast_no_vote():
    # K = 4: three vacuous steps, then two that vote for class 2 (b = 0.6, 0.5)
    b = torch.zeros(5, 1, 4, dtype=F64)
    b[3, 0, 2], b[4, 0, 2] = 0.6, 0.5
    fused = fuse(b, 1 - b.sum(-1), "vote")
    torch.testing.assert_close(fused.belief[0], torch.tensor([0, 0, 0.55, 0], dtype=F64))
    torch.testing.assert_close(fused.uncertainty[0], torch.tensor(0.45, dtype=F64))
    nothing = fuse(torch.zeros(3, 1, 4, dtype=F64), torch.ones(3, 1, dtype=F64), "vote")
    assert float(nothing.belief.abs().sum()) == 0 and float(nothing.uncertainty) == 1


@pytest.mark.parametrize("rule", sorted(FUSION_RULES))
@given(st.lists(evidence(), min_size=1, max_size=10))
@settings(max_examples=25)
def test_every_rule_gives_valid_opinions_and_running_form_agrees(rule, steps):
    b, u = opinion(torch.stack(steps).unsqueeze(1))  # [T, 1, K]
    fused = fuse(b, u, rule)
    assert fused.belief.shape == (1, 3) and fused.uncertainty.shape == (1,)
    assert torch.allclose(fused.belief.sum(-1) + fused.uncertainty, torch.ones(1, dtype=F64))
    running = RunningFusion(rule)
    for t in range(b.shape[0]):
        online = running.update(b[t], u[t])
    assert torch.allclose(online.belief, fused.belief, atol=1e-9)
    assert torch.allclose(online.uncertainty, fused.uncertainty, atol=1e-9)
    assert running.steps == b.shape[0]


@given(st.lists(evidence(), min_size=2, max_size=10))
def test_ds_fused_uncertainty_not_above_any_step(steps):
    b, u = opinion(torch.stack(steps))
    assert float(fuse(b, u, "ds").uncertainty) <= float(u.min()) + 1e-12


def test_registering_a_rule_touches_one_registry():
    """A rule is one fold; fuse, RunningFusion and the CLI's names then know it."""
    rule = FusionRule(lambda b, u: (b, u), lambda s, b, u: (s[0] + b, s[1] * u),
                      lambda s: Opinion(s[0] / (s[0].sum(-1, keepdim=True) + s[1][..., None])
                                        * (1 - s[1][..., None]), s[1]), "test: product of u")
    register_fusion("test-product", rule)
    try:
        b, u = _steps()
        fused = fuse(b, u, "test-product")
        assert torch.allclose(fused.uncertainty, u.prod(0))
        running = RunningFusion("test-product")
        for t in range(b.shape[0]):
            online = running.update(b[t], u[t])
        assert torch.allclose(online.uncertainty, fused.uncertainty)
        assert "test-product" in FUSION_RULES
        with pytest.raises(ValueError, match="already registered"):
            register_fusion("test-product", FUSION_RULES["ds"])
    finally:
        del FUSION_RULES["test-product"]


def test_none_is_the_identity_on_each_step():
    b, u = _steps()
    running = RunningFusion("none")
    for t in range(b.shape[0]):
        online = running.update(b[t], u[t])
        assert torch.equal(online.belief, b[t]) and torch.equal(online.uncertainty, u[t])


def test_unknown_rule_and_bad_shapes():
    b, u = _steps()
    with pytest.raises(UnknownNameError,
                       match="valid: ds, max, last, average, vote, none, sl_average, ds_disc"):
        fuse(b, u, "mean")
    with pytest.raises(ValueError, match="uncertainties must be shaped"):
        fuse(b, u[:, :, None], "ds")
    with pytest.raises(UnknownNameError):
        RunningFusion("nope")
    with pytest.raises(ValueError, match="before any update"):
        _ = RunningFusion("ds").value


def test_discount_hand_computed_and_equal_to_scaled_evidence():
    # evidence (2, 0, 1), K = 3: S = 6, b = (1/3, 0, 1/6), u = 1/2; w = 1/2 gives evidence
    # (1, 0, 1/2), S = 4.5: b = (2/9, 0, 1/9), u = 2/3 (D = 1/2 * 1/2 + 1/2 = 3/4)
    b, u = opinion(torch.tensor([2.0, 0.0, 1.0], dtype=F64))
    d = discount(b, u, 0.5)
    torch.testing.assert_close(d.belief, torch.tensor([2 / 9, 0.0, 1 / 9], dtype=F64))
    assert float(d.uncertainty) == pytest.approx(2 / 3, abs=1e-15)
    for prior in (1.0, 0.1):  # the prior weight cancels
        e = torch.tensor([5.0, 1.0, 0.5], dtype=F64)
        scaled = opinion(0.3 * e, prior_weight=prior)
        torch.testing.assert_close(tuple(discount(*opinion(e, prior_weight=prior), 0.3)),
                                   tuple(scaled))
    dogmatic = discount(torch.tensor([0.2, 0.8], dtype=F64), torch.tensor(0.0, dtype=F64), 0.1)
    torch.testing.assert_close(dogmatic.belief, torch.tensor([0.2, 0.8], dtype=F64))
    for bad in (0.0, -0.5, 1.5):
        with pytest.raises(ValueError, match=r"w must be in \(0, 1\]"):
            discount(b, u, bad)


@given(st.lists(raw_opinions(), min_size=1, max_size=8))
@settings(max_examples=40)
def test_discount_w1_equals_ds(steps):
    b = torch.stack([s[0] for s in steps]).unsqueeze(1)
    u = torch.stack([s[1] for s in steps]).unsqueeze(1)
    ds, discounted = fuse(b, u, "ds"), fuse(b, u, "ds_discount", {"w": 1.0})
    torch.testing.assert_close(discounted.belief, ds.belief, atol=1e-12, rtol=0)
    torch.testing.assert_close(discounted.uncertainty, ds.uncertainty, atol=1e-12, rtol=0)


@given(st.lists(evidence(), min_size=2, max_size=8), st.floats(0.05, 0.95))
@settings(max_examples=40)
def test_discounting_keeps_more_uncertainty_than_ds(steps, w):
    b, u = opinion(torch.stack(steps))
    discounted = fuse(b, u, "ds_discount", {"w": w})
    assert float(discounted.uncertainty) >= float(fuse(b, u, "ds").uncertainty) - 1e-12
    assert float(discounted.belief.sum() + discounted.uncertainty) == pytest.approx(1.0)


def test_evidence_map_hand_computed():
    # K = 3, b = (0.6, 0.2, 0.1), u = 0.1: E = 3 * 0.9 / 0.1 = 27, class shares b / 0.9;
    # gamma 0.5, ln c 1: c E^gamma = e * sqrt(27), u' = 3 / (3 + e sqrt(27))
    b = torch.tensor([[0.6, 0.2, 0.1], [0.0, 0.0, 0.0], [0.7, 0.3, 0.0]], dtype=F64)
    u = torch.tensor([0.1, 1.0, 0.0], dtype=F64)
    mapped = evidence_map(b, u, gamma=0.5, log_c=1.0)
    expected_u = 3 / (3 + torch.e * 27 ** 0.5)
    assert float(mapped.uncertainty[0]) == pytest.approx(expected_u, rel=1e-12)
    torch.testing.assert_close(mapped.belief[0], b[0] / 0.9 * (1 - expected_u))
    # vacuous (row 1) and dogmatic (row 2) opinions are returned as they are
    torch.testing.assert_close(mapped.belief[1:], b[1:], atol=0, rtol=0)
    torch.testing.assert_close(mapped.uncertainty[1:], u[1:], atol=0, rtol=0)
    identity = evidence_map(b, u, gamma=1.0, log_c=0.0)
    torch.testing.assert_close(tuple(identity), (b, u), atol=1e-12, rtol=0)
    # u near 0, as ds gives after ten agreeing views: finite, no overflow
    tiny = evidence_map(b[:1], torch.tensor([1e-300], dtype=F64), gamma=0.05, log_c=2.0)
    assert torch.isfinite(tiny.belief).all() and 0 < float(tiny.uncertainty) < 1
    for gamma, log_c in ((0.0, 0.0), (-1.0, 0.0), (float("inf"), 0.0), (0.5, float("inf"))):
        with pytest.raises(ValueError, match="finite gamma > 0 and a finite log_c"):
            evidence_map(b, u, gamma=gamma, log_c=log_c)


@given(st.integers(2, 6).flatmap(lambda t: st.lists(opinions(), min_size=3 * t,
                                                    max_size=3 * t)),
       st.floats(0.02, 1.0), st.floats(-12.0, 12.0))
@settings(max_examples=40)
def test_ds_calibrated_keeps_ds_answers_and_its_ranking_by_u(views, gamma, log_c):
    b = torch.stack([v[0] for v in views]).reshape(-1, 3, 3)  # [T, 3 episodes, K]
    u = torch.stack([v[1] for v in views]).reshape(-1, 3)
    ds = fuse(b, u, "ds")
    mapped = fuse(b, u, "ds_calibrated", {"gamma": gamma, "log_c": log_c})
    torch.testing.assert_close(tuple(mapped), tuple(evidence_map(*ds, gamma=gamma,
                                                                 log_c=log_c)))
    assert float((mapped.belief.sum(-1) + mapped.uncertainty - 1).abs().max()) < 1e-9
    answered = ds.belief.amax(-1) > 0
    assert torch.equal(mapped.belief.argmax(-1)[answered], ds.belief.argmax(-1)[answered])
    order = torch.argsort(ds.uncertainty)  # the map is increasing in u
    assert bool((mapped.uncertainty[order].diff() >= -1e-12).all())
    defaults = fuse(b, u, "ds_calibrated")
    torch.testing.assert_close(tuple(defaults), tuple(ds), atol=1e-9, rtol=0)


def test_sl_average_hand_computed():
    # evidence (2, 0, 1) and (4, 2, 0) average to (3, 1, 0.5): S = 7.5, u = 0.4
    e = torch.tensor([[2.0, 0.0, 1.0], [4.0, 2.0, 0.0]], dtype=F64)
    b, u = opinion(e)
    fused = fuse(b, u, "sl_average")
    torch.testing.assert_close(fused.belief, torch.tensor([0.4, 2 / 15, 1 / 15], dtype=F64))
    assert float(fused.uncertainty) == pytest.approx(0.4, abs=1e-15)
    # Josang's two-source form: b = (b_A u_B + b_B u_A) / (u_A + u_B), u = 2 u_A u_B / (...)
    ua, ub = u
    torch.testing.assert_close(fused.belief, (b[0] * ub + b[1] * ua) / (ua + ub))
    # dogmatic opinions dominate, and are averaged among themselves
    bd = torch.tensor([[0.5, 0.2, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]], dtype=F64)
    ud = torch.tensor([0.3, 0.0, 0.0], dtype=F64)
    dogma = fuse(bd, ud, "sl_average")
    torch.testing.assert_close(dogma.belief, torch.tensor([0.5, 0.0, 0.5], dtype=F64))
    assert float(dogma.uncertainty) == 0.0


@given(evidence(), st.integers(1, 10))
@settings(max_examples=40)
def test_sl_average_of_identical_opinions_is_that_opinion(e, steps):
    b, u = opinion(e)
    fused = fuse(b.expand(steps, -1), u.expand(steps), "sl_average")
    torch.testing.assert_close(fused.belief, b, atol=1e-12, rtol=1e-12)
    torch.testing.assert_close(fused.uncertainty, u, atol=1e-12, rtol=1e-12)


@given(st.lists(raw_opinions(), min_size=1, max_size=8), st.permutations(range(8)))
@settings(max_examples=40)
def test_sl_average_is_valid_order_invariant_and_between_the_steps(steps, order):
    b = torch.stack([s[0] for s in steps])
    u = torch.stack([s[1] for s in steps])
    fused = fuse(b, u, "sl_average")
    assert float(fused.belief.sum() + fused.uncertainty) == pytest.approx(1.0, abs=1e-9)
    assert float(fused.belief.min()) >= 0 and 0 <= float(fused.uncertainty) <= 1
    assert float(u.min()) - 1e-12 <= float(fused.uncertainty) <= float(u.max()) + 1e-12
    index = [i for i in order if i < len(steps)]
    permuted = fuse(b[index], u[index], "sl_average")
    torch.testing.assert_close(permuted.belief, fused.belief, atol=1e-9, rtol=1e-9)


def test_rule_parameters_are_checked():
    b, u = _steps()
    with pytest.raises(ValueError, match="takes no parameter 'w'"):
        fuse(b, u, "ds", {"w": 0.5})
    with pytest.raises(ValueError, match="takes no parameter 'v'"):
        RunningFusion("ds_discount", {"v": 0.5})
    with pytest.raises(ValueError, match=r"w must be in \(0, 1\]"):
        fuse(b, u, "ds_discount", {"w": 2.0})
    with pytest.raises(ValueError, match=r"w must be in \(0, 1\]"):  # at binding, unused yet
        bind_fusion("ds_discount", {"w": float("nan")})
    with pytest.raises(ValueError, match="finite gamma > 0"):
        RunningFusion("ds_calibrated", {"gamma": 0.0})
    assert bind_fusion("ds") is FUSION_RULES["ds"]
    running = RunningFusion("ds_discount", {"w": 0.5})
    for t in range(b.shape[0]):
        online = running.update(b[t], u[t])
    torch.testing.assert_close(tuple(online), tuple(fuse(b, u, "ds_discount", {"w": 0.5})))


def test_a_fold_without_parameters_is_read_with_any():
    b, u = _steps()
    assert FUSION_RULES["ds_calibrated"].fold_params == frozenset()
    assert FUSION_RULES["ds_discount"].fold_params == {"w"}
    state = fold_steps(b, u, FUSION_RULES["ds_calibrated"])  # the unbound fold: ds's
    torch.testing.assert_close(tuple(state), tuple(fuse(b, u, "ds")))
    for params in ({"gamma": 0.5, "log_c": 1.0}, {"gamma": 0.07, "log_c": -3.0}):
        read = bind_fusion("ds_calibrated", params).read(state)
        torch.testing.assert_close(tuple(read), tuple(fuse(b, u, "ds_calibrated", params)))
