"""``evar bench world``: apartment builds, episode sampling, env steps and training resets,
and our renderer against a bare mujoco.Renderer on the same poses."""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from typing import Any

import numpy as np

from evar.bench.machine import cpu_model
from evar.recognition.precision import native_bf16
from evar.world import AgentConfig, AgentPose, Renderer, build_apartment
from evar.world.episodes.records import Episode

PROTOTYPE_FPS = {(256, 320): 48.0, (128, 160): 62.0}
"""A prototype apartment measured when the world was designed (6 rooms, 60 furniture bodies,
~480 geoms): RGB + segmentation, fast settings, one core."""


def _free_camera(pose: AgentPose, camera_height: float) -> Any:
    import mujoco

    cam = mujoco.MjvCamera()
    cam.type = mujoco.mjtCamera.mjCAMERA_FREE
    cam.azimuth, cam.elevation, cam.distance = math.degrees(pose.yaw), math.degrees(pose.tilt), 1.0
    ce = math.cos(pose.tilt)
    cam.lookat[:] = [pose.x + ce * math.cos(pose.yaw), pose.y + ce * math.sin(pose.yaw),
                     camera_height + math.sin(pose.tilt)]
    return cam


def bench_world(*, seed: int = 2, split: str = "train", height: int = 256, width: int = 320,
                episodes: int = 20, apartments: int = 5, resets: int = 200,
                motion_episodes: int = 300) -> dict[str, Any]:
    """Measure apartment builds, episode sampling, env steps and rendering, in one run.

    ``env_steps_per_s``: the env (RGB + target mask, one process) over ``episodes`` sampled
    episodes of apartment ``seed`` with random actions, resets included in the time.
    ``render_fps``: our renderer alone doing the same renders (every observation the env
    made, resets' included). ``render_ceiling_per_s``: a bare ``mujoco.Renderer`` on the same
    model and poses doing an RGB and a segmentation render per pose. ``train_resets_per_s``:
    ``resets`` consecutive ``reset()`` calls of ``make_env(split="train")``, apartment builds
    included (from the shipped training pool where there is one, else sampled online).
    ``blocked_forward_rate`` and ``identical_frame_rate``: the fixation agent over the first
    ``motion_episodes`` shipped test episodes (:func:`fixation_motion`).
    """
    import mujoco

    from evar.world.episodes.sampling import sample_apartment_episodes

    build_s = []
    for k in range(apartments):
        start = time.perf_counter()
        build_apartment(seed + k, split)
        build_s.append(time.perf_counter() - start)
    start = time.perf_counter()
    sampled = sample_apartment_episodes(split, seed, episodes, seed=0)
    sampling_s = time.perf_counter() - start
    env_rate, views = _env_steps(sampled, height, width)
    apartment = build_apartment(seed, split)
    ours = Renderer(apartment, height, width)
    for _ in range(2):  # warm-up pass, as for the env
        start = time.perf_counter()
        for pose, target in views:
            ours.set_target(target)
            ours.render(pose, target_mask=True)
        ours_s = time.perf_counter() - start
    start = time.perf_counter()
    for pose, _ in views:
        ours.render(pose)
    ours_rgb_s = time.perf_counter() - start
    vfov, camera_height = ours.vfov_deg, ours.agent.camera_height
    ours.close()

    model, data = apartment.model, apartment.data
    model.vis.global_.fovy = vfov
    bare = mujoco.Renderer(model, height, width)
    cameras = [_free_camera(pose, camera_height) for pose, _ in views]
    bare.update_scene(data, camera=cameras[0])
    bare.render()

    def sweep() -> float:
        start = time.perf_counter()
        for cam in cameras:
            bare.update_scene(data, camera=cam)
            bare.render()
        return time.perf_counter() - start

    bare_rgb_s = sweep()
    bare.enable_segmentation_rendering()
    bare_seg_s = sweep()
    bare.close()

    render_fps = len(views) / ours_s
    ceiling = len(views) / (bare_rgb_s + bare_seg_s)
    return {
        "benchmark": "world",
        "cpu": cpu_model(),
        "bf16_native": native_bf16(),
        "height": height,
        "width": width,
        "apartment": apartment.apartment_id,
        "rooms": len(apartment.plan.rooms),
        "objects": len(apartment.objects),
        "geoms": int(model.ngeom),
        "frames": len(views),
        "build_seconds_mean": float(np.mean(build_s)),
        "build_seconds_max": float(np.max(build_s)),
        "episodes_per_s": len(sampled) / sampling_s,
        "env_steps_per_s": env_rate,
        "env_steps_per_s_vec2": _vector_env_steps(sampled, height, width),
        "render_fps": render_fps,
        "env_ratio_to_render": env_rate / render_fps,
        "render_rgb_fps": len(views) / ours_rgb_s,
        "render_ceiling_per_s": ceiling,
        "render_ceiling_rgb_per_s": len(views) / bare_rgb_s,
        "ratio_to_ceiling": render_fps / ceiling,
        "prototype_fps": PROTOTYPE_FPS.get((height, width)),
        **_train_resets(resets, height, width),
        **fixation_motion(motion_episodes, height, width),
    }


def _env_steps(episodes: list[Any], height: int, width: int
               ) -> tuple[float, list[tuple[AgentPose, int]]]:
    """Env steps per second with random actions, and every observation's (pose, target)."""
    from evar.task import EPISODE_STEPS
    from evar.world.env import make_env

    env = make_env(episodes, height=height, width=width, seed=0)
    for _ in range(2):  # the first pass warms up (apartment build, GL shader variants)
        rng = np.random.default_rng(0)
        infos = []
        start = time.perf_counter()
        for episode in episodes:
            infos.append(env.reset(options={"episode_id": episode.episode_id})[1])
            for _ in range(EPISODE_STEPS - 1):
                infos.append(env.step(int(rng.integers(5)))[4])
        elapsed = time.perf_counter() - start
    env.close()
    targets = {e.episode_id: e.target_id for e in episodes}
    views = [(AgentPose(*info["pose"]), targets[info["episode_id"]]) for info in infos]
    return len(episodes) * (EPISODE_STEPS - 1) / elapsed, views


