import numpy as np
import pytest
import torch
import torchvision
from safetensors.torch import save_file

from evar.errors import ConfigError, DataFileError, UnknownNameError
from evar.recognition import build_recognizer
from evar.recognition.model import clip_boxes


@pytest.fixture(scope="module")
def model():
    torch.manual_seed(0)
    return build_recognizer().eval()


def _inputs(batch=3):
    images = torch.rand(batch, 3, 64, 80)
    boxes = torch.tensor([[10.0, 8.0, 40.0, 50.0]] * batch)
    return images, boxes


def test_outputs_are_opinions(model):
    out = model(*_inputs())
    assert out.logits.shape == (3, 27) and out.belief.shape == (3, 27)
    assert out.uncertainty.shape == (3,) and out.evidence is not None
    assert torch.allclose(out.belief.sum(-1) + out.uncertainty, torch.ones(3), atol=1e-5)
    assert torch.all(out.evidence >= 0)


def test_empty_or_outside_box_is_vacuous(model):
    images, boxes = _inputs()
    boxes[0] = torch.tensor([20.0, 20.0, 20.0, 40.0])  # zero width
    boxes[1] = torch.tensor([100.0, 70.0, 120.0, 90.0])  # entirely outside 80x64
    out = model(images, boxes)
    assert torch.allclose(out.uncertainty[:2], torch.ones(2))
    assert torch.all(out.belief[:2] == 0)
    assert out.uncertainty[2] < 1


def test_box_partly_outside_is_clipped(model):
    images, _ = _inputs(1)
    inside = model(images, torch.tensor([[10.0, 8.0, 80.0, 50.0]]))
    beyond = model(images, torch.tensor([[10.0, 8.0, 500.0, 50.0]]))
    assert torch.allclose(inside.belief, beyond.belief)


def test_nan_input_is_refused(model):
    images, boxes = _inputs(1)
    images[0, 0, 0, 0] = float("nan")
    with pytest.raises(ValueError, match="NaN"):
        model(images, boxes)
    with pytest.raises(ValueError, match="boxes must be"):
        model(images, boxes[:, :3])


def test_softmax_head():
    model = build_recognizer(head="softmax").eval()
    out = model(*_inputs())
    assert out.evidence is None and torch.all(out.uncertainty == 0)
    assert torch.allclose(out.belief.sum(-1), torch.ones(3), atol=1e-5)


def test_local_imagenet_weights_load_and_freeze(tmp_path):
    reference = torchvision.models.resnet18(weights=None)
    torch.nn.init.constant_(reference.conv1.weight, 0.5)
    for suffix in (".pth", ".safetensors"):
        path = tmp_path / f"resnet18{suffix}"
        state = reference.state_dict()
        if suffix == ".pth":
            torch.save(state, path)
        else:
            save_file({k: v.contiguous() for k, v in state.items()}, str(path))
        model = build_recognizer(backbone_weights=path)
        assert torch.all(model.trunk[0].weight == 0.5)
        frozen = [p.requires_grad for p in model.trunk.parameters()]
        assert not any(frozen)  # stem and stages 1-3 frozen
        assert all(p.requires_grad for p in model.roi_head.parameters())
        model.train()
        assert not model.trunk[1].training and model.roi_head.training


def test_bad_weights_and_names(tmp_path):
    with pytest.raises(DataFileError, match="does not exist"):
        build_recognizer(backbone_weights=tmp_path / "none.pth")
    wrong = tmp_path / "r50.pth"
    torch.save(torchvision.models.resnet50(weights=None).state_dict(), wrong)
    with pytest.raises(DataFileError, match="does not fit"):
        build_recognizer(backbone_weights=wrong)
    junk = tmp_path / "junk.pth"
    junk.write_bytes(b"not a state dict")
    with pytest.raises(DataFileError, match="not a readable state dict"):
        build_recognizer(backbone_weights=junk)
    with pytest.raises(UnknownNameError):
        build_recognizer(backbone="vgg16")
    with pytest.raises(ConfigError):
        build_recognizer(num_classes=1)


