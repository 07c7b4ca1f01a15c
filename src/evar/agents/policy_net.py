"""The paper's policy network: a recurrent actor-critic on the first view, the current view and
the query mask.

Input at step t: v^1 (the first view), v^t (the current view) and q^t (the query box
rasterised as a binary mask), each at the policy's reduced resolution (default 64x80, an
exact 4x4 average of the 256x320 frame), concatenated channel-wise (3 + 3 + 1 = 7 channels);
an encoder of 4 blocks [5x5 conv, BatchNorm, ReLU, 2x2 max-pool]; the previous action
embedded and concatenated; a one-layer GRU; a linear actor over the 5 actions and a linear
critic (supplementary, "Policy"). With ``box_features`` the query mask's extent (centre and
size, read off the mask channel) joins the GRU's input as 4 numbers: max-pooling discards
where within a pooled cell the box lies, and cloning fixation showed that the encoder alone
does not learn where the box is precisely enough to centre it (docs/POLICY.md). With
``frame_change`` the mean absolute change of the current view since the previous step joins
it as one number (:func:`frame_changes`): the fixation heuristic stops walking when a forward
move barely changed its frame, and a network that sees only v^1, v^t and the previous action
cannot tell a move that went nowhere from one that did (docs/POLICY.md).

BatchNorm runs on its running statistics whenever actions or losses are computed, so that
the acting policy and the learner's policy are the same function (folded into the
convolutions: :class:`PolicyEncoder`); the trainers refresh the statistics in a separate
no-grad pass (:meth:`PolicyNetwork.refresh_batchnorm`): PPO once per update, behaviour
cloning once per minibatch.

:func:`make_optimizer` is the one Adam that PPO and behaviour cloning both train it with.
"""

from __future__ import annotations

from dataclasses import dataclass
from itertools import pairwise

import numpy as np
import torch
from torch import Tensor, nn

from evar.errors import ConfigError, check_field_types
from evar.recognition.precision import default_bf16
from evar.task import ACTIONS

START_ACTION = len(ACTIONS)
"""The "previous action" at an episode's first step (an embedding of its own)."""

CHANGE_SCALE = 32.0
"""The frame-change feature is the views' mean absolute change (in [0, 1]) times this, so that
the fixation heuristic's stuck threshold (8 on the 0-255 scale, 0.031) is about 1."""


@dataclass(frozen=True)
class PolicyConfig:
    """Architecture of a :class:`PolicyNetwork`.

    Attributes:
        height, width: the policy's input resolution (the frame is average-pooled to it; the
            frame size must be a whole multiple of it).
        channels: the encoder's channels per block.
        action_embedding: size of the previous action's embedding.
        hidden: the GRU's hidden size.
        box_features: also feed the GRU the query mask's centre and size
            (:func:`mask_extent`); off in the paper's network.
        frame_change: also feed the GRU how much the current view changed since the
            previous step (:func:`frame_changes`); off in the paper's network.
    """

    height: int = 64
    width: int = 80
    channels: int = 32
    action_embedding: int = 16
    hidden: int = 256
    box_features: bool = False
    frame_change: bool = False

    def __post_init__(self) -> None:
        check_field_types(self)
        if self.height % 16 or self.width % 16 or min(self.height, self.width) < 16:
            raise ConfigError(f"the policy resolution must be multiples of 16 (4 pools), got "
                              f"{self.height}x{self.width}")
        if min(self.channels, self.action_embedding, self.hidden) < 1:
            raise ConfigError("channels, action_embedding and hidden must be >= 1")


def pool_views(frames: np.ndarray, config: PolicyConfig) -> Tensor:
    """Views [B, 3, h, w] in [0, 1] (channels_last) from uint8 frames [B, H, W, 3]: exact
    averages over the blocks of frame pixels that make one policy pixel."""
    height, width = frames.shape[1:3]
    fy, fx = height // config.height, width // config.width
    if fy * config.height != height or fx * config.width != width:
        raise ConfigError(f"frames of {height}x{width} are not a whole multiple of the "
                          f"policy's {config.height}x{config.width}")
    x = torch.from_numpy(np.ascontiguousarray(frames)).permute(0, 3, 1, 2).float()
    return nn.functional.avg_pool2d(x, (fy, fx)).div_(255)


