"""Procedural textures made with numpy at build time (no downloaded assets).

Every function takes a ``numpy.random.Generator`` and returns an ``[N, N, 3]`` uint8 image.
"""

from __future__ import annotations

import numpy as np

Color = tuple[float, float, float]


def value_noise(rng: np.random.Generator, size: int, cells: int, octaves: int = 3) -> np.ndarray:
    """Smooth noise in [0, 1], shape [size, size]: bilinear value noise summed over octaves."""
    total = np.zeros((size, size))
    weight_sum = 0.0
    for octave in range(octaves):
        n = cells * 2**octave
        grid = rng.random((n + 1, n + 1))
        coords = np.linspace(0, n, size, endpoint=False)
        i = coords.astype(int)
        f = coords - i
        f = f * f * (3 - 2 * f)  # smoothstep
        top = grid[i][:, i] * (1 - f) + grid[i][:, i + 1] * f
        bottom = grid[i + 1][:, i] * (1 - f) + grid[i + 1][:, i + 1] * f
        layer = top * (1 - f[:, None]) + bottom * f[:, None]
        weight = 0.5**octave
        total += weight * layer
        weight_sum += weight
    return total / weight_sum


def _to_image(rgb: np.ndarray) -> np.ndarray:
    return np.clip(rgb * 255.0, 0, 255).astype(np.uint8)


def _shade(color: Color, level: np.ndarray) -> np.ndarray:
    return np.asarray(color)[None, None, :] * level[:, :, None]


def wood(rng: np.random.Generator, color: Color, size: int = 128) -> np.ndarray:
    """Wood grain: warped sine rings along one axis plus fine streaks."""
    warp = value_noise(rng, size, 3)
    x = np.linspace(0, 1, size)[None, :].repeat(size, 0)
    rings = 0.5 + 0.5 * np.sin((x * rng.uniform(14, 26) + warp * 5.0) * np.pi)
    streaks = value_noise(rng, size, 24, octaves=1)
    level = 0.72 + 0.22 * rings**3 + 0.12 * (streaks - 0.5)
    return _to_image(_shade(color, level))


