"""``evar bench world``: apartment build time, our renderer against a bare mujoco.Renderer."""

from __future__ import annotations

import math
import time
from typing import Any

import numpy as np

from evar.task import ACTIONS
from evar.world import AgentPose, Renderer, build_apartment, step_pose
from evar.world.scene.apartment import Apartment

PROTOTYPE_FPS = {(256, 320): 48.0, (128, 160): 62.0}
"""DESIGN.md's prototype apartment, RGB + segmentation, fast settings, one core."""


def trajectory(apartment: Apartment, count: int, *, seed: int = 0,
               episode_length: int = 10) -> list[tuple[AgentPose, int]]:
    """Agent poses from random actions, restarted every ``episode_length`` steps at a random
    navigable cell facing a random object; each pose comes with that episode's target."""
    rng = np.random.default_rng(seed)
    free = np.argwhere(apartment.grid.navigable(0.18))
    targets = [o.index for o in apartment.targets]
    poses: list[tuple[AgentPose, int]] = []
    pose, target = AgentPose(0, 0, 0), targets[0]
    for k in range(count):
        if k % episode_length == 0:
            row, col = free[rng.integers(len(free))]
            target = targets[int(rng.integers(len(targets)))]
            x, y = (col + 0.5) * apartment.grid.resolution, (row + 0.5) * apartment.grid.resolution
            cx, cy = apartment.objects[target].center[:2]
            pose = AgentPose(x, y, math.atan2(cy - y, cx - x))
        else:
            pose, _ = step_pose(pose, int(rng.integers(len(ACTIONS))), apartment.grid)
        poses.append((pose, target))
    return poses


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
                frames: int = 200, apartments: int = 5, env_episodes: int = 20
                ) -> dict[str, Any]:
    """Measure apartment build time and render throughput at ``height x width``.

    ``render_fps``: our renderer, RGB + the target's visible mask, poses from a random walk.
    ``render_ceiling_per_s``: a bare ``mujoco.Renderer`` on the same model doing the same set
    of renders (an RGB render and a segmentation render per pose). With ``env_episodes``,
    also the rates of :func:`bench_env` (0 skips them).
    """
    import mujoco

    build_s = []
    for k in range(apartments):
        start = time.perf_counter()
        build_apartment(seed + k, split)
        build_s.append(time.perf_counter() - start)
    apartment = build_apartment(seed, split)
    poses = trajectory(apartment, frames, seed=seed)
    ours = Renderer(apartment, height, width)
    ours.render(poses[0][0])  # warm-up
    start = time.perf_counter()
    for pose, target in poses:
        ours.set_target(target)
        ours.render(pose, target_mask=True)
    ours_s = time.perf_counter() - start
    start = time.perf_counter()
    for pose, _ in poses:
        ours.render(pose)
    ours_rgb_s = time.perf_counter() - start
    ours.set_target(None)
    ours.close()

    model, data = apartment.model, apartment.data
    model.vis.global_.fovy = ours.vfov_deg
    bare = mujoco.Renderer(model, height, width)
    cameras = [_free_camera(pose, ours.agent.camera_height) for pose, _ in poses]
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

    render_fps = frames / ours_s
    ceiling = frames / (bare_rgb_s + bare_seg_s)
    env_rates = bench_env(split, seed, height, width, env_episodes) if env_episodes else {}
    return env_rates | {
        "benchmark": "world",
        "height": height,
        "width": width,
        "apartment": apartment.apartment_id,
        "rooms": len(apartment.plan.rooms),
        "objects": len(apartment.objects),
        "geoms": int(model.ngeom),
        "frames": frames,
        "build_seconds_mean": float(np.mean(build_s)),
        "build_seconds_max": float(np.max(build_s)),
        "render_fps": render_fps,
        "render_rgb_fps": frames / ours_rgb_s,
        "render_ceiling_per_s": ceiling,
        "render_ceiling_rgb_per_s": frames / bare_rgb_s,
        "ratio_to_ceiling": render_fps / ceiling,
        "prototype_fps": PROTOTYPE_FPS.get((height, width)),
        "env_ratio_to_ceiling": env_rates.get("env_steps_per_s", 0.0) / ceiling,
    }


def bench_env(split: str, seed: int, height: int, width: int, episodes: int) -> dict[str, float]:
    """Episode-sampling rate (at 640x800) and env steps per second, one process and an
    ``AsyncVectorEnv`` of 2, with random actions."""
    from evar.task import EPISODE_STEPS
    from evar.world.env import make_env, make_vector_env
    from evar.world.episodes.sampling import sample_apartment_episodes

    start = time.perf_counter()
    sampled = sample_apartment_episodes(split, seed, episodes, seed=0)
    sampling_s = time.perf_counter() - start
    env = make_env(sampled, height=height, width=width, seed=0)
    env.reset()  # build and warm up
    rng = np.random.default_rng(0)
    start = time.perf_counter()
    steps = 0
    for episode in sampled:
        env.reset(options={"episode_id": episode.episode_id})
        for _ in range(EPISODE_STEPS - 1):
            env.step(int(rng.integers(5)))
            steps += 1
    env_s = time.perf_counter() - start
    env.close()
    vec = make_vector_env(2, episodes=sampled, height=height, width=width, seed=0)
    vec.reset(seed=0)
    calls = len(sampled) * (EPISODE_STEPS - 1) // 2
    start = time.perf_counter()
    for _ in range(calls):
        vec.step(rng.integers(5, size=2))
    vec_s = time.perf_counter() - start
    vec.close()
    return {"episodes_per_s": len(sampled) / sampling_s, "env_steps_per_s": steps / env_s,
            "env_steps_per_s_vec2": 2 * calls / vec_s}


def format_world(result: dict[str, Any]) -> str:
    """Text summary of :func:`bench_world`."""
    lines = [
        f"world bench at {result['height']}x{result['width']}, {result['apartment']} "
        f"({result['rooms']} rooms, {result['objects']} objects, {result['geoms']} geoms)",
        f"  apartment build: mean {result['build_seconds_mean']:.2f} s, max "
        f"{result['build_seconds_max']:.2f} s",
        f"  ours, RGB + target mask: {result['render_fps']:.1f} fps "
        f"(RGB only {result['render_rgb_fps']:.1f})",
        f"  bare mujoco.Renderer, RGB + segmentation: {result['render_ceiling_per_s']:.1f} /s "
        f"(RGB only {result['render_ceiling_rgb_per_s']:.1f}); ratio "
        f"{result['ratio_to_ceiling']:.2f}",
    ]
    if result.get("prototype_fps"):
        lines.append("  DESIGN.md prototype (RGB + segmentation): "
                     f"{result['prototype_fps']:.0f} fps")
    if "env_steps_per_s" in result:
        lines.append(f"  env steps: {result['env_steps_per_s']:.1f} /s in one process "
                     f"({result['env_ratio_to_ceiling']:.2f}x the ceiling), "
                     f"{result['env_steps_per_s_vec2']:.1f} /s with AsyncVectorEnv(2)")
        lines.append(f"  episode sampling at 640x800: {result['episodes_per_s']:.1f} /s")
    return "\n".join(lines)
