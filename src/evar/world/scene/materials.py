"""Styles (palettes) per split and the material library of one apartment.

Materials are pooled across categories so that colour does not name an object: one wood pool
(tables, chests, stools, doors, cabinets, frames), one paint pool (white and grey cabinets,
appliances, doors, window frames, chairs) and one fabric pool (curtains, towels, clothes, sofas,
cushions, beds). The test split uses a held-out style (other palettes, tile patterns and wood
tones), a style shift like the paper's HM3D-train / MP3D-test; the val-shift split three
more styles, held out from both, to choose on under a shift without looking at test.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from functools import partial

import mujoco
import numpy as np

from evar.errors import UnknownNameError
from evar.world.scene import textures
from evar.world.scene.textures import Color


@dataclass(frozen=True)
class Style:
    """The palettes an apartment draws its materials from."""

    name: str
    woods: tuple[Color, ...]
    paints: tuple[Color, ...]
    fabrics: tuple[Color, ...]
    walls: tuple[Color, ...]
    floor_tiles: tuple[tuple[Color, Color], ...]
    stones: tuple[Color, ...]
    leaves: tuple[Color, ...]
    tile_checker: bool


TRAIN_STYLE = Style(
    name="train",
    woods=((0.55, 0.35, 0.2), (0.7, 0.5, 0.3), (0.4, 0.25, 0.15), (0.8, 0.65, 0.45)),
    paints=((0.93, 0.93, 0.92), (0.78, 0.79, 0.8), (0.88, 0.85, 0.78), (0.3, 0.31, 0.33),
            (0.55, 0.6, 0.55)),
    fabrics=((0.2, 0.45, 0.3), (0.6, 0.2, 0.2), (0.3, 0.35, 0.6), (0.75, 0.7, 0.6),
             (0.5, 0.5, 0.5), (0.85, 0.6, 0.3), (0.9, 0.9, 0.88), (0.25, 0.25, 0.28)),
    walls=((0.85, 0.82, 0.75), (0.6, 0.72, 0.6), (0.55, 0.65, 0.8), (0.9, 0.88, 0.85),
           (0.8, 0.7, 0.6)),
    floor_tiles=(((0.9, 0.9, 0.88), (0.15, 0.15, 0.17)), ((0.85, 0.9, 0.95), (0.6, 0.75, 0.85))),
    stones=((0.85, 0.85, 0.82), (0.4, 0.4, 0.42)),
    leaves=((0.2, 0.5, 0.2), (0.35, 0.55, 0.25)),
    tile_checker=True,
)

TEST_STYLE = Style(
    name="test",
    woods=((0.62, 0.42, 0.32), (0.3, 0.2, 0.12), (0.9, 0.8, 0.62)),
    paints=((0.96, 0.94, 0.9), (0.68, 0.7, 0.72), (0.2, 0.22, 0.25), (0.7, 0.62, 0.55)),
    fabrics=((0.55, 0.3, 0.5), (0.2, 0.55, 0.6), (0.8, 0.75, 0.3), (0.35, 0.3, 0.25),
             (0.9, 0.85, 0.8), (0.6, 0.62, 0.65), (0.15, 0.2, 0.3)),
    walls=((0.95, 0.9, 0.8), (0.75, 0.6, 0.65), (0.65, 0.7, 0.55), (0.7, 0.78, 0.82)),
    floor_tiles=(((0.8, 0.7, 0.55), (0.5, 0.35, 0.25)), ((0.95, 0.95, 0.95), (0.7, 0.7, 0.72))),
    stones=((0.75, 0.7, 0.65), (0.25, 0.27, 0.3)),
    leaves=((0.25, 0.45, 0.15), (0.15, 0.4, 0.3)),
    tile_checker=False,
)

SHIFT_STYLES: tuple[Style, ...] = (
    Style(
        name="val-shift-a",
        woods=((0.48, 0.3, 0.22), (0.75, 0.58, 0.4), (0.22, 0.15, 0.1)),
        paints=((0.9, 0.92, 0.95), (0.6, 0.58, 0.55), (0.38, 0.42, 0.48), (0.8, 0.75, 0.62)),
        fabrics=((0.7, 0.35, 0.3), (0.3, 0.5, 0.35), (0.45, 0.4, 0.65), (0.85, 0.8, 0.7),
                 (0.4, 0.42, 0.45), (0.95, 0.75, 0.45), (0.3, 0.2, 0.25)),
        walls=((0.92, 0.86, 0.78), (0.7, 0.75, 0.68), (0.78, 0.72, 0.8), (0.86, 0.84, 0.8)),
        floor_tiles=(((0.88, 0.86, 0.8), (0.3, 0.28, 0.3)),
                     ((0.8, 0.85, 0.82), (0.45, 0.55, 0.5))),
        stones=((0.8, 0.78, 0.72), (0.33, 0.33, 0.36)),
        leaves=((0.28, 0.52, 0.22), (0.2, 0.45, 0.25)),
        tile_checker=True,
    ),
    Style(
        name="val-shift-b",
        woods=((0.66, 0.46, 0.26), (0.36, 0.24, 0.18), (0.84, 0.7, 0.52)),
        paints=((0.97, 0.97, 0.97), (0.72, 0.75, 0.7), (0.25, 0.27, 0.3), (0.62, 0.55, 0.6)),
        fabrics=((0.5, 0.25, 0.35), (0.25, 0.4, 0.55), (0.7, 0.65, 0.35), (0.6, 0.55, 0.5),
                 (0.78, 0.8, 0.82), (0.45, 0.55, 0.3), (0.2, 0.22, 0.2)),
        walls=((0.88, 0.84, 0.72), (0.68, 0.66, 0.78), (0.8, 0.68, 0.62), (0.94, 0.93, 0.9)),
        floor_tiles=(((0.92, 0.88, 0.84), (0.4, 0.3, 0.28)),
                     ((0.75, 0.8, 0.88), (0.35, 0.42, 0.55))),
        stones=((0.88, 0.84, 0.78), (0.3, 0.3, 0.33)),
        leaves=((0.22, 0.48, 0.2), (0.32, 0.5, 0.28)),
        tile_checker=True,
    ),
    Style(
        name="val-shift-c",
        woods=((0.58, 0.38, 0.24), (0.45, 0.32, 0.22), (0.78, 0.62, 0.48)),
        paints=((0.94, 0.95, 0.92), (0.65, 0.66, 0.68), (0.32, 0.3, 0.28), (0.75, 0.8, 0.78)),
        fabrics=((0.65, 0.28, 0.22), (0.22, 0.48, 0.45), (0.55, 0.48, 0.7), (0.8, 0.72, 0.55),
                 (0.48, 0.48, 0.52), (0.9, 0.68, 0.4), (0.18, 0.18, 0.25)),
        walls=((0.9, 0.88, 0.82), (0.62, 0.7, 0.62), (0.82, 0.78, 0.7), (0.72, 0.74, 0.8)),
        floor_tiles=(((0.86, 0.82, 0.76), (0.55, 0.45, 0.38)),
                     ((0.9, 0.92, 0.94), (0.62, 0.64, 0.68))),
        stones=((0.78, 0.76, 0.7), (0.28, 0.3, 0.28)),
        leaves=((0.26, 0.5, 0.18), (0.18, 0.42, 0.28)),
        tile_checker=False,
    ),
)
"""val-shift's three styles, drawn by apartment seed (``seed % 3``): their own woods, paints,
fabrics, walls, tiles, stones and leaves (none of train's, test's or each other's); the third
lays its tiles plain, as test does. One held-out style did not predict how test responds to a
change (colour augmentation on world v3 helped test and hurt the single val-shift style);
three make val-shift a sample of shifts rather than one."""

STYLES: dict[str, Style] = {"train": TRAIN_STYLE, "val": TRAIN_STYLE, "test": TEST_STYLE,
                            "test-open": TEST_STYLE}
"""The style of each split but val-shift (see :data:`SHIFT_STYLES`)."""


def _scaled(color: Color, factor: float) -> Color:
    return (color[0] * factor, color[1] * factor, color[2] * factor)


def style_of(split: str, seed: int) -> Style:
    """The style of apartment ``seed`` of ``split``: ``train`` and ``val`` share one, ``test``
    and ``test-open`` another; ``val-shift`` cycles through :data:`SHIFT_STYLES`."""
    if split == "val-shift":
        return SHIFT_STYLES[seed % len(SHIFT_STYLES)]
    try:
        return STYLES[split]
    except KeyError:
        raise UnknownNameError("split", split, [*STYLES, "val-shift"]) from None


class MaterialLibrary:
    """Adds one apartment's textures and materials to a spec and hands out their names by role.

    Roles: ``wood``, ``paint``, ``fabric``, ``towel``, ``leather``, ``metal``, ``dark_metal``,
    ``ceramic``, ``glass``, ``screen``, ``mirror``, ``sky``, ``blind``, ``art``, ``flame``,
    ``leaf``, ``soil``, ``stone``, ``carpet``, ``rubber``, ``plastic``, ``wall``,
    ``floor_wood``, ``floor_tile``, ``floor_carpet``, ``ceiling``.
    """

    def __init__(self, spec: mujoco.MjSpec, style: Style, rng: np.random.Generator) -> None:
        self._spec = spec
        self._roles: dict[str, list[str]] = {}
        s = style
        self._textured_set("wood", [partial(textures.wood, color=c) for c in s.woods], rng,
                           specular=0.25, repeat=1.5)
        self._plain("paint", list(s.paints), specular=0.35)
        self._textured_set("fabric", [partial(textures.fabric, color=c) for c in s.fabrics]
                           + [partial(textures.stripes, color=c) for c in s.fabrics[::3]],
                           rng, specular=0.05, repeat=4.0)
        self._textured_set("towel", [partial(textures.terry, color=c) for c in s.fabrics], rng,
                           specular=0.0, repeat=1.0, uniform=False)
        self._textured_set("leather", [partial(textures.plaster, color=_scaled(c, 0.6))
                                       for c in s.fabrics[:2]], rng, specular=0.4, repeat=2.0)
        self._textured_set("metal", [partial(textures.metal, color=(0.75, 0.76, 0.78))], rng,
                           specular=0.7, repeat=2.0)
        self._textured_set("dark_metal", [partial(textures.metal, color=(0.25, 0.25, 0.27))], rng,
                           specular=0.6, repeat=2.0)
        self._textured_set("stone", [partial(textures.marble, color=c) for c in s.stones],
                           rng, specular=0.4, repeat=1.0)
        self._textured_set("screen", [textures.screen], rng, specular=0.8, repeat=1.0,
                           uniform=False)
        self._textured_set("mirror", [partial(textures.mirror, wall=w, floor=f)
                                      for w, f in zip(s.walls[:3], s.woods[-3:], strict=True)],
                           rng, specular=0.9, repeat=1.0, uniform=False)
        self._textured_set("sky", [partial(textures.sky, kind=k) for k in textures.SKY_KINDS],
                           rng, specular=0.2, repeat=1.0, uniform=False, emission=0.4)
        self._textured_set("blind", [partial(textures.slats, color=c) for c in s.paints[:3]],
                           rng, specular=0.2, repeat=1.0, uniform=False)
        self._textured_set("art", [partial(textures.artwork, kind=k)
                                   for k in textures.ART_KINDS * 2], rng, specular=0.1,
                           repeat=1.0, uniform=False)
        self._textured_set("flame", [textures.flames], rng, specular=0.0, repeat=1.0,
                           uniform=False, emission=0.8)
        self._textured_set("leaf", [partial(textures.leaf, color=c) for c in s.leaves], rng,
                           specular=0.2, repeat=3.0)
        self._textured_set("carpet", [partial(textures.carpet, color=c) for c in s.fabrics],
                           rng, specular=0.0, repeat=2.0)
        self._textured_set("wall", [partial(textures.plaster, color=c) for c in s.walls], rng,
                           specular=0.05, repeat=0.5)
        self._textured_set("floor_wood", [partial(textures.wood, color=c) for c in s.woods],
                           rng, specular=0.2, repeat=0.6)
        self._textured_set(
            "floor_tile",
            [partial(textures.tiles, color_a=a, color_b=b, checker=s.tile_checker)
             for a, b in s.floor_tiles], rng, specular=0.3, repeat=0.8)
        self._textured_set("floor_carpet",
                           [partial(textures.carpet, color=_scaled(c, 0.8))
                            for c in s.fabrics[:3]], rng, specular=0.0, repeat=1.0)
        self._plain("ceramic", [(0.95, 0.95, 0.93), (0.9, 0.92, 0.95)], specular=0.5)
        self._plain("glass", [(0.58, 0.7, 0.76)], specular=0.5)
        self._plain("soil", [(0.3, 0.2, 0.12)], specular=0.0)
        self._plain("rubber", [(0.12, 0.12, 0.13)], specular=0.1)
        self._plain("plastic", [(0.9, 0.9, 0.9), (0.2, 0.2, 0.22), (0.8, 0.3, 0.2),
                                (0.25, 0.45, 0.7)], specular=0.3)
        self._plain("ceiling", [(0.93, 0.93, 0.92)], specular=0.0)

    def _textured_set(self, role: str, makers: list[Callable[..., np.ndarray]],
                      rng: np.random.Generator, *, specular: float, repeat: float,
                      uniform: bool = True, emission: float = 0.0) -> None:
        names = []
        for index, make in enumerate(makers):
            image = make(rng)
            name = f"{role}_{index}"
            tex = self._spec.add_texture(name=name, type=mujoco.mjtTexture.mjTEXTURE_2D,
                                         width=image.shape[1], height=image.shape[0], nchannel=3)
            # MuJoCo maps a texture's last row to the top of a box face (the picture textures'
            # row 0 is their top); tiling textures have no up
            tex.data = np.ascontiguousarray(image).tobytes()
            mat = self._spec.add_material(name=name)
            mat.textures[mujoco.mjtTextureRole.mjTEXROLE_RGB] = name
            mat.texuniform = uniform
            mat.texrepeat = [repeat, repeat]
            mat.specular = specular
            mat.shininess = 0.3 + 0.5 * specular
            mat.emission = emission
            names.append(name)
        self._roles[role] = names

    def _plain(self, role: str, colors: list[Color], *, specular: float) -> None:
        names = []
        for index, color in enumerate(colors):
            name = f"{role}_{index}"
            mat = self._spec.add_material(name=name)
            mat.rgba = [*color, 1.0]
            mat.specular = specular
            mat.shininess = 0.3 + 0.5 * specular
            names.append(name)
        self._roles[role] = names

    def pick(self, role: str, rng: np.random.Generator) -> str:
        """A material name of ``role``, chosen with ``rng``."""
        try:
            names = self._roles[role]
        except KeyError:
            raise UnknownNameError("material role", role, sorted(self._roles)) from None
        return names[int(rng.integers(len(names)))]

    def names(self, role: str) -> tuple[str, ...]:
        """All material names of ``role``."""
        return tuple(self._roles[role])