def query_masks(boxes: np.ndarray, frame_size: tuple[int, int], config: PolicyConfig
                ) -> Tensor:
    """The query boxes rasterised at the policy's resolution: [B, 1, h, w], 1 on the policy
    pixels whose centre lies in the xyxy box [B, 4] (pixels of a frame of ``frame_size``
    (H, W))."""
    height, width = frame_size
    scale = np.array([width / config.width, height / config.height] * 2, np.float64)
    cells = np.asarray(boxes, np.float64) / scale
    ys = np.arange(config.height)[None, :] + 0.5
    xs = np.arange(config.width)[None, :] + 0.5
    inside_y = (ys >= cells[:, 1:2]) & (ys < cells[:, 3:4])  # [B, h]
    inside_x = (xs >= cells[:, 0:1]) & (xs < cells[:, 2:3])  # [B, w]
    mask = (inside_y[:, :, None] & inside_x[:, None, :]).astype(np.float32)
    return torch.from_numpy(mask)[:, None]


def mask_extent(masks: Tensor) -> Tensor:
    """[N, 4] (centre x, centre y, width, height) of binary masks [N, h, w], as fractions of
    the image with the centre measured from the image's middle (so in [-0.5, 0.5]): the
    covered columns' and rows' span. An empty mask gives zeros."""
    height, width = masks.shape[-2:]
    cols, rows = masks.amax(dim=-2), masks.amax(dim=-1)  # [N, w], [N, h]
    xs = (torch.arange(width, dtype=masks.dtype) + 0.5) / width - 0.5
    ys = (torch.arange(height, dtype=masks.dtype) + 0.5) / height - 0.5
    covered_x, covered_y = cols.sum(-1), rows.sum(-1)
    cx = (cols * xs).sum(-1) / covered_x.clamp(min=1)
    cy = (rows * ys).sum(-1) / covered_y.clamp(min=1)
    return torch.stack([cx, cy, covered_x / width, covered_y / height], dim=-1)


def frame_changes(views: Tensor, done: Tensor, last_view: Tensor | None = None) -> Tensor:
    """[T, B] mean absolute change of views [T, B, 3, h, w] from the step before, times
    :data:`CHANGE_SCALE`; 0 at episode starts (``done`` [T, B]). The view before step 0 is
    ``last_view`` [B, 3, h, w]; without it step 0 must start every episode."""
    if last_view is None:
        if not bool(done[0].all()):
            raise ValueError("frame_changes needs last_view where step 0 continues an episode")
        last_view = views[0]
    before = torch.cat([last_view[None].to(views.dtype), views[:-1]])
    change = (views - before).abs().mean(dim=(2, 3, 4)) * CHANGE_SCALE
    return change.masked_fill(done, 0.0)


def policy_inputs(first: np.ndarray | Tensor, current: np.ndarray, boxes: np.ndarray,
                  config: PolicyConfig) -> Tensor:
    """The network's image input [B, 7, h, w] in [0, 1] from uint8 frames [B, H, W, 3] (first
    and current views) and xyxy query boxes [B, 4] in frame pixels. ``first`` may be given
    already pooled (:func:`pool_views`, once per episode instead of once per step)."""
    if not isinstance(first, Tensor):
        first = pool_views(first, config)
    return torch.cat([first, pool_views(current, config),
                      query_masks(boxes, current.shape[1:3], config)], dim=1)


class PolicyEncoder(nn.Sequential):
    """The paper's encoder: 4 blocks [5x5 conv, BatchNorm, 2x2 max-pool, ReLU] (the pool
    before the ReLU: they commute, and the ReLU then touches a quarter of the values), then a
    flatten; channels_last. In eval mode each BatchNorm's affine map (its running statistics)
    is folded into the convolution before it, differentiably: the same function up to
    rounding, with one convolution per block instead of a convolution and a pass over its
    output, forward and backward."""

    def __init__(self, channels: int) -> None:
        blocks: list[nn.Module] = []
        for index in range(4):
            blocks += [nn.Conv2d(7 if index == 0 else channels, channels, 5, padding=2),
                       nn.BatchNorm2d(channels), nn.MaxPool2d(2), nn.ReLU(inplace=True)]
        super().__init__(*blocks, nn.Flatten())
        self.to(memory_format=torch.channels_last)

    def forward(self, x: Tensor) -> Tensor:
        """Features [N, C * h/16 * w/16] of images [N, 7, h, w]."""
        if self.training:
            return super().forward(x)
        for block in range(4):
            conv, norm = self[4 * block], self[4 * block + 1]
            assert isinstance(conv, nn.Conv2d) and isinstance(norm, nn.BatchNorm2d)
            assert conv.bias is not None and norm.running_var is not None
            assert norm.running_mean is not None
            scale = norm.weight * torch.rsqrt(norm.running_var + norm.eps)
            weight = (conv.weight * scale[:, None, None, None]).contiguous(
                memory_format=torch.channels_last)
            bias = (conv.bias - norm.running_mean) * scale + norm.bias
            x = nn.functional.conv2d(x, weight, bias, padding=conv.padding)
            x = nn.functional.relu(nn.functional.max_pool2d(x, 2), inplace=True)
        return x.flatten(1)


