import sysconfig

import numpy as np
import pytest
import torch

from evar.errors import ConfigError
from evar.recognition.inference import Predictor, compile_mode_default, predict, resolve_compile
from evar.recognition.model import build_recognizer


@pytest.fixture(scope="module")
def frames():
    rng = np.random.default_rng(0)
    images = rng.integers(0, 256, (5, 64, 80, 3), dtype=np.uint8)
    boxes = np.array([[10, 10, 40, 50], [0, 0, 80, 64], [30, 20, 31, 21], [5, 5, 5, 30],
                      [60, 40, 79, 63]], np.float32)
    return images, boxes


@pytest.fixture(scope="module")
def model():
    torch.manual_seed(0)
    return build_recognizer().eval()


def test_outputs_do_not_depend_on_batching(model, frames):
    whole = predict(model, *frames, batch_size=5, bf16=False)
    split = predict(model, *frames, batch_size=2, bf16=False)
    for key in ("belief", "uncertainty", "probability", "error_score"):
        assert whole[key].dtype == np.float32 and len(whole[key]) == 5
        np.testing.assert_allclose(split[key], whole[key], atol=1e-5)
    assert whole["uncertainty"][3] == 1.0  # zero-area box: vacuous
    np.testing.assert_allclose(whole["probability"].sum(1), 1.0, atol=1e-5)


def test_static_batches_pad_the_last_one(model, frames):
    """The compiled path pads to batch_size; padded rows never reach the caller."""
    reference = predict(model, *frames, batch_size=4, bf16=False)
    predictor = Predictor(model, batch_size=4, bf16=False)
    calls = []

    def static(x, b):
        calls.append(len(x))
        return predictor._eager(x, b)

    predictor._compiled = static
    out = predictor(*frames)
    assert calls == [4, 4]  # 5 frames: one full batch and one padded from 1 to 4
    np.testing.assert_allclose(out["belief"], reference["belief"], atol=1e-5)


def test_a_failed_compile_falls_back_to_eager_once(model, frames):
    reference = predict(model, *frames, bf16=False)
    predictor = Predictor(model, bf16=False)

    def broken(x, b):
        raise RuntimeError("no compiler")

    predictor._compiled = broken
    with pytest.warns(RuntimeWarning, match="torch.compile failed"):
        out = predictor(*frames)
    assert not predictor.compiled
    np.testing.assert_allclose(out["belief"], reference["belief"], atol=1e-5)
    strict = Predictor(model, bf16=False)
    strict._compiled, strict._strict = broken, True
    with pytest.raises(RuntimeError, match="no compiler"):
        strict(*frames)
    working = Predictor(model, bf16=False)  # once a compiled batch ran, errors are real
    working._compiled = working._eager
    working(*frames)
    working._compiled = broken
    with pytest.raises(RuntimeError, match="no compiler"):
        working(*frames)


def test_mismatched_or_empty_input(model, frames):
    images, boxes = frames
    predictor = Predictor(model)
    with pytest.raises(ValueError, match="5 images but 4 boxes"):
        predictor(images, boxes[:4])
    empty = predictor(images[:0], boxes[:0])
    assert empty["belief"].shape == (0, 27) and empty["uncertainty"].shape == (0,)


def test_nan_input_is_refused_not_swallowed(model, frames):
    images, boxes = frames
    predictor = Predictor(model, bf16=False)
    predictor._compiled = predictor._eager
    with pytest.raises(ValueError, match="NaN"):
        predictor(images, np.full_like(boxes, np.nan))


def test_compile_modes(monkeypatch, tmp_path):
    assert resolve_compile("off") is False and resolve_compile("on") is True
    with pytest.raises(ConfigError, match="auto, on, off"):
        resolve_compile("fast")
    monkeypatch.setenv("EVAR_COMPILE", "sometimes")
    with pytest.raises(ConfigError, match="EVAR_COMPILE"):
        compile_mode_default()
    monkeypatch.setenv("EVAR_COMPILE", "OFF")
    assert compile_mode_default() == "off"
    real = sysconfig.get_paths
    monkeypatch.setattr(sysconfig, "get_paths", lambda: real() | {"include": str(tmp_path)})
    assert resolve_compile("auto") is False  # no Python.h
    monkeypatch.undo()
    monkeypatch.setenv("PATH", "")
    assert resolve_compile("auto") is False  # no C++ compiler on PATH


@pytest.mark.slow
def test_compiled_matches_eager_per_model(model, frames):
    """Frozen weights are per model: two compiled in one process each match their eager."""
    torch.manual_seed(1)
    other = build_recognizer().eval()
    for net in (model, other):
        eager = predict(net, *frames)
        predictor = Predictor(net, batch_size=4, compile="on")
        out = predictor(*frames)
        assert predictor.compiled
        np.testing.assert_allclose(out["belief"], eager["belief"], atol=2e-2)
        np.testing.assert_allclose(out["uncertainty"], eager["uncertainty"], atol=2e-2)
    images, boxes = frames
    with pytest.raises(ValueError, match="NaN"):  # through the compiled graph
        predictor(images[:4], np.full_like(boxes[:4], np.nan))


