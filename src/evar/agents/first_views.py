"""The first view of each episode, rendered at a recognizer's resolution (for evaluating and
validating recognizers), through the episode loop."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from evar.agents.heuristics import SingleViewAgent
from evar.agents.loop import run_episodes
from evar.data import episodes_path
from evar.fileio import atomic_write_npz
from evar.world.episodes.records import Episode, load_episodes

if TYPE_CHECKING:  # the training module (TensorBoard and all) is not needed to render views
    from evar.recognition.config import TrainConfig
    from evar.recognition.train import ValViews


def render_first_views(episodes: Sequence[Episode], height: int, width: int, *,
                       progress: bool = True) -> dict[str, np.ndarray]:
    """``images`` uint8[N, H, W, 3], ``boxes`` float32[N, 4], ``labels``, ``difficulty``.

    Episodes are grouped by apartment so each apartment is built once.
    """
    rollout = run_episodes(episodes, SingleViewAgent(), height=height, width=width,
                           progress=progress)
    return {"images": rollout.images[:, 0], "boxes": rollout.boxes[:, 0],
            "labels": rollout.labels, "difficulty": rollout.difficulty}


def cached_first_views(path: str | Path, height: int, width: int, *, limit: int | None = None,
                       cache_dir: str | Path | None = None, progress: bool = True
                       ) -> dict[str, np.ndarray]:
    """:func:`render_first_views` of an episodes file, cached as ``.npz`` in ``cache_dir``."""
    episodes = load_episodes(path)[:limit]
    if cache_dir is None:
        return render_first_views(episodes, height, width, progress=progress)
    key = f"{Path(path).name.split('.')[0]}-{len(episodes)}-{height}x{width}.npz"
    cached = Path(cache_dir) / key
    if cached.exists():
        with np.load(cached) as data:
            return {k: data[k] for k in data.files}
    views = render_first_views(episodes, height, width, progress=progress)
    atomic_write_npz(cached, dict(views))
    return views


def validation_views(config: TrainConfig, out: str | Path, *, progress: bool = True
                     ) -> ValViews:
    """The validation views of a recognizer training run: ``config.val_episodes``' first
    ``val_limit`` first views, cached under ``out/cache``."""

    def views(height: int, width: int) -> dict[str, np.ndarray]:
        return cached_first_views(episodes_path(config.val_episodes), height, width,
                                  limit=config.val_limit, cache_dir=Path(out) / "cache",
                                  progress=progress)

    return views
