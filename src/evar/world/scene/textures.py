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


def mirror(rng: np.random.Generator, size: int = 64) -> np.ndarray:
    """A mirror: pale blue-grey with soft diagonal reflections."""
    y, x = np.mgrid[0:size, 0:size] / size
    bands = 0.5 + 0.5 * np.sin((x * 1.5 + y) * np.pi * rng.uniform(2, 4))
    level = 0.68 + 0.22 * bands + 0.06 * value_noise(rng, size, 2)
    return _to_image(np.stack([level * 0.92, level * 0.97, level], -1))


def sky(rng: np.random.Generator, size: int = 64) -> np.ndarray:
    """What a window shows: a sky gradient over a green band, with clouds."""
    y = np.linspace(0, 1, size)[:, None].repeat(size, 1)
    clouds = value_noise(rng, size, 3)
    blue = np.stack([0.45 + 0.3 * y, 0.65 + 0.2 * y, 0.95 - 0.05 * y], -1)
    rgb = blue + 0.35 * np.clip(clouds - 0.5, 0, 1)[:, :, None]
    ground = y > rng.uniform(0.7, 0.85)
    rgb[ground] = np.array([0.35, 0.5, 0.3]) * (0.8 + 0.3 * clouds[ground, None])
    return _to_image(rgb)


def artwork(rng: np.random.Generator, size: int = 64) -> np.ndarray:
    """An abstract painting: coloured rectangles and discs over a wash."""
    rgb = np.ones((size, size, 3)) * rng.uniform(0.2, 0.9, 3)
    y, x = np.mgrid[0:size, 0:size]
    for _ in range(rng.integers(3, 8)):
        color = rng.uniform(0, 1, 3)
        if rng.random() < 0.5:
            x0, y0 = rng.integers(0, size, 2)
            w, h = rng.integers(size // 8, size // 2, 2)
            rgb[y0:y0 + h, x0:x0 + w] = color
        else:
            cx, cy, r = rng.integers(0, size), rng.integers(0, size), rng.integers(4, size // 3)
            rgb[(x - cx) ** 2 + (y - cy) ** 2 < r * r] = color
    return _to_image(rgb * (0.9 + 0.1 * value_noise(rng, size, 8, octaves=1))[:, :, None])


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
