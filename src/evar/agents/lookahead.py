"""Greedy look-ahead teachers: the action whose next view the recognizer likes best.

At a step of an episode the teacher knows, from the simulator, what each of the five actions
would show (:meth:`~evar.world.env.ActiveRecognitionEnv.preview`; recorded by
``run_episodes(record_previews=True)``). It scores every candidate view by the opinion it
would leave once fused (ds, the paper's rule) with the views so far, and takes the best:

- ``oracle``: the fused belief in the true class (privileged: it knows the label; the paper's
  reward r = b_y, but of the fused opinion rather than the new view's, maximised one step
  ahead);
- ``confident``: the fused top belief (it needs no label: it seeks the view it would be surest
  about).

No agent may look ahead; a teacher may. Behaviour cloning a teacher with DAgger
(:mod:`evar.agents.imitation`) only needs its choice at every state the student reached,
which :func:`lookahead_labels` gives from a rollout with previews.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import torch

from evar.agents.loop import Rollout
from evar.errors import ConfigError, UnknownNameError
from evar.evidence.fusion import ds_combine

LOOKAHEAD_OBJECTIVES: tuple[str, ...] = ("oracle", "confident")
"""How a look-ahead teacher scores a candidate (see the module docstring)."""

Recognize = Callable[[np.ndarray, np.ndarray], dict[str, np.ndarray]]
"""uint8 images [N, H, W, 3] and boxes [N, 4] -> ``belief`` [N, K] and ``uncertainty`` [N]
(a :class:`~evar.recognition.inference.Predictor`)."""


def candidate_scores(belief: torch.Tensor, uncertainty: torch.Tensor,
                     candidate_belief: torch.Tensor, candidate_uncertainty: torch.Tensor,
                     labels: torch.Tensor, objective: str) -> torch.Tensor:
    """Scores [..., A] of A candidate views: each candidate's opinion (``candidate_belief``
    [..., A, K], ``candidate_uncertainty`` [..., A]) ds-fused with the opinion so far
    (``belief`` [..., K], ``uncertainty`` [...]), read by ``objective`` (``labels`` [...]:
    the true classes, used by ``oracle`` only)."""
    if objective not in LOOKAHEAD_OBJECTIVES:
        raise UnknownNameError("look-ahead objective", objective, LOOKAHEAD_OBJECTIVES)
    fused = ds_combine(belief.unsqueeze(-2), uncertainty.unsqueeze(-1), candidate_belief,
                       candidate_uncertainty)
    if objective == "confident":
        return fused.belief.max(dim=-1).values
    index = labels[..., None, None].expand(*fused.belief.shape[:-1], 1)
    return fused.belief.gather(-1, index).squeeze(-1)


def lookahead_labels(rollout: Rollout, recognize: Recognize, objective: str) -> np.ndarray:
    """int64[E, T - 1]: the teacher's action at every step of ``rollout`` (whoever drove it):
    the candidate whose preview scores best fused with the views seen so far (ties: the
    lower action index). ``rollout`` must hold its images and previews. Only the first views
    and the previews are recognised: each later view is the preview of the action taken
    before it (checked)."""
    if rollout.previews is None or rollout.preview_boxes is None:
        raise ConfigError("a look-ahead teacher needs a rollout with previews "
                          "(run_episodes(record_previews=True))")
    if objective == "oracle" and (rollout.labels < 0).any():
        raise ConfigError("the oracle teacher needs every target's label (no open-set "
                          "episodes)")
    count, steps, choices = rollout.previews.shape[:3]
    size = rollout.previews.shape[3:]
    taken = rollout.actions[:, :steps].astype(np.int64)
    for previews, views in ((rollout.previews, rollout.images),
                            (rollout.preview_boxes, rollout.boxes)):
        index = taken.reshape(count, steps, 1, *[1] * (previews.ndim - 3))
        if not np.array_equal(np.take_along_axis(previews, index, axis=2)[:, :, 0],
                              views[:, 1:steps + 1]):
            raise ConfigError("the rollout's previews of the actions taken differ from the "
                              "views that followed them")
    first = recognize(rollout.images[:, 0], rollout.boxes[:, 0])
    ahead = recognize(rollout.previews.reshape(-1, *size), rollout.preview_boxes.reshape(-1, 4))
    candidate_belief = torch.from_numpy(ahead["belief"]).view(count, steps, choices, -1)
    candidate_uncertainty = torch.from_numpy(ahead["uncertainty"]).view(count, steps, choices)
    episodes = torch.arange(count)
    labels = torch.from_numpy(rollout.labels.astype(np.int64))
    fused_b = torch.from_numpy(first["belief"])
    fused_u = torch.from_numpy(first["uncertainty"])
    chosen = np.zeros((count, steps), np.int64)
    for t in range(steps):
        if t:  # the view taken at t is the preview of step t - 1's action
            action = torch.from_numpy(taken[:, t - 1])
            fused_b, fused_u = ds_combine(fused_b, fused_u,
                                          candidate_belief[episodes, t - 1, action],
                                          candidate_uncertainty[episodes, t - 1, action])
        scores = candidate_scores(fused_b, fused_u, candidate_belief[:, t],
                                  candidate_uncertainty[:, t], labels, objective)
        chosen[:, t] = scores.argmax(dim=-1).numpy()
    return chosen