def test_crop_input_resamples_a_context_window():
    torch.manual_seed(0)
    model = build_recognizer(input="crop", crop_size=64, crop_context=2.0, crop_min=8).eval()
    images = torch.zeros(1, 3, 64, 80)
    images[0, :, 20:30, 30:40] = 1.0  # a 10x10 white square, box at x 30-40, y 20-30
    boxes = torch.tensor([[30.0, 20.0, 40.0, 30.0]])
    crops, local = model.context_crops(images, boxes)
    # a 20x20 window centred on the box, resampled to 64x64: the box is its middle half
    assert crops.shape == (1, 3, 64, 64)
    assert torch.allclose(local, torch.tensor([[16.0, 16.0, 48.0, 48.0]]))
    assert crops[0, 0, 20:44, 20:44].min() > 0.99 and crops[0, 0, :8, :8].max() < 0.01
    out = model(images, boxes)
    assert torch.allclose(out.belief.sum(-1) + out.uncertainty, torch.ones(1), atol=1e-5)
    empty = model(images, torch.tensor([[30.0, 20.0, 30.0, 30.0]]))
    assert empty.uncertainty.item() == 1.0


def test_crops_cut_from_uint8_frames_match_the_models_own():
    """Training cuts crops window by window (crop_frames); inference crops the whole frame."""
    torch.manual_seed(0)
    model = build_recognizer(input="crop", crop_size=64, crop_context=2.0, crop_min=24).eval()
    frames = np.random.default_rng(0).integers(0, 256, (4, 96, 120, 3), dtype=np.uint8)
    boxes = torch.tensor([[50.0, 40.0, 62.0, 51.5],    # interior, small: crop_min decides
                          [0.0, 0.0, 30.0, 20.0],      # at the corner: the window leaves
                          [90.0, 70.0, 130.0, 100.0],  # partly outside: clipped first
                          [10.3, 30.7, 110.2, 88.9]])  # large, fractional
    crops, local = model.crop_frames(frames, boxes)
    whole = torch.from_numpy(frames).permute(0, 3, 1, 2).float() / 255
    expected, expected_local = model.context_crops(whole, clip_boxes(boxes, 96, 120))
    torch.testing.assert_close(crops, expected, atol=1e-5, rtol=0)
    torch.testing.assert_close(local, expected_local)
    with torch.no_grad():
        direct = model(whole, boxes)
        cut = model(crops, local, cropped=True)
    torch.testing.assert_close(cut.belief, direct.belief, atol=1e-5, rtol=0)


def test_fused_copy_matches_and_is_inference_only():
    torch.manual_seed(0)
    model = build_recognizer().eval()
    for module in model.modules():
        if isinstance(module, torch.nn.BatchNorm2d):
            module.running_mean.uniform_(-0.2, 0.2)
            module.running_var.uniform_(0.5, 1.5)
    fused = model.fused()
    assert not any(isinstance(m, torch.nn.BatchNorm2d) for m in fused.modules())
    images, boxes = _inputs()
    assert torch.allclose(model(images, boxes).logits, fused(images, boxes).logits, atol=1e-4)
    with pytest.raises(RuntimeError, match="inference only"):
        fused.train()
    assert model.training is False and any(
        isinstance(m, torch.nn.BatchNorm2d) for m in model.modules())


@pytest.mark.slow
def test_paper_profile_trains_a_step():
    model = build_recognizer(backbone="resnet50").train()
    images = torch.rand(2, 3, 640, 800)
    boxes = torch.tensor([[100.0, 120.0, 300.0, 400.0], [500.0, 50.0, 700.0, 600.0]])
    out = model(images, boxes)
    out.logits.sum().backward()
    assert out.belief.shape == (2, 27)
    assert all(p.grad is not None for p in model.classifier.parameters())
