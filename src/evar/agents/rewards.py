"""Rewards from a frozen recognizer, for training policies (paper Sec. 4.4).

``uncertainty`` is the paper's r^t = b^t_y: the belief in the true class of step t's opinion
(t = 2..T: the view each action leads to). With an evidential recognizer it is low both when
the view shows another class and when the view shows nothing recognisable (high u).
``binary`` is 1 when step t's top class is the true one (the paper's "w/o u-aware reward"
ablation; 0 for a vacuous opinion, which names no class).

Both need the target's class: an open-set target (label ``UNKNOWN_CLASS``, -1, of split
``test-open``) is refused by :func:`known_targets` rather than read as the last class.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np

from evar.errors import ConfigError, UnknownNameError
from evar.evidence import answers
from evar.recognition.inference import Predictor
from evar.task import UNKNOWN_CLASS

REWARDS: tuple[str, ...] = ("uncertainty", "binary")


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
    """Rewards float32[B] of opinions' beliefs [B, K] for the true classes ``labels`` [B]
    (known ones: see :func:`known_targets`)."""
    if kind not in REWARDS:
        raise UnknownNameError("reward", kind, REWARDS)
    belief = np.asarray(belief)
    labels = known_targets(labels)
    if kind == "uncertainty":
        return belief[np.arange(len(labels)), labels].astype(np.float32)
    return (answers(belief) == labels).astype(np.float32)  # a vacuous opinion: never


class RecognitionReward(gym.vector.VectorWrapper):
    """A vector env of :class:`~evar.world.env.ActiveRecognitionEnv` whose rewards come from
    a frozen recognizer, run once per step on every environment's view in one batch.

    ``step`` returns the reward of the view each action led to; a step that only reset an
    environment (gymnasium's next-step autoreset) gets 0. ``info["belief"]`` [N, K] and
    ``info["uncertainty"]`` [N] hold the recognizer's opinions, ``reset`` includes the first
    view's (which earns no reward).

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

    def score(self, obs: dict[str, np.ndarray], labels: Any
              ) -> tuple[np.ndarray, dict[str, np.ndarray]]:
        """The rewards float32[N] of views ``obs`` for true classes ``labels`` [N], and the
        recognizer's opinions on them (``belief`` [N, K], ``uncertainty`` [N])."""
        opinion = self._opinion(obs)
        return step_reward(opinion["belief"], labels, self.kind), opinion

    def _opinion(self, obs: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
        out = self.predictor(obs["rgb"], obs["query_box"])
        return {"belief": out["belief"], "uncertainty": out["uncertainty"]}

    def reset(self, *, seed: int | list[int] | None = None,
              options: dict[str, Any] | None = None) -> tuple[Any, dict[str, Any]]:
        """Reset every environment; the first views' opinions are in ``info``."""
        obs, info = self.env.reset(seed=seed, options=options)  # type: ignore[arg-type]
        self._ended[:] = False
        self._actions = None
        return obs, info | self._opinion(obs)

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
        self._ended = np.asarray(terminated) | np.asarray(truncated)
        return obs, rewards, terminated, truncated, info | opinion
