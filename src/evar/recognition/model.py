"""The query-box recognizer: the paper's Faster R-CNN C4 with the RPN replaced by the query.

``QueryBoxRecognizer(trunk, roi_head, classifier, head, config)``: a torchvision ResNet up to
stage 3 (stride 16) on the whole image, ``torchvision.ops.roi_align`` on the query box, ResNet
stage 4 as the C4 head, global average pooling, a linear layer to K logits, then an output
head module: :class:`EvidentialHead` maps logits to evidence (``exp`` of logits clamped from
above) and an opinion, :class:`SoftmaxHead` to probabilities. Both return the same
:class:`RecognizerOutput` in train and eval; another head is another module.
"""

from __future__ import annotations

import itertools
import math
from copy import deepcopy
from dataclasses import dataclass
from pathlib import Path
from typing import NamedTuple

import numpy as np
import torch
import torchvision
from torch import Tensor, nn
from torch.nn.utils.fusion import fuse_conv_bn_eval
from torchvision.ops import roi_align

from evar.errors import ConfigError, DataFileError, UnknownNameError, check_field_types
from evar.evidence import evidence_from_logits, opinion

BACKBONES: tuple[str, ...] = ("resnet18", "resnet50")
HEADS: tuple[str, ...] = ("evidential", "softmax")
INPUTS: tuple[str, ...] = ("full", "crop")
STRIDE = 16
ROI_SIZE = 14


def clip_boxes(boxes: Tensor, height: int, width: int) -> Tensor:
    """xyxy boxes [B, 4] clipped to a height x width image."""
    return torch.stack([boxes[:, 0].clamp(0, width), boxes[:, 1].clamp(0, height),
                        boxes[:, 2].clamp(0, width), boxes[:, 3].clamp(0, height)], 1)


class RecognizerOutput(NamedTuple):
    """Per-image outputs. ``belief`` [B, K] and ``uncertainty`` [B] are the evidential opinion
    (for ``softmax``: the probabilities and u = 0); ``evidence`` is None for ``softmax``."""

    logits: Tensor
    evidence: Tensor | None
    belief: Tensor
    uncertainty: Tensor


class EvidentialHead(nn.Module):
    """Logits to an evidential opinion: evidence ``exp(min(logits, clamp))`` (an upper clamp
    only, see :func:`~evar.evidence.evidence_from_logits`), ``b = e / S``,
    ``u = lambda K / S``, ``S = sum(e) + lambda K`` (``lambda = prior_weight``, 1 in the
    paper). Invalid boxes get zero evidence: belief 0, u = 1."""

    def __init__(self, clamp: float = 10.0, prior_weight: float = 1.0) -> None:
        super().__init__()
        self.clamp = clamp
        self.prior_weight = prior_weight

    def forward(self, logits: Tensor, valid: Tensor) -> RecognizerOutput:
        """``logits`` [B, K] (already zero for invalid boxes), ``valid`` bool [B]."""
        evidence = evidence_from_logits(logits, "exp", clamp=self.clamp) * valid[:, None]
        belief, uncertainty = opinion(evidence, prior_weight=self.prior_weight)
        return RecognizerOutput(logits, evidence, belief, uncertainty)


class SoftmaxHead(nn.Module):
    """Logits to probabilities as beliefs with u = 0 (u = 1 and belief 0 for invalid
    boxes); no evidence."""

    def forward(self, logits: Tensor, valid: Tensor) -> RecognizerOutput:
        """``logits`` [B, K], ``valid`` bool [B]."""
        probs = logits.softmax(dim=-1)
        belief = torch.where(valid[:, None], probs, torch.zeros_like(probs))
        return RecognizerOutput(logits, None, belief, (~valid).to(logits.dtype))


def make_head(config: RecognizerConfig) -> nn.Module:
    """The output head module that ``config.head`` names."""
    if config.head == "softmax":
        return SoftmaxHead()
    return EvidentialHead(config.evidence_clamp, config.prior_weight)


