"""The recognizer's training frames, collected with the paper's heuristic.

Episodes are sampled online in training apartments (as the paper sampled HM3D); each is
rolled out for T = 10 steps by the fixation policy with 20 % random ``move_forward``; every
frame in which the target is visible is kept with its ground-truth box.
"""

from __future__ import annotations

import json
import zlib
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np
from tqdm import tqdm

from evar.agents.heuristics import FixationAgent
from evar.agents.loop import run_episodes
from evar.errors import ConfigError, check_field_types, require_fields
from evar.recognition.shards import load_manifest, save_manifest, write_shard
from evar.world.env import TRAIN_APARTMENTS
from evar.world.episodes.sampling import EpisodeSampler
from evar.world.scene.apartment import build_apartment

FRAME_DTYPES = {"images": np.uint8, "boxes": np.float32, "labels": np.int16,
                "difficulty": np.int8, "steps": np.int8, "visible_pixels": np.int32}
"""The arrays of a frame shard and their types."""


@dataclass(frozen=True)
class CollectConfig:
    """What to collect.

    Attributes:
        shards: number of shards.
        apartments_per_shard: training apartments visited per shard.
        episodes_per_apartment: episodes rolled out in each.
        height, width: frame size (the recognizer's input resolution).
        random_forward: share of random ``move_forward`` steps (paper: 0.2).
        fixation_tolerance: the fixation policy's centring tolerance (horizontal, vertical
            image fractions). The shipped recognizers' frames used (0.12, 0.12), which makes
            the policy tilt up and down around small vertical offsets (more varied views);
            :class:`FixationAgent`'s evaluation default is
            :func:`~evar.agents.heuristics.centring_tolerance` of the camera (the 36 deg
            camera of world v4 at 256x320: about (0.152, 0.190)).
        fixation_stuck_difference: the fixation policy's ``stuck_difference``. The shipped
            recognizers' frames used 3.0, the value before the evaluation default was
            raised to :data:`~evar.agents.heuristics.STUCK_DIFFERENCE` (world v3).
        seed: collection seed; shard k depends only on (seed, k).
    """

    shards: int = 120
    apartments_per_shard: int = 4
    episodes_per_apartment: int = 12
    height: int = 256
    width: int = 320
    random_forward: float = 0.2
    fixation_tolerance: tuple[float, float] = (0.12, 0.12)
    fixation_stuck_difference: float = 3.0
    seed: int = 0

    def __post_init__(self) -> None:
        check_field_types(self)
        require_fields(self, ("shards", "apartments_per_shard", "episodes_per_apartment",
                              "height", "width"), at_least=1)


def collect_shard(config: CollectConfig, index: int) -> dict[str, np.ndarray]:
    """Roll out shard ``index``: deterministic given (config, index)."""
    rng = np.random.default_rng(np.random.SeedSequence([zlib.crc32(b"frames"), config.seed,
                                                        index]))
    parts: dict[str, list[np.ndarray]] = {k: [] for k in FRAME_DTYPES}
    seeds = rng.choice(TRAIN_APARTMENTS, size=config.apartments_per_shard, replace=False)
    agent = FixationAgent(random_forward=config.random_forward,
                          tolerance=config.fixation_tolerance,
                          stuck_difference=config.fixation_stuck_difference)
    for seed in seeds:
        sampler = EpisodeSampler(build_apartment(int(seed), "train"))
        episodes = [e for k in range(config.episodes_per_apartment)
                    if (e := sampler.sample(rng, f"train-{int(seed):05d}-c{index}-{k}"))]
        sampler.close()
        if not episodes:
            continue
        # one generator for the whole shard, drawn episode after episode
        rollout = run_episodes(episodes, agent, height=config.height, width=config.width,
                               rngs=[rng] * len(episodes))
        keep = rollout.visible  # [E, T]: the frames in which the target is visible
        episode, step = np.nonzero(keep)
        parts["images"].append(rollout.images[keep])
        parts["boxes"].append(rollout.boxes[keep])
        parts["labels"].append(rollout.labels[episode])
        parts["difficulty"].append(rollout.difficulty[episode])
        parts["steps"].append(step)
        parts["visible_pixels"].append(rollout.pixels[keep])
    shape = {"images": (0, config.height, config.width, 3), "boxes": (0, 4)}
    return {k: np.concatenate(v).astype(FRAME_DTYPES[k]) if v
            else np.zeros(shape.get(k, (0,)), FRAME_DTYPES[k]) for k, v in parts.items()}


def collect(root: str | Path, config: CollectConfig, *, progress: bool = True) -> int:
    """Collect every missing shard of ``config`` into ``root``; returns the frame count.

    Resumable: finished shards are listed in the manifest and skipped. A directory made with
    another config is refused rather than mixed.
    """
    root = Path(root)
    root.mkdir(parents=True, exist_ok=True)
    manifest = load_manifest(root)
    wanted = json.loads(json.dumps(asdict(config)))  # as the manifest stores it
    if manifest["config"] not in (None, wanted):
        raise ConfigError(f"{root} holds frames of another collection config "
                          f"{manifest['config']}; use a new directory")
    manifest["config"] = wanted
    done = {entry["index"] for entry in manifest["shards"]}
    todo = [k for k in range(config.shards) if k not in done]
    bar = tqdm(total=config.shards, initial=len(done), desc="collect shards", unit="shard",
               disable=not progress)
    for index in todo:
        arrays = collect_shard(config, index)
        name = f"shard-{index:05d}.npz"
        digest = write_shard(root / name, arrays)
        manifest["shards"].append({"index": index, "file": name, "frames": len(arrays["labels"]),
                                   "sha256": digest})
        manifest["shards"].sort(key=lambda entry: entry["index"])
        save_manifest(root, manifest)
        bar.update(1)
        bar.set_postfix(frames=sum(e["frames"] for e in manifest["shards"]))
    bar.close()
    return sum(entry["frames"] for entry in manifest["shards"])