def test_device_is_named_and_checked(model, frames):
    on_cpu = Predictor(model, batch_size=5, bf16=False, device="cpu")
    assert on_cpu.device == torch.device("cpu")
    np.testing.assert_array_equal(on_cpu(*frames)["belief"],
                                  Predictor(model, batch_size=5, bf16=False)(*frames)["belief"])
    with pytest.raises(ConfigError, match="device must be one of cpu, cuda, got 'tpu'"):
        Predictor(model, device="tpu")
    if not torch.cuda.is_available():
        with pytest.raises(ConfigError, match="torch sees no CUDA GPU"):
            Predictor(model, device="cuda")


@pytest.mark.skipif(not torch.cuda.is_available(), reason="needs a CUDA GPU")
def test_cuda_matches_the_cpu(model, frames):
    cpu = Predictor(model, batch_size=5, bf16=False)(*frames)
    gpu = Predictor(model, batch_size=5, bf16=False, device="cuda")(*frames)
    for key in ("belief", "uncertainty"):
        np.testing.assert_allclose(gpu[key], cpu[key], atol=1e-3)


def test_bench_profile_reports_ours_and_torchvision(monkeypatch):
    from evar.bench import recognizer as bench

    monkeypatch.setitem(bench.PROFILES, "tiny", ("resnet18", 64, 80))
    row = bench.bench_profile("tiny", batches=(1, 2), train_batch=2, repeats=1)
    for batch in (1, 2):
        assert row[f"inference_per_s_b{batch}"] > 0 and row[f"torchvision_per_s_b{batch}"] > 0
        assert row[f"ratio_b{batch}"] > 0
    assert "compiled_per_s_b2" not in row and row["train_per_s"] > 0


def test_predictor_runs_a_model_built_from_your_own_modules(frames):
    """docs/RECOGNIZER.md: any stride-16 trunk and RoI head plug into QueryBoxRecognizer."""
    from torch import nn

    from evar.recognition.model import QueryBoxRecognizer, RecognizerConfig

    torch.manual_seed(0)
    trunk = nn.Sequential(nn.Conv2d(3, 8, 3, stride=4, padding=1), nn.BatchNorm2d(8), nn.ReLU(),
                          nn.Conv2d(8, 16, 3, stride=4, padding=1), nn.ReLU())
    head = nn.Sequential(nn.Conv2d(16, 32, 3, stride=2, padding=1), nn.BatchNorm2d(32))
    config = RecognizerConfig("resnet18", "evidential", 27, 10.0, 0, "full", 128, 2.0, 48.0)
    model = QueryBoxRecognizer(trunk, head, nn.Linear(32, 27), config).eval()
    images, boxes = frames
    out = Predictor(model, batch_size=2, compile="off")(images, boxes)
    with torch.no_grad():
        expected = model(torch.from_numpy(images).permute(0, 3, 1, 2).float() / 255,
                         torch.from_numpy(boxes))
    np.testing.assert_allclose(out["uncertainty"], expected.uncertainty.numpy(), atol=2e-2)
    assert out["uncertainty"][3] == 1.0  # the zero-width box: vacuous
    np.testing.assert_allclose(out["belief"].sum(1) + out["uncertainty"], 1.0, atol=1e-5)


def test_a_head_is_an_injected_module(frames):
    """The output head is a module passed to QueryBoxRecognizer, not a branch in forward."""
    from torch import nn

    from evar.recognition.model import (
        EvidentialHead,
        QueryBoxRecognizer,
        RecognizerOutput,
        SoftmaxHead,
        build_recognizer,
    )

    class Halved(nn.Module):  # e.g. a temperature: logits / 2, then softmax
        def forward(self, logits, valid):
            return SoftmaxHead()(logits / 2, valid)

    torch.manual_seed(0)
    base = build_recognizer(head="softmax").eval()
    assert isinstance(base.head, SoftmaxHead)
    assert isinstance(build_recognizer().head, EvidentialHead)
    custom = QueryBoxRecognizer(base.trunk, base.roi_head, base.classifier, base.config,
                                Halved()).eval()
    images, boxes = frames
    x = torch.from_numpy(images[:2]).permute(0, 3, 1, 2).float() / 255
    b = torch.from_numpy(boxes[:2])
    with torch.no_grad():
        plain, halved = base(x, b), custom(x, b)
    assert isinstance(halved, RecognizerOutput)
    torch.testing.assert_close(halved.belief, (plain.logits / 2).softmax(-1))


def test_evidence_clamp_is_an_upper_bound_only():
    from evar.recognition.model import EvidentialHead

    logits = torch.tensor([[-50.0, 0.0, 50.0]])
    out = EvidentialHead(clamp=10.0)(logits, torch.tensor([True]))
    assert out.evidence is not None
    torch.testing.assert_close(out.evidence, torch.exp(torch.tensor([[-50.0, 0.0, 10.0]])))