@dataclass(frozen=True)
class RecognizerConfig:
    """Architecture of a :class:`QueryBoxRecognizer`.

    Attributes:
        backbone: ``resnet18`` or ``resnet50``.
        head: ``evidential`` (EDL) or ``softmax`` (cross-entropy).
        num_classes: K.
        evidence_clamp: logits are clamped from above (only) at this value before ``exp``.
        frozen_stages: ResNet stages (0-3, stem included in stage 1) kept fixed in training;
            the paper freezes 3 with ImageNet weights; from scratch we train everything (0).
        input: ``full`` runs the trunk on the whole image (the paper); ``crop`` first
            resamples a square context window around the query box (``crop_context`` times
            the box's longer side, at least ``crop_min`` pixels of the input image; black
            beyond the image) to ``crop_size`` x ``crop_size`` and runs the trunk on that.
        prior_weight: the evidential head's Dirichlet prior weight per class ``lambda``
            (``alpha = e + lambda``, ``u = lambda K / S``): 1 in the paper; R-EDL trains with
            another, and inference must use the same (checkpoints record it).
    """

    backbone: str = "resnet18"
    head: str = "evidential"
    num_classes: int = 27
    evidence_clamp: float = 10.0
    frozen_stages: int = 0
    input: str = "full"
    crop_size: int = 128
    crop_context: float = 2.0
    crop_min: float = 48.0
    prior_weight: float = 1.0

    def __post_init__(self) -> None:
        check_field_types(self)
        if self.backbone not in BACKBONES:
            raise UnknownNameError("backbone", self.backbone, BACKBONES)
        if not self.prior_weight > 0:
            raise ConfigError(f"prior_weight must be > 0, got {self.prior_weight}")
        if self.head not in HEADS:
            raise UnknownNameError("head", self.head, HEADS)
        if self.num_classes < 2:
            raise ConfigError(f"num_classes must be >= 2, got {self.num_classes}")
        if not 0 <= self.frozen_stages <= 3:
            raise ConfigError(f"frozen_stages must be in 0-3, got {self.frozen_stages}")
        if not self.evidence_clamp > 0:
            raise ConfigError(f"evidence_clamp must be > 0, got {self.evidence_clamp}")
        if self.input not in INPUTS:
            raise UnknownNameError("recognizer input", self.input, INPUTS)
        if self.crop_size < 32 or self.crop_context < 1 or self.crop_min < 1:
            raise ConfigError("crop_size must be >= 32, crop_context >= 1 and crop_min >= 1")


