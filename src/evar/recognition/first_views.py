"""The first view of each episode, rendered at a recognizer's resolution (for evaluation)."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np
from tqdm import tqdm

from evar.fileio import atomic_write_npz
from evar.world.env import make_env
from evar.world.episodes import Episode, load_episodes


def render_first_views(episodes: Sequence[Episode], height: int, width: int, *,
                       progress: bool = True) -> dict[str, np.ndarray]:
    """``images`` uint8[N, H, W, 3], ``boxes`` float32[N, 4], ``labels``, ``difficulty``.

    Episodes are grouped by apartment so each apartment is built once.
    """
    order = sorted(range(len(episodes)), key=lambda i: (episodes[i].split,
                                                        episodes[i].apartment_seed))
    env = make_env([episodes[i] for i in order], height=height, width=width,
                   cache_apartments=1)
    images = np.zeros((len(episodes), height, width, 3), np.uint8)
    boxes = np.zeros((len(episodes), 4), np.float32)
    try:
        for i in tqdm(order, desc="first views", unit="ep", disable=not progress):
            obs, _ = env.reset(options={"episode_id": episodes[i].episode_id})
            images[i], boxes[i] = obs["rgb"], obs["query_box"]
    finally:
        env.close()
    labels = np.array([e.target_category_index for e in episodes], np.int64)
    difficulty = np.array([e.difficulty for e in episodes], np.int64)
    return {"images": images, "boxes": boxes, "labels": labels, "difficulty": difficulty}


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