def _vector_env_steps(episodes: list[Any], height: int, width: int) -> float:
    """Env steps per second of an ``AsyncVectorEnv`` of 2 with random actions."""
    from evar.task import EPISODE_STEPS
    from evar.world.env import make_vector_env

    vec = make_vector_env(2, episodes=episodes, height=height, width=width, seed=0)
    vec.reset(seed=0)
    rng = np.random.default_rng(0)
    calls = len(episodes) * (EPISODE_STEPS - 1) // 2
    start = time.perf_counter()
    for _ in range(calls):
        vec.step(rng.integers(5, size=2))
    elapsed = time.perf_counter() - start
    vec.close()
    return 2 * calls / elapsed


def _train_resets(count: int, height: int, width: int) -> dict[str, Any]:
    """``count`` consecutive resets of the training env, apartment builds included."""
    from evar.world.env import make_env

    env = make_env(split="train", height=height, width=width, seed=0)
    start = time.perf_counter()
    for _ in range(count):
        env.reset()
    elapsed = time.perf_counter() - start
    pool = env.episodes is not None
    env.close()
    return {"train_resets_per_s": count / elapsed, "train_pool": pool}


def fixation_motion(count: int, height: int, width: int, *,
                    episodes: Sequence[Episode] | None = None,
                    body: AgentConfig | None = None) -> dict[str, Any]:
    """How often the fixation agent's moves change little or nothing, over the first
    ``count`` shipped test episodes (or of ``episodes``), as fractions in [0, 1]:
    ``blocked_forward_rate``, the share of its ``move_forward`` actions that got less than
    half of the step (the rest slid along what they touched); ``collided_forward_rate``,
    the share that touched anything; ``identical_frame_rate``, the share of its steps whose
    frame is byte-identical to the previous one."""
    from evar.agents.heuristics import FixationAgent, centring_tolerance
    from evar.agents.loop import run_episodes
    from evar.data import split_file
    from evar.task import MOVE_FORWARD
    from evar.world.episodes.records import load_episodes

    body = body or AgentConfig()
    chosen = list(episodes if episodes is not None else load_episodes(split_file("test")))
    chosen = chosen[:count]
    agent = FixationAgent(tolerance=centring_tolerance(body, height, width))
    forward = blocked = collided = identical = steps = 0
    for start in range(0, len(chosen), 50):
        rollout = run_episodes(chosen[start:start + 50], agent, height=height, width=width,
                               body=body)
        moved = rollout.actions == MOVE_FORWARD
        travel = np.hypot(*np.moveaxis(np.diff(rollout.poses[..., :2], axis=1), -1, 0))
        forward += int(moved.sum())
        blocked += int((moved & (travel < body.forward_m / 2)).sum())
        collided += int((moved & rollout.collided[:, 1:]).sum())
        same = (rollout.images[:, 1:] == rollout.images[:, :-1]).all(axis=(2, 3, 4))
        identical += int(same.sum())
        steps += same.size
    return {"motion_episodes": len(chosen),
            "blocked_forward_rate": blocked / forward if forward else 0.0,
            "collided_forward_rate": collided / forward if forward else 0.0,
            "identical_frame_rate": identical / steps if steps else 0.0}


def format_world(result: dict[str, Any]) -> str:
    """Text summary of :func:`bench_world`."""
    lines = [
        f"world bench at {result['height']}x{result['width']}, {result['apartment']} "
        f"({result['rooms']} rooms, {result['objects']} objects, {result['geoms']} geoms)",
        f"  cpu: {result['cpu']}",
        f"  apartment build: mean {result['build_seconds_mean']:.2f} s, max "
        f"{result['build_seconds_max']:.2f} s",
        f"  ours, RGB + target mask: {result['render_fps']:.1f} fps "
        f"(RGB only {result['render_rgb_fps']:.1f})",
        f"  bare mujoco.Renderer, RGB + segmentation: {result['render_ceiling_per_s']:.1f} /s "
        f"(RGB only {result['render_ceiling_rgb_per_s']:.1f}); ratio "
        f"{result['ratio_to_ceiling']:.2f}",
    ]
    if result.get("prototype_fps"):
        lines.append("  design-time prototype (RGB + segmentation): "
                     f"{result['prototype_fps']:.0f} fps")
    lines.append(f"  env steps: {result['env_steps_per_s']:.1f} /s in one process "
                 f"({result['env_ratio_to_render']:.2f}x our render rate), "
                 f"{result['env_steps_per_s_vec2']:.1f} /s with AsyncVectorEnv(2)")
    lines.append(f"  episode sampling at 640x800: {result['episodes_per_s']:.1f} /s")
    lines.append(f"  fixation over {result['motion_episodes']} test episodes: "
                 f"{100 * result['blocked_forward_rate']:.0f} % of forward moves blocked "
                 f"({100 * result['collided_forward_rate']:.0f} % touched something), "
                 f"{100 * result['identical_frame_rate']:.0f} % of frames identical to the "
                 "previous one")
    lines.append(f"  training resets: {result['train_resets_per_s']:.1f} /s ("
                 + ("from the shipped pool" if result["train_pool"] else "sampled online")
                 + ")")
    return "\n".join(lines)
