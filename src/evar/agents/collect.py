"""Collect the recognizer's training frames with the paper's heuristic.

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

from evar.agents.policies import FixationAgent
from evar.errors import ConfigError, require_fields
from evar.recognition.shards import load_manifest, save_manifest, write_shard
from evar.world.apartment import build_apartment
from evar.world.env import EPISODE_STEPS, TRAIN_APARTMENTS, make_env
from evar.world.sampling import EpisodeSampler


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
            :class:`FixationAgent`'s evaluation default is (0.13, 0.16).
        seed: collection seed; shard k depends only on (seed, k).
    """

    shards: int = 60
    apartments_per_shard: int = 4
    episodes_per_apartment: int = 12
    height: int = 256
    width: int = 320
    random_forward: float = 0.2
    fixation_tolerance: tuple[float, float] = (0.12, 0.12)
    seed: int = 0

    def __post_init__(self) -> None:
        require_fields(self, ("shards", "apartments_per_shard", "episodes_per_apartment",
                              "height", "width"), at_least=1)


def collect_shard(config: CollectConfig, index: int) -> dict[str, np.ndarray]:
    """Roll out shard ``index``: deterministic given (config, index)."""
    rng = np.random.default_rng(np.random.SeedSequence([zlib.crc32(b"frames"), config.seed,
                                                        index]))
    frames: dict[str, list] = {k: [] for k in ("images", "boxes", "labels", "difficulty",
                                               "steps", "visible_pixels")}
    seeds = rng.choice(TRAIN_APARTMENTS, size=config.apartments_per_shard, replace=False)
    for seed in seeds:
        sampler = EpisodeSampler(build_apartment(int(seed), "train"))
        episodes = [e for k in range(config.episodes_per_apartment)
                    if (e := sampler.sample(rng, f"train-{int(seed):05d}-c{index}-{k}"))]
        sampler.close()
        if not episodes:
            continue
        env = make_env(episodes, height=config.height, width=config.width)
        agent = FixationAgent(rng, random_forward=config.random_forward,
                              tolerance=config.fixation_tolerance)
        for episode in episodes:
            obs, info = env.reset(options={"episode_id": episode.episode_id})
            agent.reset(obs)
            for step in range(EPISODE_STEPS):
                if obs["target_visible"]:
                    frames["images"].append(obs["rgb"])
                    frames["boxes"].append(obs["query_box"])
                    frames["labels"].append(info["target_category_index"])
                    frames["difficulty"].append(episode.difficulty)
                    frames["steps"].append(step)
                    frames["visible_pixels"].append(int(obs["target_mask"].sum()))
                if step < EPISODE_STEPS - 1:
                    obs, _, _, _, info = env.step(agent.act(obs))
        env.close()
    dtypes = {"images": np.uint8, "boxes": np.float32, "labels": np.int16,
              "difficulty": np.int8, "steps": np.int8, "visible_pixels": np.int32}
    shape = {"images": (0, config.height, config.width, 3), "boxes": (0, 4)}
    return {k: np.asarray(v, dtype=dtypes[k]) if v else np.zeros(shape.get(k, (0,)), dtypes[k])
            for k, v in frames.items()}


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
