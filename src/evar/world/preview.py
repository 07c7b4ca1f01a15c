"""``evar world preview``: contact sheet of every category, apartment map, sampled views."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
from PIL import Image, ImageDraw
from tqdm import tqdm

from evar.fileio import atomic_write_bytes
from evar.task import CATEGORIES, OPEN_SET_CATEGORIES
from evar.world.scene.apartment import Apartment, build_apartment
from evar.world.scene.studio import build_studio
from evar.world.sim.kinematics import AgentPose
from evar.world.sim.render import Renderer


def _png_bytes(image: Image.Image) -> bytes:
    import io

    buffer = io.BytesIO()
    image.save(buffer, format="PNG", optimize=True)
    return buffer.getvalue()


def save_png(path: Path, image: np.ndarray | Image.Image) -> Path:
    """Write an image atomically as PNG."""
    pil = image if isinstance(image, Image.Image) else Image.fromarray(image)
    return atomic_write_bytes(path, _png_bytes(pil))


def studio_views(category: str, *, variants: int = 4, views: int = 2, height: int = 128,
                 width: int = 160, seed: int = 0) -> list[np.ndarray]:
    """Renders of ``variants`` draws of a category, each from ``views`` angles."""
    studio = build_studio(category, variants, seed=seed)
    renderer = Renderer(studio, height, width, cull=False)
    images = []
    try:
        for placed in studio.objects:
            cx, cy, cz = placed.center
            size = float(np.max(placed.half_extents))
            distance = max(0.9, 1.5 * size / math.tan(math.radians(renderer.vfov_deg) / 2))
            eye_height = renderer.agent.camera_height
            for v in range(views):
                angle = math.radians(90 + (-30 if v == 0 else 30) if views > 1 else 90)
                x = cx + distance * math.cos(angle)
                y = cy + distance * math.sin(angle)
                yaw = math.atan2(cy - y, cx - x)
                tilt = math.atan2(cz - eye_height, distance)
                images.append(renderer.render(AgentPose(x, y, yaw, tilt)).rgb)
    finally:
        renderer.close()
    return images


def contact_sheet(*, variants: int = 4, views: int = 2, height: int = 128, width: int = 160,
                  seed: int = 0, progress: bool = True) -> Image.Image:
    """One row per category: ``variants x views`` thumbnails, the name on the left."""
    label_w = 130
    sheet = Image.new("RGB", (label_w + variants * views * width, len(CATEGORIES) * height),
                      (255, 255, 255))
    draw = ImageDraw.Draw(sheet)
    for row, category in enumerate(tqdm(CATEGORIES, desc="contact sheet", disable=not progress)):
        for col, image in enumerate(studio_views(category, variants=variants, views=views,
                                                 height=height, width=width, seed=seed)):
            sheet.paste(Image.fromarray(image), (label_w + col * width, row * height))
        draw.text((6, row * height + height // 2 - 6), category, fill=(0, 0, 0))
    return sheet


def apartment_map(apartment: Apartment) -> Image.Image:
    """Top-down map: occupancy grid, rooms by kind, every object labelled."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    plan, grid = apartment.plan, apartment.grid
    fig, ax = plt.subplots(figsize=(10, 10 * plan.depth / plan.width + 0.8), dpi=110)
    image = np.ones((*grid.shape, 3))
    image[grid.furniture] = (0.75, 0.75, 0.75)
    image[~grid.navigable(0.18) & ~grid.blocked] = (0.93, 0.9, 0.85)
    image[grid.walls] = (0.1, 0.1, 0.1)
    extent = (0, grid.shape[1] * grid.resolution, 0, grid.shape[0] * grid.resolution)
    ax.imshow(image, origin="lower", extent=extent, interpolation="nearest")
    colors = plt.get_cmap("tab10")
    for room in plan.rooms:
        ax.add_patch(plt.Rectangle((room.x0, room.y0), room.x1 - room.x0, room.y1 - room.y0,
                                   fill=True, alpha=0.12, color=colors(room.index % 10)))
        ax.text(*room.center, f"{room.kind}\n{room.area:.0f} m²", ha="center", va="center",
                fontsize=9, weight="bold", alpha=0.7)
    palette = plt.get_cmap("tab20")
    for placed in apartment.objects:
        x, y = placed.pose.x, placed.pose.y
        if placed.category is None:
            ax.plot(x, y, ".", color="0.5", markersize=3)
            continue
        k = (CATEGORIES + OPEN_SET_CATEGORIES).index(placed.category)
        ax.plot(x, y, "o", color=palette(k % 20), markersize=4)
        ax.text(x, y + 0.08, placed.category, fontsize=6, ha="center")
    ax.set_title(f"{apartment.apartment_id}: {len(plan.rooms)} rooms, {plan.area:.0f} m², "
                 f"{len(apartment.targets)} objects of the 27 categories, "
                 f"{len(apartment.objects) - len(apartment.targets)} clutter")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    fig.tight_layout()
    import io

    buffer = io.BytesIO()
    fig.savefig(buffer, format="png")
    plt.close(fig)
    buffer.seek(0)
    return Image.open(buffer).convert("RGB")


