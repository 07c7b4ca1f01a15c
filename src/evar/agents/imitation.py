"""Behaviour cloning of a teacher: a warm start for PPO (``--init bc-TEACHER``).

The teacher is the fixation heuristic (``bc-fixation``) or a greedy look-ahead teacher of
:mod:`evar.agents.lookahead` (``bc-oracle``, ``bc-confident``: the action whose next view the
frozen recognizer would like best, which only a simulator can tell). It is rolled out with
the one episode loop (:func:`~evar.agents.loop.run_episodes`) on whole apartments of the
training pool; the policy network is then trained with cross-entropy on its actions, through
the same recurrent path PPO uses: whole episodes from a zero hidden state, the actions
carried out fed back as the previous action (a start token at t = 1), BatchNorm applied
with its running statistics (here refreshed from each minibatch in a no-gradient pass; PPO
refreshes them once per update). The critic is not trained (PPO trains it).

Cloning alone only ever sees the heuristic's own states, so the clone's small mistakes lead
it where it has never been taught (compounding errors). DAgger (Ross et al., AISTATS 2011)
rounds follow: the clone drives (greedy, as it is evaluated) on fresh training episodes, the
teacher labels every state the clone reached with what it would have done there
(:func:`fixation_labels`, :func:`~evar.agents.lookahead.lookahead_labels`), and the clone is
trained further on all data gathered so far.
"""

from __future__ import annotations

import time
import zlib
from collections.abc import Callable
from dataclasses import dataclass, fields
from typing import TYPE_CHECKING, Any

import numpy as np
import torch
from tqdm import tqdm

from evar.agents.base import Agent
from evar.agents.heuristics import FixationAgent
from evar.agents.lookahead import LOOKAHEAD_OBJECTIVES, lookahead_labels
from evar.agents.loop import Rollout, run_episodes
from evar.agents.policy_net import (
    START_ACTION,
    PolicyNetwork,
    make_optimizer,
    pool_views,
    query_masks,
)
from evar.data import split_file
from evar.errors import ConfigError, DataFileError, UnknownNameError
from evar.task import EPISODE_STEPS
from evar.world.env import make_env
from evar.world.episodes.records import Episode, load_episodes

if TYPE_CHECKING:
    from evar.agents.ppo import PPOConfig

CHUNK = 20
"""Episodes rolled out at a time (their full-resolution frames are pooled, then dropped)."""

TEACHERS: tuple[str, ...] = ("fixation", *LOOKAHEAD_OBJECTIVES)
"""Who behaviour cloning imitates (``--init bc-TEACHER``)."""

Labeller = Callable[[Rollout], np.ndarray]
"""A teacher's action at every step of a rollout: int64[E, T - 1]."""


@dataclass
class Demonstrations:
    """Episodes at the policy's input: ``views`` float16[E, S, 3, h, w] (pooled views, S = T -
    1 = 9 steps that each choose an action), ``masks`` bool[E, S, h, w] (query boxes),
    ``actions`` int64[E, S] (the actions carried out, fed back as the previous action) and
    ``labels`` int64[E, S] (the heuristic's choice at each state, the cloning target: the
    same as ``actions`` where the heuristic drove)."""

    views: torch.Tensor
    masks: torch.Tensor
    actions: torch.Tensor
    labels: torch.Tensor

    def __len__(self) -> int:
        return len(self.actions)

    def __add__(self, other: Demonstrations) -> Demonstrations:
        """Both sets of episodes, ``self``'s first."""
        return Demonstrations(*(torch.cat([getattr(self, f.name), getattr(other, f.name)])
                                for f in fields(self)))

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
        raise ConfigError(f"behaviour cloning (--init bc-TEACHER) needs the training pool "
                          f"({error})") from None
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


def fixation_labels(rollout: Rollout) -> np.ndarray:
    """int64[E, T - 1]: what the fixation heuristic would have done at every step of
    ``rollout`` (whoever drove it), replayed on its views and boxes with the actions carried
    out fed back (:meth:`~evar.agents.heuristics.FixationAgent.overrule`). On fixation's own
    rollout these are its actions."""
    agent = FixationAgent()
    count, steps = rollout.actions.shape
    state = agent.initial_state(count)
    labels = np.zeros((count, steps), np.int64)
    for t in range(steps):
        views = {"rgb": rollout.images[:, t], "query_box": rollout.boxes[:, t]}
        labels[:, t], state = agent.act(views, state, np.full(count, t == 0))
        agent.overrule(state, rollout.actions[:, t])
    return labels