def fabric(rng: np.random.Generator, color: Color, size: int = 64) -> np.ndarray:
    """Woven fabric: a two-thread weave with soft noise."""
    y, x = np.mgrid[0:size, 0:size]
    weave = ((x // 2 + y // 2) % 2).astype(float)
    level = 0.85 + 0.08 * weave + 0.12 * (value_noise(rng, size, 4) - 0.5)
    return _to_image(_shade(color, level))


def tiles(rng: np.random.Generator, color_a: Color, color_b: Color, size: int = 128,
          count: int = 4, checker: bool = True) -> np.ndarray:
    """Square tiles with grout lines; ``checker`` alternates the two colours."""
    y, x = np.mgrid[0:size, 0:size]
    cell = size // count
    parity = ((x // cell + y // cell) % 2).astype(bool) if checker else np.zeros_like(x, bool)
    base = np.where(parity[:, :, None], np.asarray(color_b), np.asarray(color_a))
    grout = ((x % cell) < 2) | ((y % cell) < 2)
    level = 0.95 + 0.08 * (value_noise(rng, size, 8, octaves=1) - 0.5)
    rgb = base * level[:, :, None]
    rgb[grout] = 0.55 * np.asarray(color_a) + 0.2
    return _to_image(rgb)


def plaster(rng: np.random.Generator, color: Color, size: int = 64) -> np.ndarray:
    """Painted plaster: the colour with faint low-frequency mottling."""
    level = 0.93 + 0.1 * (value_noise(rng, size, 3) - 0.5)
    return _to_image(_shade(color, level))


def metal(rng: np.random.Generator, color: Color, size: int = 64) -> np.ndarray:
    """Brushed metal: horizontal streaks."""
    streak = rng.random((size, 1)).repeat(size, 1)
    level = 0.85 + 0.12 * streak + 0.05 * (value_noise(rng, size, 6) - 0.5)
    return _to_image(_shade(color, level))


def screen(rng: np.random.Generator, size: int = 64) -> np.ndarray:
    """A switched-off screen: near black with a diagonal sheen."""
    y, x = np.mgrid[0:size, 0:size] / size
    sheen = np.clip(1 - np.abs(x + y - rng.uniform(0.6, 1.4)) * 4, 0, 1)
    level = 0.06 + 0.1 * sheen
    return _to_image(np.stack([level, level * 1.05, level * 1.15], -1))


def mirror(rng: np.random.Generator, wall: Color, floor: Color, size: int = 64) -> np.ndarray:
    """A mirror: a dimmed, blurred room behind the glass (wall, floor, a door or window, a
    lamp) under a pale sheen, so that no two mirrors show the same picture."""
    y, x = np.mgrid[0:size, 0:size] / size
    horizon = rng.uniform(0.6, 0.8)
    rgb = np.where((y > horizon)[:, :, None], np.asarray(floor), np.asarray(wall)) * 0.8
    for _ in range(int(rng.integers(1, 4))):  # a door, window or piece of furniture
        x0, w = rng.uniform(-0.1, 0.9), rng.uniform(0.1, 0.35)
        y0 = rng.uniform(0.1, horizon - 0.2)
        box = (x > x0) & (x < x0 + w) & (y > y0) & (y < rng.uniform(horizon - 0.1, 1.0))
        rgb[box] = (0.3 + 0.35 * rng.uniform(0, 1, 3)) * rng.uniform(0.6, 1.0)
    sheen = 0.5 + 0.5 * np.sin((x * 1.5 + y) * np.pi * rng.uniform(1.5, 3.5))
    rgb = 0.7 * rgb + 0.3 * (0.75 + 0.2 * sheen)[:, :, None] * np.array([0.92, 0.97, 1.0])
    return _to_image(rgb * (0.95 + 0.1 * value_noise(rng, size, 6))[:, :, None])


SKY_KINDS: tuple[str, ...] = ("clear", "overcast", "dusk", "trees", "buildings")


def sky(rng: np.random.Generator, kind: str, size: int = 64) -> np.ndarray:
    """What a window shows: one of :data:`SKY_KINDS` (sky over lawn, grey cloud, a dusk
    gradient, a wall of trees, or the facades of the houses opposite)."""
    y, x = np.mgrid[0:size, 0:size] / size
    clouds = value_noise(rng, size, 3)
    top, bottom = {"clear": ((0.45, 0.65, 0.95), (0.75, 0.85, 0.95)),
                   "overcast": ((0.7, 0.72, 0.75), (0.85, 0.86, 0.87)),
                   "dusk": ((0.3, 0.3, 0.55), (0.95, 0.65, 0.4)),
                   "trees": ((0.55, 0.7, 0.9), (0.8, 0.85, 0.9)),
                   "buildings": ((0.6, 0.7, 0.85), (0.8, 0.82, 0.85))}[kind]
    rgb = np.asarray(top) * (1 - y[:, :, None]) + np.asarray(bottom) * y[:, :, None]
    rgb = rgb + 0.3 * np.clip(clouds - 0.5, 0, 1)[:, :, None]
    ground = y > rng.uniform(0.65, 0.9)
    rgb[ground] = np.array([0.35, 0.5, 0.3]) * (0.8 + 0.3 * clouds[ground, None])
    if kind == "trees":
        crowns = value_noise(rng, size, 6) + 0.6 * y
        green = np.array([0.2, 0.38, 0.18]) * (0.6 + 0.6 * value_noise(rng, size, 12))[:, :, None]
        rgb = np.where((crowns > 0.85)[:, :, None], green, rgb)
    elif kind == "buildings":
        for _ in range(int(rng.integers(2, 5))):
            x0, w, top_y = rng.uniform(-0.2, 0.9), rng.uniform(0.2, 0.6), rng.uniform(0.05, 0.5)
            facade = (x > x0) & (x < x0 + w) & (y > top_y)
            windows = ((x * 12 % 1) < 0.45) & ((y * 10 % 1) < 0.5)
            color = rng.uniform(0.45, 0.85) * np.array(rng.uniform(0.85, 1.0, 3))
            rgb[facade] = color
            rgb[facade & windows] = color * 0.45
    return _to_image(rgb)


ART_KINDS: tuple[str, ...] = ("blocks", "landscape", "portrait", "sketch", "photo")


def artwork(rng: np.random.Generator, kind: str, size: int = 64) -> np.ndarray:
    """A picture of one of :data:`ART_KINDS`: abstract blocks, a painted landscape, a dark
    portrait, a line sketch on paper, or a washed-out photograph; mostly muted colours."""
    muted = rng.random() < 0.7

    def paint() -> np.ndarray:
        c = rng.uniform(0, 1, 3)
        return 0.45 + 0.35 * (c - 0.5) if muted else c
    y, x = np.mgrid[0:size, 0:size] / size
    if kind == "landscape":
        bands = np.sort(rng.uniform(0.3, 0.9, 3))
        rgb = np.empty((size, size, 3))
        rgb[:] = paint()
        for b in bands:
            hills = b + 0.08 * np.sin(x * np.pi * rng.uniform(1, 4) + rng.uniform(0, 6))
            rgb[y > hills] = paint()
    elif kind == "portrait":
        rgb = np.ones((size, size, 3)) * paint() * 0.45
        head = ((x - 0.5) / 0.17) ** 2 + ((y - 0.38) / 0.22) ** 2 < 1
        body = (np.abs(x - 0.5) < 0.3 - 0.2 * (1 - y)) & (y > 0.62)
        rgb[head] = np.array([0.8, 0.65, 0.55]) * rng.uniform(0.5, 1.0)
        rgb[body] = paint() * 0.7
    elif kind == "sketch":
        rgb = np.ones((size, size, 3)) * np.array([0.93, 0.91, 0.86])
        for _ in range(int(rng.integers(4, 10))):
            a, b, c = rng.uniform(-1, 1, 3)
            rgb[np.abs(a * x + b * y + c * 0.5) < 0.012] = 0.25
    elif kind == "photo":
        rgb = np.stack([value_noise(rng, size, 3) for _ in range(3)], -1)
        rgb = 0.35 + 0.5 * (0.6 * rgb + 0.4 * rgb.mean(-1, keepdims=True))
    else:
        rgb = np.ones((size, size, 3)) * paint()
        for _ in range(rng.integers(2, 7)):
            if rng.random() < 0.6:
                x0, y0, w, h = rng.uniform(0, 1, 4) * np.array([1, 1, 0.5, 0.5])
                rgb[(x > x0) & (x < x0 + w) & (y > y0) & (y < y0 + h)] = paint()
            else:
                cx, cy, r = rng.uniform(0, 1), rng.uniform(0, 1), rng.uniform(0.05, 0.3)
                rgb[(x - cx) ** 2 + (y - cy) ** 2 < r * r] = paint()
    return _to_image(rgb * (0.9 + 0.1 * value_noise(rng, size, 8, octaves=1))[:, :, None])


def slats(rng: np.random.Generator, color: Color, size: int = 64) -> np.ndarray:
    """A venetian blind: horizontal slats with shaded gaps."""
    y = np.linspace(0, 1, size)[:, None].repeat(size, 1)
    phase = (y * rng.integers(10, 18)) % 1
    level = 0.75 + 0.25 * np.sin(phase * np.pi) - 0.35 * (phase > 0.85)
    return _to_image(_shade(color, level))


def terry(rng: np.random.Generator, color: Color, size: int = 64) -> np.ndarray:
    """Towelling: soft speckled loops with a woven band near both ends."""
    y = np.linspace(0, 1, size)[:, None].repeat(size, 1)
    band = (np.abs(y - 0.12) < 0.04) | (np.abs(y - 0.88) < 0.04)
    level = 0.88 + 0.14 * (rng.random((size, size)) - 0.5) - 0.18 * band
    return _to_image(_shade(color, level))


def stripes(rng: np.random.Generator, color: Color, size: int = 64) -> np.ndarray:
    """Striped or checked upholstery and bedding: the colour with pale bands."""
    y, x = np.mgrid[0:size, 0:size] / size
    count = rng.integers(3, 9)
    level = 0.8 + 0.25 * ((x * count) % 1 < 0.3)
    if rng.random() < 0.5:
        level = level + 0.15 * ((y * count) % 1 < 0.3)
    level = np.clip(level, 0, 1.2) * (0.95 + 0.1 * value_noise(rng, size, 4))
    return _to_image(_shade(color, level))


def flames(rng: np.random.Generator, size: int = 64) -> np.ndarray:
    """A fire behind glass: orange and yellow tongues over dark embers and logs."""
    y, x = np.mgrid[0:size, 0:size] / size
    tongues = value_noise(rng, size, 5) * (y ** 0.8) + 0.25 * np.sin(x * np.pi * rng.uniform(4, 8))
    heat = np.clip((tongues - 0.25) * 2.5, 0, 1)
    rgb = np.stack([0.1 + 0.9 * heat, 0.04 + 0.7 * heat**2, 0.02 + 0.2 * heat**4], -1)
    rgb[y > 0.85] = np.array([0.25, 0.12, 0.06])
    return _to_image(rgb)


def leaf(rng: np.random.Generator, color: Color, size: int = 32) -> np.ndarray:
    """Foliage: green with darker vein noise."""
    level = 0.75 + 0.35 * value_noise(rng, size, 6)
    return _to_image(_shade(color, level))


def carpet(rng: np.random.Generator, color: Color, size: int = 64) -> np.ndarray:
    """Carpet or rubber mat: fine speckle."""
    level = 0.85 + 0.2 * (rng.random((size, size)) - 0.5) + 0.1 * value_noise(rng, size, 4)
    return _to_image(_shade(color, level))


def marble(rng: np.random.Generator, color: Color, size: int = 128) -> np.ndarray:
    """Stone or marble: veins from warped sines."""
    warp = value_noise(rng, size, 4, octaves=4)
    y, x = np.mgrid[0:size, 0:size] / size
    veins = np.abs(np.sin((x + y + warp * 3) * np.pi * 3)) ** 0.3
    level = 0.7 + 0.3 * veins
    return _to_image(_shade(color, level))