def outline(mask: np.ndarray) -> np.ndarray:
    """Boundary pixels of a binary mask (the mask minus its 4-neighbour erosion)."""
    m = mask.astype(bool)
    inner = m.copy()
    inner[1:] &= m[:-1]
    inner[:-1] &= m[1:]
    inner[:, 1:] &= m[:, :-1]
    inner[:, :-1] &= m[:, 1:]
    return m & ~inner


def sampled_views(apartment: Apartment, *, count: int = 6, height: int = 256, width: int = 320,
                  seed: int = 0, min_pixels: int = 200) -> list[tuple[np.ndarray, str]]:
    """Views from random navigable poses, a visible object's mask outlined in red."""
    rng = np.random.default_rng(seed)
    renderer = Renderer(apartment, height, width)
    free = np.argwhere(apartment.grid.navigable(0.18))
    views: list[tuple[np.ndarray, str]] = []
    try:
        for _ in range(count * 40):
            if len(views) == count:
                break
            row, col = free[rng.integers(len(free))]
            pose = AgentPose((col + 0.5) * apartment.grid.resolution,
                             (row + 0.5) * apartment.grid.resolution,
                             float(rng.uniform(-math.pi, math.pi)))
            renderer.set_target(None)
            segmentation = renderer.render_segmentation(pose)
            ids, counts = np.unique(segmentation[segmentation >= 0], return_counts=True)
            candidates = [int(i) for i, n in zip(ids, counts, strict=True)
                          if n >= min_pixels and apartment.objects[int(i)].category]
            if not candidates:
                continue
            target = candidates[int(rng.integers(len(candidates)))]
            renderer.set_target(target)
            frame = renderer.render(pose, target_mask=True)
            assert frame.target_mask is not None
            image = frame.rgb.copy()
            image[outline(frame.target_mask)] = (255, 0, 0)
            views.append((image, str(apartment.objects[target].category)))
    finally:
        renderer.close()
    return views


def write_preview(out: Path, *, seed: int = 0, split: str = "train", variants: int = 4,
                  progress: bool = True) -> list[Path]:
    """Write ``categories.png``, ``apartment_map.png`` and ``views.png`` under ``out``."""
    out = Path(out)
    written = [save_png(out / "categories.png", contact_sheet(variants=variants,
                                                             progress=progress))]
    apartment = build_apartment(seed, split)
    written.append(save_png(out / "apartment_map.png", apartment_map(apartment)))
    views = sampled_views(apartment, seed=seed)
    if views:
        h, w = views[0][0].shape[:2]
        cols = 3
        rows = math.ceil(len(views) / cols)
        sheet = Image.new("RGB", (cols * w, rows * h), (255, 255, 255))
        draw = ImageDraw.Draw(sheet)
        for k, (image, label) in enumerate(views):
            x, y = (k % cols) * w, (k // cols) * h
            sheet.paste(Image.fromarray(image), (x, y))
            draw.rectangle((x, y, x + 8 + 7 * len(label), y + 16), fill=(0, 0, 0))
            draw.text((x + 4, y + 2), label, fill=(255, 255, 255))
        written.append(save_png(out / "views.png", sheet))
    return written
