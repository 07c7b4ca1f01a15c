"""Behaviour cloning of the fixation heuristic: a warm start for PPO (``--init bc-fixation``).

:class:`~evar.agents.heuristics.FixationAgent` is rolled out with the one episode loop
(:func:`~evar.agents.loop.run_episodes`) on whole apartments of the training pool; the
policy network is then trained with cross-entropy on its actions, through the same recurrent
path PPO uses: whole episodes from a zero hidden state, the heuristic's previous actions fed
back (a start token at t = 1), BatchNorm refreshed from each minibatch in a no-gradient pass
and applied with its running statistics. The critic is not trained (PPO trains it).
"""

from __future__ import annotations

import time
import zlib
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
import torch
from tqdm import tqdm

from evar.agents.heuristics import FixationAgent
from evar.agents.loop import run_episodes
from evar.agents.policy_net import (
    START_ACTION,
    PolicyNetwork,
    make_optimizer,
    pool_views,
    query_masks,
)
from evar.data import split_file
from evar.errors import ConfigError, DataFileError
from evar.task import EPISODE_STEPS
from evar.world.env import make_env
from evar.world.episodes.records import Episode, load_episodes

if TYPE_CHECKING:
    from evar.agents.ppo import PPOConfig

CHUNK = 20
"""Episodes rolled out at a time (their full-resolution frames are pooled, then dropped)."""