class PolicyNetwork(nn.Module):
    """``forward(images[T, B, 7, h, w], previous[T, B], hidden[B, H], done[T, B],
    last_view[B, 3, h, w] | None)`` -> ``(logits[T, B, 5], values[T, B], hidden[B, H])``.
    ``done[t, b]`` marks the first step of an episode: the hidden state is zeroed there
    before the step. ``last_view`` is the current view of the step before ``images[0]``,
    needed with ``frame_change`` where step 0 continues an episode (acting step by step).

    The encoder runs channels_last, under bf16 autocast where ``bf16`` (default
    :func:`~evar.recognition.precision.default_bf16`: where the CPU has native bf16); its
    features, the GRU and the heads stay fp32.
    """

    def __init__(self, config: PolicyConfig | None = None, *, bf16: bool | None = None
                 ) -> None:
        super().__init__()
        self.config = config or PolicyConfig()
        self.bf16 = default_bf16() if bf16 is None else bf16
        c = self.config.channels
        self.encoder = PolicyEncoder(c)
        features = c * (self.config.height // 16) * (self.config.width // 16)
        features += 4 if self.config.box_features else 0
        features += 1 if self.config.frame_change else 0
        self.previous_action = nn.Embedding(len(ACTIONS) + 1, self.config.action_embedding)
        self.gru = nn.GRU(features + self.config.action_embedding, self.config.hidden)
        self.actor = nn.Linear(self.config.hidden, len(ACTIONS))
        self.critic = nn.Linear(self.config.hidden, 1)
        nn.init.orthogonal_(self.actor.weight, 0.01)
        nn.init.zeros_(self.actor.bias)
        nn.init.orthogonal_(self.critic.weight, 1.0)
        nn.init.zeros_(self.critic.bias)

    def initial_hidden(self, batch: int) -> Tensor:
        """Zeros [B, H]."""
        return torch.zeros(batch, self.config.hidden)

    def encode(self, images: Tensor) -> Tensor:
        """Encoder features [N, F] (fp32) of images [N, 7, h, w] (with ``box_features``, the
        mask channel's :func:`mask_extent` last)."""
        x = images.contiguous(memory_format=torch.channels_last)
        with torch.autocast("cpu", dtype=torch.bfloat16, enabled=self.bf16):
            features = self.encoder(x)
        if self.config.box_features:
            return torch.cat([features.float(), mask_extent(images[:, 6].float())], dim=-1)
        return features.float()

    def forward(self, images: Tensor, previous: Tensor, hidden: Tensor, done: Tensor,
                last_view: Tensor | None = None) -> tuple[Tensor, Tensor, Tensor]:
        """Logits and values for a sequence of T steps of B environments."""
        steps, batch = images.shape[:2]
        features = self.encode(images.flatten(0, 1)).view(steps, batch, -1)
        parts = [features, self.previous_action(previous)]
        if self.config.frame_change:
            parts.append(frame_changes(images[:, :, 3:6], done, last_view)[..., None])
        x = torch.cat(parts, dim=-1)
        # one GRU call per stretch of steps without an episode start after its first
        cuts = [0, *(torch.nonzero(done[1:].any(dim=1))[:, 0] + 1).tolist(), steps]
        outputs = []
        h = hidden[None]
        for begin, end in pairwise(cuts):
            h = h * (~done[begin]).float()[None, :, None]
            out, h = self.gru(x[begin:end], h)
            outputs.append(out)
        y = torch.cat(outputs)
        return self.actor(y), self.critic(y).squeeze(-1), h[0]

    @property
    def precision(self) -> str:
        """The encoder's precision, as checkpoints record it: ``bf16`` or ``fp32``."""
        return "bf16" if self.bf16 else "fp32"

    @torch.no_grad()
    def refresh_batchnorm(self, images: Tensor) -> None:
        """Update the encoder's BatchNorm running statistics from images [N, 7, h, w] (no
        gradient; the network's mode is left as it was)."""
        mode = self.training
        self.encoder.train()
        self.encode(images)
        self.train(mode)


def make_optimizer(net: PolicyNetwork, lr: float, eps: float) -> torch.optim.Adam:
    """Adam over every parameter (multi-tensor: one kernel per step for all of them), in two
    groups: everything but the critic head, then the critic head (so that PPO can warm the
    critic up alone; the parameters keep the network's order)."""
    critic = {id(p) for p in net.critic.parameters()}
    policy = [p for p in net.parameters() if id(p) not in critic]
    return torch.optim.Adam([{"params": policy}, {"params": list(net.critic.parameters())}],
                            lr=lr, eps=eps, foreach=True)