class QueryBoxRecognizer(nn.Module):
    """Recognize the object in a query box.

    ``forward(images[B, 3, H, W] float in [0, 1], boxes[B, 4] xyxy pixels)``. A box with zero
    area or entirely outside the image gives a vacuous opinion (belief 0, u = 1) and zero
    logits; boxes are clipped to the image otherwise.
    """

    MEAN = (0.485, 0.456, 0.406)
    STD = (0.229, 0.224, 0.225)
    mean: Tensor
    std: Tensor

    is_fused = False

    def __init__(self, trunk: nn.Module, roi_head: nn.Module, classifier: nn.Linear,
                 config: RecognizerConfig, head: nn.Module | None = None) -> None:
        super().__init__()
        self.trunk = trunk
        self.roi_head = roi_head
        self.classifier = classifier
        self.head = head if head is not None else make_head(config)
        self.config = config
        self.register_buffer("mean", torch.tensor(self.MEAN).view(1, 3, 1, 1), persistent=False)
        self.register_buffer("std", torch.tensor(self.STD).view(1, 3, 1, 1), persistent=False)

    def features(self, images: Tensor, boxes: Tensor, *, cropped: bool = False
                 ) -> tuple[Tensor, Tensor]:
        """Pooled C4 features [B, C] of the query boxes and a [B] mask of valid boxes.

        ``cropped``: ``images`` are already this model's :meth:`context_crops` (with the
        boxes in crop pixels), as training makes them before augmenting.
        """
        if images.ndim != 4 or images.shape[1] != 3:
            raise ValueError(f"images must be [B, 3, H, W], got {tuple(images.shape)}")
        if boxes.shape != (images.shape[0], 4):
            raise ValueError(f"boxes must be [B, 4] for B = {images.shape[0]}, got "
                             f"{tuple(boxes.shape)}")
        if not torch.isfinite(images).all() or not torch.isfinite(boxes).all():
            raise ValueError("images or boxes contain NaN or infinite values")
        clipped = clip_boxes(boxes, *images.shape[-2:])
        valid = (clipped[:, 2] > clipped[:, 0]) & (clipped[:, 3] > clipped[:, 1])
        if self.config.input == "crop" and not cropped:
            images, clipped = self.context_crops(images, clipped)
        fmap = self.trunk((images - self.mean) / self.std)
        rois = torch.cat([torch.arange(len(boxes), device=boxes.device,
                                       dtype=clipped.dtype)[:, None], clipped], 1)
        pooled = roi_align(fmap, rois.to(fmap.dtype), output_size=ROI_SIZE,
                           spatial_scale=1.0 / STRIDE, sampling_ratio=2, aligned=True)
        head = self.roi_head(pooled)
        return head.mean(dim=(2, 3)), valid

    def context_windows(self, boxes: Tensor) -> Tensor:
        """The square context window [B, 4] (xyxy pixels) around each box for ``crop``."""
        cx, cy = (boxes[:, 0] + boxes[:, 2]) / 2, (boxes[:, 1] + boxes[:, 3]) / 2
        side = torch.maximum((boxes[:, 2:] - boxes[:, :2]).amax(dim=1) * self.config.crop_context,
                             torch.full_like(cx, self.config.crop_min))
        return torch.stack([cx - side / 2, cy - side / 2, cx + side / 2, cy + side / 2], 1)

    def context_crops(self, images: Tensor, boxes: Tensor) -> tuple[Tensor, Tensor]:
        """Resample each box's :meth:`context_windows` to ``crop_size`` pixels.

        Returns the crops [B, 3, S, S] and the boxes in crop pixels. Windows may extend past
        the image border (zero padding: black).
        """
        size = self.config.crop_size
        windows = self.context_windows(boxes)
        index = torch.arange(len(boxes), device=boxes.device, dtype=boxes.dtype)[:, None]
        crops = roi_align(images, torch.cat([index, windows], 1).to(images.dtype),
                          output_size=size, spatial_scale=1.0, sampling_ratio=2, aligned=True)
        scale = (size / (windows[:, 2] - windows[:, 0]))[:, None]
        local = (boxes - windows[:, :2].repeat(1, 2)) * scale
        return crops, local

    def crop_frames(self, frames: np.ndarray, boxes: Tensor) -> tuple[Tensor, Tensor]:
        """:meth:`context_crops` of uint8 frames [B, H, W, 3], converting only each window
        (plus the two pixels bilinear sampling reads beyond it) to float: the same crops,
        without touching the rest of a large frame. Returns crops in [0, 1] and local boxes.
        """
        height, width = frames.shape[1:3]
        clipped = clip_boxes(boxes, height, width)
        windows = self.context_windows(clipped).tolist()
        crops, local = [], []
        for frame, box, (wx0, wy0, wx1, wy1) in zip(frames, clipped, windows, strict=True):
            x0, y0 = max(0, math.floor(wx0) - 2), max(0, math.floor(wy0) - 2)
            x1, y1 = min(width, math.ceil(wx1) + 2), min(height, math.ceil(wy1) + 2)
            patch = torch.from_numpy(np.ascontiguousarray(frame[y0:y1, x0:x1]))
            shift = torch.tensor([x0, y0, x0, y0], dtype=box.dtype)
            crop, inside = self.context_crops(patch.permute(2, 0, 1)[None].float() / 255,
                                              (box - shift)[None])
            crops.append(crop)
            local.append(inside)
        return torch.cat(crops), torch.cat(local)

    def forward(self, images: Tensor, boxes: Tensor, *, cropped: bool = False
                ) -> RecognizerOutput:
        """Logits, evidence and the opinion for each (image, box); ``cropped`` as in
        :meth:`features`."""
        pooled, valid = self.features(images, boxes, cropped=cropped)
        logits = self.classifier(pooled).float() * valid[:, None]
        output: RecognizerOutput = self.head(logits, valid)
        return output

    def fused(self) -> QueryBoxRecognizer:
        """An inference copy with every BatchNorm folded into the convolution before it.

        Same outputs (to float rounding) in eval mode, fewer kernels per image; training the
        copy is not supported.
        """
        copy = deepcopy(self).eval()
        for module in copy.modules():
            _fold_batchnorms(module)
        copy.is_fused = True
        return copy

    def train(self, mode: bool = True) -> QueryBoxRecognizer:
        """Train mode, keeping frozen stages (and their BatchNorm statistics) fixed."""
        if mode and self.is_fused:
            raise RuntimeError("a fused() recognizer is for inference only")
        super().train(mode)
        if mode:
            for module in self.frozen_modules():
                module.eval()
        return self

    def frozen_modules(self) -> list[nn.Module]:
        """The trunk modules that the config freezes."""
        stages = list(self.trunk.children())  # stem (conv, bn, relu, pool), layer1, 2, 3
        stem, layers = stages[:4], stages[4:]
        count = self.config.frozen_stages
        return (stem + layers[:count]) if count else []