@dataclass
class Demonstrations:
    """The heuristic's episodes at the policy's input: ``views`` float16[E, S, 3, h, w]
    (pooled views, S = T - 1 = 9 steps that each choose an action), ``masks`` bool[E, S, h,
    w] (query boxes), ``actions`` int64[E, S] (the heuristic's choices)."""

    views: torch.Tensor
    masks: torch.Tensor
    actions: torch.Tensor

    def __len__(self) -> int:
        return len(self.actions)

    def batch(self, index: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """Episodes ``index`` as the network's sequence input: images [S, B, 7, h, w], previous
        actions [S, B] and the episode-start flags [S, B]."""
        views = self.views[index].float()
        first = views[:, :1].expand_as(views)
        images = torch.cat([first, views, self.masks[index, :, None].float()], dim=2)
        actions = self.actions[index]
        previous = torch.cat([torch.full_like(actions[:, :1], START_ACTION),
                              actions[:, :-1]], dim=1)
        start = torch.zeros_like(actions, dtype=torch.bool)
        start[:, 0] = True
        return images.transpose(0, 1), previous.T, start.T


def training_episodes(count: int, seed: int) -> list[Episode]:
    """``count`` training-pool episodes, whole apartments in an order seeded by ``seed`` (the
    last apartment's cut short)."""
    try:
        pool = load_episodes(split_file("train"))
    except DataFileError as error:
        raise ConfigError(f"--init bc-fixation needs the training pool ({error})") from None
    groups: dict[int, list[Episode]] = {}
    for episode in pool:
        groups.setdefault(episode.apartment_seed, []).append(episode)
    keys = sorted(groups)
    rng = np.random.default_rng(np.random.SeedSequence([zlib.crc32(b"bc-fixation"), seed]))
    chosen: list[Episode] = []
    for k in rng.permutation(len(keys)):
        chosen += groups[keys[int(k)]]
        if len(chosen) >= count:
            break
    return chosen[:count]


def demonstrations(episodes: list[Episode], net: PolicyNetwork, *, height: int, width: int,
                   progress: bool = False) -> Demonstrations:
    """Roll the fixation heuristic over ``episodes`` (frames of ``height`` x ``width``) and keep
    what the policy sees of them."""
    agent, config = FixationAgent(), net.config
    steps = EPISODE_STEPS - 1
    env = make_env(episodes, height=height, width=width, cache_apartments=1)
    parts: dict[str, list[torch.Tensor]] = {"views": [], "masks": [], "actions": []}
    bar = tqdm(total=len(episodes), desc="fixation episodes", unit="ep", disable=not progress)
    try:
        for begin in range(0, len(episodes), CHUNK):
            chunk = episodes[begin:begin + CHUNK]
            rollout = run_episodes(chunk, agent, height=height, width=width, envs=[env])
            frames = rollout.images[:, :steps].reshape(-1, height, width, 3)
            boxes = rollout.boxes[:, :steps].reshape(-1, 4)
            views = pool_views(frames, config).contiguous().half()
            masks = query_masks(boxes, (height, width), config)[:, 0].bool()
            parts["views"].append(views.view(len(chunk), steps, *views.shape[1:]))
            parts["masks"].append(masks.view(len(chunk), steps, *masks.shape[1:]))
            parts["actions"].append(torch.from_numpy(rollout.actions.astype(np.int64)))
            bar.update(len(chunk))
    finally:
        bar.close()
        env.close()
    return Demonstrations(**{k: torch.cat(v) for k, v in parts.items()})


@torch.no_grad()
def imitation_metrics(net: PolicyNetwork, demos: Demonstrations, batch: int = 64
                      ) -> dict[str, float]:
    """The network's cross-entropy on the heuristic's actions, the share of steps whose most
    likely action is the heuristic's, and that share on the first action alone (the network
    in eval mode, BatchNorm on its running statistics)."""
    mode = net.training
    net.eval()
    loss = agree = first = 0.0
    for index in torch.arange(len(demos)).split(batch):
        images, previous, start = demos.batch(index)
        logits, _, _ = net(images, previous, net.initial_hidden(len(index)), start)
        target = demos.actions[index].T
        loss += float(torch.nn.functional.cross_entropy(logits.flatten(0, 1), target.flatten(),
                                                        reduction="sum"))
        hits = logits.argmax(-1) == target
        agree += float(hits.sum())
        first += float(hits[0].sum())
    net.train(mode)
    steps = demos.actions.numel()
    return {"cross_entropy": loss / steps, "agreement": agree / steps,
            "first_action_agreement": first / len(demos)}


def behaviour_clone(net: PolicyNetwork, demos: Demonstrations, *, epochs: int,
                    batch_episodes: int, lr: float, eps: float, seed: int,
                    progress: bool = False) -> None:
    """Train ``net``'s encoder, memory and actor with cross-entropy on the heuristic's actions
    (Adam at ``lr`` and ``eps``, minibatches of whole episodes in an order seeded by
    ``seed``)."""
    optimizer = make_optimizer(net, lr, eps)
    rng = np.random.default_rng(np.random.SeedSequence([zlib.crc32(b"bc-epochs"), seed]))
    count = len(demos)
    parts = max(1, -(-count // batch_episodes))
    for _ in tqdm(range(epochs), desc="behaviour cloning", unit="epoch", disable=not progress):
        for mb in np.array_split(rng.permutation(count), parts):
            images, previous, start = demos.batch(torch.from_numpy(mb))
            net.refresh_batchnorm(images.flatten(0, 1))
            net.eval()
            logits, _, _ = net(images, previous, net.initial_hidden(len(mb)), start)
            loss = torch.nn.functional.cross_entropy(logits.flatten(0, 1),
                                                     demos.actions[mb].T.flatten())
            optimizer.zero_grad(set_to_none=True)
            loss.backward()
            optimizer.step()


def clone_fixation(net: PolicyNetwork, config: PPOConfig, *, progress: bool = False
                   ) -> dict[str, Any]:
    """The BC stage of ``--init bc-fixation``: demonstrations from ``config.bc_episodes``
    training episodes, ``config.bc_epochs`` epochs of cloning (Adam at ``config.bc_lr`` with
    the run's ``config.adam_eps``); returns its record for the checkpoint (sizes, the
    imitation metrics before and after, seconds)."""
    began = time.perf_counter()
    episodes = training_episodes(config.bc_episodes, config.seed)
    demos = demonstrations(episodes, net, height=config.height, width=config.width,
                           progress=progress)
    before = imitation_metrics(net, demos)
    behaviour_clone(net, demos, epochs=config.bc_epochs,
                    batch_episodes=config.bc_batch_episodes, lr=config.bc_lr,
                    eps=config.adam_eps, seed=config.seed, progress=progress)
    return {"kind": "bc-fixation", "episodes": len(demos), "epochs": config.bc_epochs,
            "before": before, "after": imitation_metrics(net, demos),
            "seconds": round(time.perf_counter() - began, 1)}
