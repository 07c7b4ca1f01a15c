"""Rewards from a frozen recognizer, for training policies (paper Sec. 4.4).

``uncertainty`` is the paper's r^t = b^t_y: the belief in the true class of step t's opinion
(t = 2..T: the view each action leads to). With an evidential recognizer it is low both when
the view shows another class and when the view shows nothing recognisable (high u).
``binary`` is 1 when step t's top class is the true one (the paper's "w/o u-aware reward"
ablation; 0 for a vacuous opinion, which names no class). ``fused`` (not in the paper) is how
much view t raised the belief in the true class of the opinion fused (ds, the paper's Eq. 4)
over views 1..t: a return of T - 1 such steps is the final fused b_y less the first view's,
which no action changes, so the policy is paid for what the evaluation scores, the fused
answer at T, rather than for good views one at a time (views that repeat one another earn
per-view rewards again and again, but add little once fused).

All three need the target's class: an open-set target (label ``UNKNOWN_CLASS``, -1, of split
``test-open``) is refused by :func:`known_targets` rather than read as the last class.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
import torch

from evar.errors import ConfigError, UnknownNameError
from evar.evidence import answers
from evar.evidence.fusion import ds_combine
from evar.evidence.opinion import Opinion
from evar.recognition.inference import Predictor
from evar.task import UNKNOWN_CLASS

PER_VIEW_REWARDS: tuple[str, ...] = ("uncertainty", "binary")
"""Rewards of a view's own opinion (:func:`step_reward`)."""
REWARDS: tuple[str, ...] = (*PER_VIEW_REWARDS, "fused")


def known_targets(labels: Any) -> np.ndarray:
    """``labels`` as int64, or one :class:`~evar.errors.ConfigError` where any is an open-set
    target's (< 0), which indexing would silently read as the last class."""
    labels = np.asarray(labels, np.int64)
    if (labels < 0).any():
        raise ConfigError(f"target class index {UNKNOWN_CLASS} (an open-set target): policy "
                          "rewards and their validation need a known target class; test-open "
                          "is for evaluation (evar eval), train on the training pool")
    return labels


def step_reward(belief: np.ndarray, labels: np.ndarray, kind: str) -> np.ndarray:
    """Per-view rewards float32[B] of opinions' beliefs [B, K] for the true classes
    ``labels`` [B] (known ones: see :func:`known_targets`). ``fused`` depends on the views
    before: :func:`fused_gain`."""
    if kind == "fused":
        raise ValueError("the fused reward depends on the views before: fused_gain")
    if kind not in PER_VIEW_REWARDS:
        raise UnknownNameError("reward", kind, PER_VIEW_REWARDS)
    belief = np.asarray(belief)
    labels = known_targets(labels)
    if kind == "uncertainty":
        return belief[np.arange(len(labels)), labels].astype(np.float32)
    return (answers(belief) == labels).astype(np.float32)  # a vacuous opinion: never


def as_opinion(opinion: dict[str, np.ndarray]) -> Opinion:
    """A recognizer's ``belief`` [B, K] and ``uncertainty`` [B] as a float64 opinion."""
    return Opinion(torch.from_numpy(np.asarray(opinion["belief"], np.float64)),
                   torch.from_numpy(np.asarray(opinion["uncertainty"], np.float64)))


def fused_gain(fused: Opinion, view: Opinion, labels: Any) -> tuple[np.ndarray, Opinion]:
    """The ``fused`` reward: ``fused`` (the opinion of views 1..t-1, [B, K] and [B]) fused
    with view t's by ds; returns the rise of the belief in the true classes ``labels`` [B],
    float32[B], and the new fused opinion."""
    labels = torch.from_numpy(known_targets(labels))
    rows = torch.arange(len(labels))
    new = ds_combine(fused.belief, fused.uncertainty, view.belief, view.uncertainty)
    gain = new.belief[rows, labels] - fused.belief[rows, labels]
    return gain.numpy().astype(np.float32), new


