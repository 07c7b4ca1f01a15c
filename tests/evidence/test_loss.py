import math

import pytest
import torch
from hypothesis import given
from hypothesis import strategies as st

from evar.errors import UnknownNameError
from evar.evidence import edl_loss, evidence_from_logits, kl_to_prior


def test_fit_term_hand_computed_k3():
    # evidence (2, 0, 1), target 0 -> alpha (3, 1, 2), S = 6: log 6 - log 3 = log 2
    e = torch.tensor([[2.0, 0.0, 1.0]], dtype=torch.float64)
    loss = edl_loss(e, torch.tensor([0]), step=0, activation="none")
    assert abs(float(loss) - math.log(2)) < 1e-12


def test_kl_hand_computed_and_annealing():
    # alpha~ for target 0 of alpha (3, 1, 2) is (1, 1, 2): KL(Dir(1,1,2) || Dir(1,1,1))
    # = lgamma(4) - lgamma(3) - lgamma(2) + (2 - 1) * (digamma(2) - digamma(4)) = log 3 - 5/6
    kl = kl_to_prior(torch.tensor([1.0, 1.0, 2.0], dtype=torch.float64))
    assert abs(float(kl) - (math.log(3) - 5 / 6)) < 1e-12
    e = torch.tensor([[2.0, 0.0, 1.0]], dtype=torch.float64)
    target = torch.tensor([0])
    half = edl_loss(e, target, step=5, annealing_steps=10, activation="none")
    full = edl_loss(e, target, step=50, annealing_steps=10, activation="none")
    assert abs(float(half) - (math.log(2) + 0.5 * float(kl))) < 1e-12
    assert abs(float(full) - (math.log(2) + float(kl))) < 1e-12


def test_kl_zero_at_uniform():
    assert abs(float(kl_to_prior(torch.ones(27, dtype=torch.float64)))) < 1e-12


@pytest.mark.parametrize("activation", ["exp", "softplus", "relu"])
@given(st.lists(st.floats(-200, 200), min_size=3, max_size=3), st.integers(0, 2),
       st.integers(0, 100))
def test_gradients_finite(activation, logits, target, step):
    x = torch.tensor([logits], requires_grad=True)
    edl_loss(x, torch.tensor([target]), step, activation=activation).backward()
    assert x.grad is not None and torch.isfinite(x.grad).all()


@given(st.lists(st.floats(0, 50), min_size=3, max_size=3), st.integers(0, 2),
       st.floats(0.5, 100), st.integers(0, 20))
def test_loss_decreases_when_true_evidence_grows(evidence, target, extra, step):
    e = torch.tensor([evidence], dtype=torch.float64)
    more = e.clone()
    more[0, target] += extra
    y = torch.tensor([target])
    assert float(edl_loss(more, y, step, activation="none")) < float(
        edl_loss(e, y, step, activation="none"))


def test_exp_activation_is_clamped_above_only():
    e = evidence_from_logits(torch.tensor([1000.0, -20.0]), "exp", clamp=10)
    assert torch.allclose(e, torch.tensor([math.exp(10), math.exp(-20)]))
    x = torch.tensor([[-30.0, -30.0, -30.0]], requires_grad=True)
    edl_loss(x, torch.tensor([0]), 0).backward()
    assert x.grad[0, 0] < 0  # a very negative true-class logit still gets pushed up


def test_bad_arguments():
    x, y = torch.zeros(2, 3), torch.tensor([0, 1])
    with pytest.raises(UnknownNameError, match="evidence activation 'sigmoid'"):
        edl_loss(x, y, 0, activation="sigmoid")
    with pytest.raises(ValueError, match="annealing_steps"):
        edl_loss(x, y, 0, annealing_steps=0)
    with pytest.raises(ValueError, match="outputs must be"):
        edl_loss(x, torch.tensor([0]), 0)
    assert edl_loss(x, y, 0, reduction="none").shape == (2,)


E = torch.tensor([[2.0, 0.0, 1.0]], dtype=torch.float64)
Y = torch.tensor([0])


def test_kl_weight_zero_turns_the_regulariser_off():
    # alpha (3, 1, 2): fit log 2; KL(Dir(1, 1, 2) || Dir(1)) = log 3 - 5/6
    off = edl_loss(E, Y, step=50, annealing_steps=10, activation="none", kl_weight=0.0)
    assert abs(float(off) - math.log(2)) < 1e-12
    half = edl_loss(E, Y, step=50, annealing_steps=10, activation="none", kl_weight=0.5)
    assert abs(float(half) - (math.log(2) + 0.5 * (math.log(3) - 5 / 6))) < 1e-12