def demonstrations(episodes: list[Episode], net: PolicyNetwork, *, height: int, width: int,
                   driver: Agent | None = None, labeller: Labeller = fixation_labels,
                   previews: bool = False, progress: bool = False) -> Demonstrations:
    """Roll ``driver`` (default the fixation heuristic) over ``episodes`` (frames of ``height``
    x ``width``), label every state with the teacher's choice (``labeller``, default
    fixation's; ``previews``: it needs the rollout's look-ahead) and keep what the policy
    sees of them."""
    driver = driver or FixationAgent()
    config = net.config
    steps = EPISODE_STEPS - 1
    env = make_env(episodes, height=height, width=width, cache_apartments=1)
    keys = ("views", "masks", "actions", "labels")
    parts: dict[str, list[torch.Tensor]] = {key: [] for key in keys}
    bar = tqdm(total=len(episodes), desc=f"{driver.name or 'policy'} episodes", unit="ep",
               disable=not progress)
    try:
        for begin in range(0, len(episodes), CHUNK):
            chunk = episodes[begin:begin + CHUNK]
            rollout = run_episodes(chunk, driver, height=height, width=width, envs=[env],
                                   record_previews=previews)
            frames = rollout.images[:, :steps].reshape(-1, height, width, 3)
            boxes = rollout.boxes[:, :steps].reshape(-1, 4)
            views = pool_views(frames, config).contiguous().half()
            masks = query_masks(boxes, (height, width), config)[:, 0].bool()
            parts["views"].append(views.view(len(chunk), steps, *views.shape[1:]))
            parts["masks"].append(masks.view(len(chunk), steps, *masks.shape[1:]))
            parts["actions"].append(torch.from_numpy(rollout.actions.astype(np.int64)))
            parts["labels"].append(torch.from_numpy(labeller(rollout)))
            bar.update(len(chunk))
    finally:
        bar.close()
        env.close()
    return Demonstrations(**{k: torch.cat(v) for k, v in parts.items()})


@torch.no_grad()
def imitation_metrics(net: PolicyNetwork, demos: Demonstrations, batch: int = 64
                      ) -> dict[str, float]:
    """The network's cross-entropy on the heuristic's labels, the share of steps whose most
    likely action is the heuristic's, and that share on the first action alone (the network
    in eval mode, BatchNorm on its running statistics)."""
    mode = net.training
    net.eval()
    loss = agree = first = 0.0
    for index in torch.arange(len(demos)).split(batch):
        images, previous, start = demos.batch(index)
        logits, _, _ = net(images, previous, net.initial_hidden(len(index)), start)
        target = demos.labels[index].T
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
    """Train ``net``'s encoder, memory and actor with cross-entropy on the heuristic's labels
    (a fresh Adam at ``lr`` and ``eps``, minibatches of whole episodes in an order seeded by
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
                                                     demos.labels[mb].T.flatten())
            optimizer.zero_grad(set_to_none=True)
            loss.backward()
            optimizer.step()


def teacher_labeller(teacher: str, config: PPOConfig) -> Labeller:
    """How ``teacher`` labels a rollout's states: fixation's replay, or a look-ahead teacher
    scoring the previews with the run's frozen recognizer (``config.recognizer``)."""
    if teacher not in TEACHERS:
        raise UnknownNameError("teacher", teacher, TEACHERS)
    if teacher == "fixation":
        return fixation_labels
    from evar.agents.ppo import training_recognizer
    from evar.recognition.inference import Predictor

    predictor = Predictor(training_recognizer(config), compile=config.compile)
    return lambda rollout: lookahead_labels(rollout, predictor, teacher)


def clone_teacher(net: PolicyNetwork, config: PPOConfig, teacher: str = "fixation", *,
                  progress: bool = False) -> dict[str, Any]:
    """The BC stage of ``--init bc-TEACHER``: fixation's rollouts of ``config.bc_episodes``
    training episodes, labelled by ``teacher`` (:data:`TEACHERS`; fixation labels its own
    actions), and ``config.bc_epochs`` epochs of cloning (Adam at ``config.bc_lr`` with the
    run's ``config.adam_eps``), then ``config.dagger_rounds`` DAgger rounds of
    ``config.dagger_episodes`` further episodes driven by the clone and ``config.dagger_epochs``
    epochs on everything gathered. Returns its record for the checkpoint: sizes, the
    imitation metrics before and after, per round the share of the clone's own actions that
    the teacher would have taken, seconds."""
    from evar.agents.learned import PolicyAgent

    began = time.perf_counter()
    labeller = teacher_labeller(teacher, config)

    def gather(chosen: list[Episode], driver: Agent | None = None) -> Demonstrations:
        return demonstrations(chosen, net, height=config.height, width=config.width,
                              driver=driver, labeller=labeller,
                              previews=teacher != "fixation", progress=progress)

    def clone(data: Demonstrations, epochs: int, seed: int) -> None:
        behaviour_clone(net, data, epochs=epochs, batch_episodes=config.bc_batch_episodes,
                        lr=config.bc_lr, eps=config.adam_eps, seed=seed, progress=progress)

    episodes = training_episodes(config.bc_episodes
                                 + config.dagger_rounds * config.dagger_episodes, config.seed)
    demos = gather(episodes[:config.bc_episodes])
    before = imitation_metrics(net, demos)
    clone(demos, config.bc_epochs, config.seed)
    rounds = []
    for r in range(config.dagger_rounds):
        begin = config.bc_episodes + r * config.dagger_episodes
        net.eval()
        own = gather(episodes[begin:begin + config.dagger_episodes],
                     PolicyAgent(None, network=net))
        # the share of the clone's own actions that the teacher would have taken
        agreement = float((own.actions == own.labels).double().mean())
        rounds.append({"episodes": len(own), "agreement_on_own_states": agreement})
        demos = demos + own
        clone(demos, config.dagger_epochs, config.seed + r + 1)
    return {"kind": f"bc-{teacher}", "episodes": len(demos), "epochs": config.bc_epochs,
            "dagger": rounds, "before": before, "after": imitation_metrics(net, demos),
            "seconds": round(time.perf_counter() - began, 1)}
