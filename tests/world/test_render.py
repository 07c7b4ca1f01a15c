import math
import subprocess
import sys

import numpy as np
import pytest

from evar.errors import ConfigError
from evar.world import AgentPose, Renderer, build_apartment, step_pose
from evar.world.scene.studio import build_studio
from evar.world.sim.kinematics import AgentConfig
from evar.world.sim.render import enlarged_fovy

RADIUS = AgentConfig().radius


def _poses(apartment, count, seed=0):
    rng = np.random.default_rng(seed)
    free = np.argwhere(apartment.grid.navigable(RADIUS))
    res = apartment.grid.resolution
    for _ in range(count):
        row, col = free[rng.integers(len(free))]
        yield AgentPose((col + 0.5) * res, (row + 0.5) * res, float(rng.uniform(-math.pi, math.pi)),
                        float(rng.choice([-0.35, 0.0, 0.35])))


def test_same_seed_and_actions_give_identical_images():
    images = []
    for _ in range(2):
        apartment = build_apartment(4, "test")
        renderer = Renderer(apartment, 64, 80)
        pose = next(_poses(apartment, 1, seed=3))
        frames = []
        for action in [0, 1, 1, 3, 0, 2, 4, 4, 0]:
            pose, _ = step_pose(pose, action, apartment.grid)
            frames.append(renderer.render(pose).rgb)
        renderer.close()
        images.append(np.stack(frames))
    assert np.array_equal(images[0], images[1])


def test_culling_never_changes_the_image(apartment, renderer):
    unculled = Renderer(apartment, 128, 160, cull=False)
    for pose in _poses(apartment, 40, seed=1):
        assert np.array_equal(renderer.render(pose).rgb, unculled.render(pose).rgb), pose
    unculled.close()


def test_target_mask_covers_exactly_the_targets_geoms(apartment, renderer):
    checked = 0
    for pose in _poses(apartment, 60, seed=2):
        renderer.set_target(None)
        segmentation = renderer.render_segmentation(pose)
        visible = [i for i in np.unique(segmentation) if i >= 0]
        if not visible:
            continue
        target = int(visible[0])
        renderer.set_target(target)
        mask = renderer.render(pose, target_mask=True).target_mask.astype(bool)
        truth = segmentation == target
        assert np.sum(mask != truth) <= max(2, 0.002 * truth.sum())
        alone = renderer.render_target_alone(pose).astype(bool)
        assert np.all(alone[mask])  # visible pixels are a subset of the unoccluded ones
        checked += 1
    renderer.set_target(None)
    assert checked >= 20


def test_enlarged_window_keeps_focal_length(apartment, renderer):
    assert math.tan(math.radians(enlarged_fovy(77.32)) / 2) == pytest.approx(
        2 * math.tan(math.radians(77.32) / 2))
    for pose in _poses(apartment, 30, seed=4):
        renderer.set_target(None)
        segmentation = renderer.render_segmentation(pose)
        ids, counts = np.unique(segmentation[segmentation >= 0], return_counts=True)
        if len(ids) == 0 or counts.max() < 200:
            continue
        renderer.set_target(int(ids[counts.argmax()]))
        normal = renderer.render_target_alone(pose)
        big = renderer.render_target_alone(pose, enlarged=True)
        h, w = normal.shape
        assert big.shape == (2 * h, 2 * w)
        centre = big[h // 2:h // 2 + h, w // 2:w // 2 + w]
        assert np.mean(centre == normal) > 0.99
        assert big.sum() >= 0.95 * normal.sum()
    renderer.set_target(None)


def test_depth_is_metric():
    studio = build_studio("plant", variants=1)
    renderer = Renderer(studio, 64, 80, cull=False)
    # 3 m in front of the backdrop (its face at y = -0.01), 2.5 m to the side of the plant
    frame = renderer.render(AgentPose(2.5, 2.99, -math.pi / 2, 0.0), depth=True)
    assert frame.depth[32, 40] == pytest.approx(3.0, abs=0.01)
    renderer.close()


def test_bad_renderer_arguments(apartment):
    with pytest.raises(ConfigError, match="resolution"):
        Renderer(apartment, 1280, 1600)
    studio = build_studio("sofa", variants=1)
    with pytest.raises(ConfigError, match="culling"):
        Renderer(studio, 64, 80)
    renderer = Renderer(studio, 64, 80, cull=False)
    with pytest.raises(ConfigError, match="set_target"):
        renderer.render(AgentPose(0, 2, 0), target_mask=True)
    with pytest.raises(ConfigError, match="out of range"):
        renderer.set_target(5)
    renderer.close()


def test_closing_one_renderer_keeps_others_working(apartment):
    pose = next(_poses(apartment, 1, seed=8))
    first = Renderer(apartment, 64, 80)
    expected = first.render(pose).rgb
    second = Renderer(apartment, 64, 80)  # now current
    first.close()  # freeing the older context must not break the newer one
    assert np.array_equal(second.render(pose).rgb, expected)
    third = Renderer(apartment, 64, 80)
    second.close()
    assert np.array_equal(third.render(pose).rgb, expected)
    third.close()


def test_recognising_after_rendering_does_not_crash():
    """torchvision's extension loaded after an EGL context segfaults (exit -11 without the
    Renderer's guard on Mesa); a fresh interpreter renders first, then runs RoIAlign."""
    code = ("from evar.world.scene.apartment import build_apartment\n"
            "from evar.world.sim.render import Renderer\n"
            "Renderer(build_apartment(0, 'test'), 32, 40)\n"
            "import torch, torchvision\n"
            "print(torchvision.ops.roi_align(torch.rand(1, 3, 8, 8),\n"
            "      torch.tensor([[0, 0, 0, 4, 4.0]]), 2).shape)\n")
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                            timeout=120, check=False)
    assert result.returncode == 0, result.stderr[-500:]
    assert "torch.Size([1, 3, 2, 2])" in result.stdout
