"""The EDL variants of TrainConfig reach the loss, and the prior weight reaches inference."""

import json
import math

import numpy as np
import pytest
import torch
from safetensors import safe_open
from safetensors.torch import load_file, save_file

from evar.errors import ConfigError, UnknownNameError
from evar.recognition.checkpoint import load_recognizer, save_checkpoint
from evar.recognition.config import TrainConfig, load_train_config
from evar.recognition.inference import Predictor
from evar.recognition.model import build_recognizer
from evar.recognition.train import build_training, loss_fn

K = 27
LOGITS = torch.zeros(1, K)  # evidence exp(0) = 1 for every class
LABELS = torch.tensor([3])


@pytest.mark.parametrize("changes,iteration,expected", [
    # the paper's: alpha = 2, S = 54: log 54 - log 2, KL(Dir(1, 2, ..., 2) || Dir(1)) annealed in
    ({}, 0, math.log(27)),
    # KL off at full annealing: the fit term alone
    (dict(kl_weight=0.0), 10**6, math.log(27)),
    # R-EDL, lambda = 1/2: alpha = 3/2, S = 81/2, p = 1/27: (26/27)^2 + 26 / 27^2 = 26/27
    (dict(edl_fit="redl", prior_weight=0.5), 0, 26 / 27),
    # Pandey & Yu with logits 0: z_y = 0 adds nothing; with z_y = log 2 see below
    (dict(zero_evidence_correction=True), 0, math.log(27)),
])
def test_loss_fn_follows_the_config(changes, iteration, expected):
    config = TrainConfig(**changes)
    model = build_training(config)[0]
    assert float(loss_fn(model, LOGITS, LABELS, iteration, config)) == pytest.approx(
        expected, abs=1e-6)


def test_zero_evidence_correction_through_loss_fn():
    # z_y = log 2: alpha_y = 3, others 2, S = 55: log(55/3) - (27/55) log 2
    config = TrainConfig(zero_evidence_correction=True)
    logits = LOGITS.clone()
    logits[0, 3] = math.log(2)
    loss = loss_fn(build_training(config)[0], logits, LABELS, 0, config)
    assert float(loss) == pytest.approx(math.log(55 / 3) - 27 / 55 * math.log(2), abs=1e-6)


def test_variant_config_errors():
    with pytest.raises(UnknownNameError, match="edl_fit 'mse'"):
        TrainConfig(edl_fit="mse")
    with pytest.raises(ConfigError, match="kl_weight must be >= 0"):
        TrainConfig(kl_weight=-0.1)
    with pytest.raises(ConfigError, match="prior_weight"):
        TrainConfig(prior_weight=0.0)


def test_the_variant_configs_differ_from_default_only_in_the_loss():
    """And in the budget where a variant is also a shipped recognizer's config: the
    comparison sets its budget per run (shipped_results.sh: --iterations 300, then 1200)."""
    default = load_train_config("configs/recognizer/default.yaml")
    variants = {"edl-no-kl.yaml": {"kl_weight": 0.0, "iterations": 2400},
                "edl-zero-evidence.yaml": {"zero_evidence_correction": True},
                "redl.yaml": {"edl_fit": "redl", "prior_weight": 0.1}}
    for name, changes in variants.items():
        config = load_train_config(f"configs/recognizer/{name}")
        differ = {k: v for k, v in vars(config).items() if vars(default)[k] != v}
        assert differ == changes, name
    assert (default.edl_fit, default.kl_weight, default.prior_weight,
            default.zero_evidence_correction) == ("log", 1.0, 1.0, False)


def test_checkpoint_records_the_prior_weight_and_inference_uses_it(tmp_path):
    torch.manual_seed(0)
    model = build_training(TrainConfig(edl_fit="redl", prior_weight=0.5,
                                       channels_last=False))[0].eval()
    path = save_checkpoint(tmp_path / "redl.safetensors", model, resolution=(64, 80))
    loaded, meta = load_recognizer(path)
    assert json.loads(json.dumps(meta["model_config"]))["prior_weight"] == 0.5
    x, boxes = torch.rand(2, 3, 64, 80), torch.tensor([[5.0, 5.0, 40.0, 40.0]] * 2)
    with torch.no_grad():
        out = loaded(x, boxes)
    strength = out.evidence.sum(-1) + 0.5 * K
    torch.testing.assert_close(out.uncertainty, 0.5 * K / strength)
    torch.testing.assert_close(out.belief, out.evidence / strength[:, None])
    frames = (np.random.default_rng(0).random((2, 64, 80, 3)) * 255).astype(np.uint8)
    predicted = Predictor(loaded, compile="off", bf16=False)(frames, boxes.numpy())
    np.testing.assert_allclose(predicted["probability"],
                               predicted["belief"] + predicted["uncertainty"][:, None] / K,
                               rtol=1e-6)
    np.testing.assert_allclose(predicted["probability"].sum(1), 1.0, rtol=1e-6)


def test_a_checkpoint_saved_before_the_prior_weight_loads_with_lambda_1(tmp_path):
    good = save_checkpoint(tmp_path / "new.safetensors", build_recognizer().eval(),
                           resolution=(64, 80))
    with safe_open(str(good), "pt") as handle:
        meta = handle.metadata()
    config = json.loads(meta["model_config"])
    del config["prior_weight"]
    old = tmp_path / "old.safetensors"
    save_file(load_file(str(good)), str(old), metadata=meta | {"model_config": json.dumps(config)})
    model, _ = load_recognizer(old)
    assert model.config.prior_weight == 1.0 and model.head.prior_weight == 1.0


@pytest.mark.parametrize("base", ["edl-no-kl", "softmax"])
def test_the_colour_configs_differ_from_the_shipped_ones_only_in_colour(base):
    shipped = load_train_config(f"configs/recognizer/{base}.yaml")
    colour = load_train_config(f"configs/recognizer/{base}-colour.yaml")
    differ = {k: v for k, v in vars(colour).items() if vars(shipped)[k] != v}
    assert differ == {"hue_jitter": 0.08, "saturation_jitter": 0.3}
    assert (shipped.hue_jitter, shipped.saturation_jitter) == (0.0, 0.0)