def _fold_batchnorms(module: nn.Module) -> None:
    """Fold each BatchNorm2d child that follows a Conv2d child into it (in place)."""
    names = list(module._modules)
    for first, second in itertools.pairwise(names):
        conv, norm = module._modules[first], module._modules[second]
        if isinstance(conv, nn.Conv2d) and isinstance(norm, nn.BatchNorm2d):
            module._modules[first] = fuse_conv_bn_eval(conv, norm)
            module._modules[second] = nn.Identity()


def build_recognizer(*, backbone: str = "resnet18", head: str = "evidential",
                     num_classes: int = 27, evidence_clamp: float = 10.0,
                     frozen_stages: int = 0, backbone_weights: str | Path | None = None,
                     input: str = "full", crop_size: int = 128, crop_context: float = 2.0,
                     crop_min: float = 48.0, prior_weight: float = 1.0) -> QueryBoxRecognizer:
    """Build a recognizer from scratch or from a local ImageNet state dict.

    ``backbone_weights`` is a torchvision ResNet ``state_dict`` file (``.pth`` or
    ``.safetensors``); when given, and ``frozen_stages`` is 0, the first three stages are
    frozen as in the paper.

    Raises:
        UnknownNameError, ConfigError: for bad arguments.
        DataFileError: if the weights file is missing or does not fit the backbone.
    """
    if backbone_weights is not None and frozen_stages == 0:
        frozen_stages = 3
    config = RecognizerConfig(backbone, head, num_classes, evidence_clamp, frozen_stages, input,
                              crop_size, crop_context, crop_min, prior_weight)
    resnet = getattr(torchvision.models, backbone)(weights=None)
    if backbone_weights is not None:
        load_backbone_weights(resnet, backbone_weights)
    trunk = nn.Sequential(resnet.conv1, resnet.bn1, resnet.relu, resnet.maxpool,
                          resnet.layer1, resnet.layer2, resnet.layer3)
    width = resnet.fc.in_features
    classifier = nn.Linear(width, num_classes)
    nn.init.normal_(classifier.weight, std=0.01)
    nn.init.zeros_(classifier.bias)
    model = QueryBoxRecognizer(trunk, resnet.layer4, classifier, config, make_head(config))
    for module in model.frozen_modules():
        for parameter in module.parameters():
            parameter.requires_grad_(False)
    return model


def load_backbone_weights(resnet: nn.Module, path: str | Path) -> None:
    """Load an ImageNet ResNet ``state_dict`` (the ``fc`` layer is ignored)."""
    path = Path(path)
    if not path.is_file():
        raise DataFileError(f"{path}: backbone weights file does not exist")
    try:
        if path.suffix == ".safetensors":
            from safetensors.torch import load_file

            state = load_file(str(path))
        else:
            state = torch.load(path, map_location="cpu", weights_only=True)
    except Exception as error:  # any unreadable file is the user's input
        raise DataFileError(f"{path}: not a readable state dict ({error})") from None
    if not isinstance(state, dict):
        raise DataFileError(f"{path}: expected a state dict, got {type(state).__name__}")
    state = {k: v for k, v in state.items() if not k.startswith("fc.")}
    expected = {k: v.shape for k, v in resnet.state_dict().items() if not k.startswith("fc.")}
    missing = sorted(set(expected) - set(state))
    unexpected = sorted(set(state) - set(expected))
    wrong = [k for k in expected if k in state and tuple(state[k].shape) != tuple(expected[k])]
    if missing or unexpected or wrong:
        raise DataFileError(f"{path}: does not fit this backbone (missing {missing[:3]}, "
                            f"unexpected {unexpected[:3]}, wrong shapes {wrong[:3]})")
    resnet.load_state_dict(state, strict=False)