class RecognitionReward(gym.vector.VectorWrapper):
    """A vector env of :class:`~evar.world.env.ActiveRecognitionEnv` whose rewards come from
    a frozen recognizer, run once per step on every environment's view in one batch.

    ``step`` returns the reward of the view each action led to; a step that only reset an
    environment (gymnasium's next-step autoreset) gets 0. ``info["belief"]`` [N, K] and
    ``info["uncertainty"]`` [N] hold the recognizer's opinions, ``reset`` includes the first
    view's (which earns no reward). For the ``fused`` reward it keeps each environment's
    opinion fused over its episode's views so far.

    A trainer may split a step to overlap the recognizer with rendering: ``step_async``
    (the subprocesses of an ``AsyncVectorEnv`` start rendering), :meth:`score` on the
    previous views meanwhile, then ``step_wait`` for the new views, unscored.
    """

    def __init__(self, env: gym.vector.VectorEnv, predictor: Predictor, kind: str) -> None:
        super().__init__(env)
        if kind not in REWARDS:
            raise UnknownNameError("reward", kind, REWARDS)
        self.predictor, self.kind = predictor, kind
        self._ended = np.zeros(env.num_envs, bool)
        self._actions: Any = None
        self._fused: Opinion | None = None  # the fused reward's opinions so far

    def score(self, obs: dict[str, np.ndarray], labels: Any
              ) -> tuple[np.ndarray, dict[str, np.ndarray]]:
        """The rewards float32[N] of views ``obs`` for true classes ``labels`` [N], and the
        recognizer's opinions on them (``belief`` [N, K], ``uncertainty`` [N])."""
        opinion = self._opinion(obs)
        if self.kind != "fused":
            return step_reward(opinion["belief"], labels, self.kind), opinion
        if self._fused is None:
            raise RuntimeError("RecognitionReward.score before reset")
        rewards, self._fused = fused_gain(self._fused, as_opinion(opinion), labels)
        return rewards, opinion

    def _opinion(self, obs: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
        out = self.predictor(obs["rgb"], obs["query_box"])
        return {"belief": out["belief"], "uncertainty": out["uncertainty"]}

    def reset(self, *, seed: int | list[int] | None = None,
              options: dict[str, Any] | None = None) -> tuple[Any, dict[str, Any]]:
        """Reset every environment; the first views' opinions are in ``info``."""
        obs, info = self.env.reset(seed=seed, options=options)  # type: ignore[arg-type]
        self._ended[:] = False
        self._actions = None
        opinion = self._opinion(obs)
        if self.kind == "fused":
            self._fused = as_opinion(opinion)
        return obs, info | opinion

    def step_async(self, actions: Any) -> None:
        """Start a step: an ``AsyncVectorEnv`` renders in its subprocesses until
        :meth:`step_wait`; any other vector env steps then."""
        if isinstance(self.env, gym.vector.AsyncVectorEnv):
            self.env.step_async(actions)
        else:
            self._actions = actions

    def step_wait(self) -> tuple[Any, np.ndarray, np.ndarray, np.ndarray, dict[str, Any]]:
        """The new views of the step :meth:`step_async` began, with zero rewards (the
        recognizer has not seen them: :meth:`score` them)."""
        if self._actions is not None:
            actions, self._actions = self._actions, None
            return self.env.step(actions)
        return self.env.step_wait()  # type: ignore[attr-defined]

    def step(self, actions: Any) -> tuple[Any, np.ndarray, np.ndarray, np.ndarray,
                                          dict[str, Any]]:
        """Step every environment; rewards from the recognizer's opinion on the new views."""
        obs, _, terminated, truncated, info = self.env.step(actions)
        rewards, opinion = self.score(obs, info["target_category_index"])
        rewards[self._ended] = 0.0  # those environments were only reset
        if self._fused is not None and self._ended.any():  # ... their first views' opinions
            first = torch.from_numpy(self._ended)
            view = as_opinion(opinion)
            self._fused = Opinion(
                torch.where(first[:, None], view.belief, self._fused.belief),
                torch.where(first, view.uncertainty, self._fused.uncertainty))
        self._ended = np.asarray(terminated) | np.asarray(truncated)
        return obs, rewards, terminated, truncated, info | opinion
