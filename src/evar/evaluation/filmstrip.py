"""Episode filmstrips (paper Fig. 2): the T views with the query box, and under each view the
top beliefs and the uncertainty, for that step alone and fused over steps 1..t."""

from __future__ import annotations

import hashlib
import io
import re
from pathlib import Path
from typing import Any

import numpy as np
import torch
from PIL import Image, ImageDraw

from evar.agents.base import Agent
from evar.agents.loop import run_episodes
from evar.errors import DataFileError
from evar.evaluation.rollout import Records
from evar.evidence import RunningFusion
from evar.fileio import atomic_write_bytes
from evar.task import CATEGORIES
from evar.world.episodes.records import Episode

BLOCK = 56  # pixels of one bar block (title + three classes + uncertainty)


def replay(episode: Episode, agent: Agent, seed: int, records: Records, height: int,
           width: int) -> dict[str, Any]:
    """Frames and boxes of one episode replayed through the episode loop exactly as
    ``evar eval`` ran it, with the recognizer's opinions from the evaluation's ``records``
    (per step, and fused by ``ds`` over steps 1..t).

    Raises:
        DataFileError: if the replay does not retrace the records (another world version or
            other episodes than the evaluation's).
    """
    rollout = run_episodes([episode], agent, height=height, width=width, seed=seed)
    row = records.episode(episode.episode_id)
    if not (np.array_equal(rollout.pixels[0], records.pixels[row])
            and np.array_equal(rollout.actions[0], records.actions[row])):
        raise DataFileError(f"episode {episode.episode_id}: the replay does not retrace the "
                            "evaluation's records (another world version or episodes file?)")
    steps = rollout.views
    belief, uncertainty = records.belief[row, :steps], records.uncertainty[row, :steps]
    fusion = RunningFusion("ds")
    fused = [fusion.update(torch.from_numpy(b.astype(np.float64)), torch.tensor(float(u)))
             for b, u in zip(belief, uncertainty, strict=True)]
    return {"frames": list(rollout.images[0]), "boxes": list(rollout.boxes[0]),
            "belief": belief, "uncertainty": uncertainty,
            "fused_belief": np.stack([f.belief.numpy() for f in fused]),
            "fused_uncertainty": np.array([float(f.uncertainty) for f in fused])}


def safe_name(episode_id: str) -> str:
    """A file name for an episode id that stays inside its folder: characters other than
    letters, digits, ``.``, ``_`` and ``-`` become ``_`` (a short hash then keeps names
    distinct), and no name starts with a dot."""
    name = re.sub(r"[^A-Za-z0-9._-]", "_", episode_id).lstrip(".") or "episode"
    if name != episode_id:
        name = f"{name[:80]}-{hashlib.sha256(episode_id.encode()).hexdigest()[:8]}"
    return name


def _bars(draw: ImageDraw.ImageDraw, x0: int, y0: int, width: int, belief: np.ndarray,
          uncertainty: float, truth: int, title: str) -> None:
    draw.text((x0 + 2, y0), title, fill=(0, 0, 0))
    top = np.argsort(-belief)[:3]
    rows = [(CATEGORIES[k][:12], float(belief[k]), (40, 160, 60) if k == truth
             else (90, 120, 200)) for k in top] + [("uncertainty", uncertainty, (210, 60, 60))]
    for r, (name, value, color) in enumerate(rows):
        y = y0 + 12 + r * 10
        draw.rectangle((x0 + 70, y, x0 + 70 + int(value * (width - 74)), y + 7), fill=color)
        draw.text((x0 + 2, y - 2), name, fill=(0, 0, 0))


def filmstrip_image(replayed: dict[str, Any], truth: int) -> Image.Image:
    """One PIL image: frames on top, per-step and fused bars under each; the bar of class
    ``truth`` is green (none for an unknown target, ``UNKNOWN_CLASS``)."""
    frames = replayed["frames"]
    height, width = frames[0].shape[:2]
    sheet = Image.new("RGB", (width * len(frames), height + 2 * BLOCK + 4), (255, 255, 255))
    draw = ImageDraw.Draw(sheet)
    for t, frame in enumerate(frames):
        x0 = t * width
        sheet.paste(Image.fromarray(frame), (x0, 0))
        bx0, by0, bx1, by1 = (float(v) for v in replayed["boxes"][t])
        draw.rectangle((x0 + bx0, by0, x0 + bx1 - 1, by1 - 1), outline=(255, 220, 0), width=2)
        draw.text((x0 + 4, 4), f"t={t + 1}", fill=(255, 255, 255))
        _bars(draw, x0, height + 2, width, replayed["belief"][t],
              float(replayed["uncertainty"][t]), truth, "this view")
        _bars(draw, x0, height + 2 + BLOCK, width, replayed["fused_belief"][t],
              float(replayed["fused_uncertainty"][t]), truth, "fused (ds)")
    return sheet


def write_filmstrip(replayed: dict[str, Any], truth: int, path: Path) -> tuple[Path, Path]:
    """The filmstrip PNG and an animated GIF of the frames (one step per 600 ms)."""
    png = io.BytesIO()
    filmstrip_image(replayed, truth).save(png, format="PNG", optimize=True)
    png_path = atomic_write_bytes(path.with_suffix(".png"), png.getvalue())
    gif = io.BytesIO()
    frames = [Image.fromarray(f) for f in replayed["frames"]]
    frames[0].save(gif, format="GIF", save_all=True, append_images=frames[1:], duration=600,
                   loop=0)
    return png_path, atomic_write_bytes(path.with_suffix(".gif"), gif.getvalue())
