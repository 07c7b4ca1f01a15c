import pytest
import torch
from hypothesis import given
from hypothesis import strategies as st

from evar.evidence import opinion, projected_probability, vacuous_opinion
from tests.evidence.strategies import evidence


def test_hand_computed_k3():
    # e = (2, 0, 1): S = 3 + 3 = 6 -> b = (1/3, 0, 1/6), u = 3/6
    b, u = opinion(torch.tensor([2.0, 0.0, 1.0], dtype=torch.float64))
    torch.testing.assert_close(b, torch.tensor([1 / 3, 0.0, 1 / 6], dtype=torch.float64),
                               atol=1e-12, rtol=0)
    assert u.shape == ()
    assert abs(float(u) - 0.5) < 1e-12


def test_batch_shape_and_zero_evidence_is_vacuous():
    b, u = opinion(torch.zeros(4, 5, 3))
    assert b.shape == (4, 5, 3) and u.shape == (4, 5)
    assert torch.all(b == 0) and torch.all(u == 1)


@given(evidence())
def test_masses_sum_to_one_and_lie_in_unit_interval(e):
    b, u = opinion(e)
    assert abs(float(b.sum() + u) - 1.0) < 1e-12
    assert torch.all((b >= 0) & (b <= 1)) and 0 < float(u) <= 1


@given(evidence(), st.floats(1.0, 100.0))
def test_more_evidence_lowers_uncertainty(e, factor):
    _, u = opinion(e)
    _, u_more = opinion(e * factor + 1.0)
    assert float(u_more) < float(u)


@pytest.mark.parametrize("bad", [float("nan"), float("inf"), -1.0])
def test_invalid_evidence_raises(bad):
    with pytest.raises(ValueError, match="evidence"):
        opinion(torch.tensor([1.0, bad, 0.0]))


def test_vacuous_opinion():
    b, u = vacuous_opinion((2,), 27, dtype=torch.float64)
    assert b.shape == (2, 27) and b.dtype == torch.float64
    assert torch.all(u == 1)


def test_prior_weight_hand_computed_and_projected_probability():
    # e = (2, 0, 1), lambda = 1/2: S = 3 + 3/2 -> b = (4/9, 0, 2/9), u = lambda K / S = 1/3;
    # b + u / K = (5/9, 1/9, 1/3) = (e + lambda) / S
    b, u = opinion(torch.tensor([2.0, 0.0, 1.0], dtype=torch.float64), prior_weight=0.5)
    torch.testing.assert_close(b, torch.tensor([4 / 9, 0.0, 2 / 9], dtype=torch.float64))
    assert abs(float(u) - 1 / 3) < 1e-12
    torch.testing.assert_close(projected_probability(b, u),
                               torch.tensor([5 / 9, 1 / 9, 1 / 3], dtype=torch.float64))
    with pytest.raises(ValueError, match="prior_weight must be > 0"):
        opinion(torch.ones(3), prior_weight=0.0)