def test_zero_evidence_correction_hand_computed():
    # logits (log 3, 0, 0): evidence (3, 1, 1), alpha (4, 2, 2), S = 8; fit log 8 - log 4;
    # nu = K / S = 3/8 (detached): loss = log 2 - 3/8 log 3, d loss / d z_y = (3/8 - 3/4) - 3/8
    z = torch.tensor([[math.log(3), 0.0, 0.0]], dtype=torch.float64, requires_grad=True)
    loss = edl_loss(z, Y, 0, zero_evidence_correction=True)
    assert abs(float(loss.detach()) - (math.log(2) - 3 / 8 * math.log(3))) < 1e-12
    loss.backward()
    assert abs(float(z.grad[0, 0]) + 0.75) < 1e-12
    # in a zero-evidence region (relu below 0) only the correction moves the true logit
    x = torch.full((1, 3), -5.0, dtype=torch.float64, requires_grad=True)
    edl_loss(x, Y, 0, activation="relu").backward()
    assert float(x.grad[0, 0]) == 0.0
    x.grad = None
    edl_loss(x, Y, 0, activation="relu", zero_evidence_correction=True).backward()
    assert float(x.grad[0, 0]) == -1.0  # nu = K / S = 1 at zero evidence


def test_zero_evidence_correction_stops_at_the_exp_clamp():
    # past the clamp the evidence is flat: the correction must not keep raising the logit
    z = torch.tensor([[12.0, 0.0, 0.0]], dtype=torch.float64, requires_grad=True)
    edl_loss(z, Y, 0, kl_weight=0.0, zero_evidence_correction=True).backward()
    assert float(z.grad[0, 0]) == 0.0
    below = edl_loss(torch.tensor([[12.0, 0.0, 0.0]], dtype=torch.float64), Y, 0,
                     kl_weight=0.0, zero_evidence_correction=True)
    at = edl_loss(torch.tensor([[10.0, 0.0, 0.0]], dtype=torch.float64), Y, 0,
                  kl_weight=0.0, zero_evidence_correction=True)
    assert float(below) == float(at)  # bounded below: the same loss past the clamp
    with pytest.raises(ValueError, match="before the activation"):
        edl_loss(E, Y, 0, activation="none", zero_evidence_correction=True)


def test_redl_fit_and_prior_weight_hand_computed():
    # lambda = 1: alpha (3, 1, 2), S = 6, p = (1/2, 1/6, 1/3): (1/2)^2 + (1/6)^2 + (1/3)^2
    one = edl_loss(E, Y, 0, activation="none", fit="redl")
    assert abs(float(one) - 7 / 18) < 1e-12
    # lambda = 1/2: alpha (5/2, 1/2, 3/2), S = 9/2, p = (5/9, 1/9, 1/3): 26/81
    relaxed = edl_loss(E, Y, 0, activation="none", fit="redl", prior_weight=0.5)
    assert abs(float(relaxed) - 26 / 81) < 1e-12
    # annealed KL to Dir(1/2): alpha~ = (1/2, 1/2, 3/2), KL = log 3 - 2/3
    kl = kl_to_prior(torch.tensor([0.5, 0.5, 1.5], dtype=torch.float64), 0.5)
    assert abs(float(kl) - (math.log(3) - 2 / 3)) < 1e-12
    full = edl_loss(E, Y, 20, annealing_steps=10, activation="none", fit="redl",
                    prior_weight=0.5)
    assert abs(float(full) - (26 / 81 + math.log(3) - 2 / 3)) < 1e-12
    # the log fit with lambda = 1/2: log S - log alpha_y = log(9/2) - log(5/2)
    log_fit = edl_loss(E, Y, 0, activation="none", prior_weight=0.5)
    assert abs(float(log_fit) - math.log(9 / 5)) < 1e-12
    assert abs(float(kl_to_prior(torch.full((4,), 0.3, dtype=torch.float64), 0.3))) < 1e-12


def test_variant_arguments_are_checked():
    x, y = torch.zeros(2, 3), torch.tensor([0, 1])
    with pytest.raises(UnknownNameError, match="EDL fit term 'mse'"):
        edl_loss(x, y, 0, fit="mse")
    with pytest.raises(ValueError, match="kl_weight must be >= 0 and prior_weight > 0"):
        edl_loss(x, y, 0, kl_weight=-1.0)
    with pytest.raises(ValueError, match="kl_weight must be >= 0 and prior_weight > 0"):
        edl_loss(x, y, 0, prior_weight=0.0)
