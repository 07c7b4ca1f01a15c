"""Builders for plants, gym equipment and the unlabelled clutter that occludes and distracts."""

from __future__ import annotations

from collections.abc import Callable

from evar.world.scene.objects.parts import AISLE, Parts, Shape, Surface, quat_axis_angle


def build_plant(p: Parts) -> Shape:
    """Potted plant: a bush of leaf clusters, tall spiky leaves, a small tree with a trunk, or
    a little pot set on a table, shelf or counter."""
    variant = p.choice(("bush", "spiky", "tree", "small"))
    if variant == "small":
        return _small_plant(p)
    pot_r, pot_h = p.uniform(0.1, 0.2), p.uniform(0.18, 0.35)
    pot = p.mat("ceramic") if p.rng.random() < 0.5 else p.mat("stone")
    if p.rng.random() < 0.5:
        p.cylinder((0, 0, pot_h / 2), pot_r, pot_h / 2, pot)
    else:
        p.box((0, 0, pot_h / 2), (pot_r, pot_r, pot_h / 2), pot)
    p.cylinder((0, 0, pot_h), pot_r * 0.9, 0.01, p.mat("soil"))
    leaf = p.mat("leaf")
    if variant == "bush":
        for _ in range(int(p.rng.integers(4, 9))):
            r = p.uniform(0.08, 0.18)
            p.sphere((p.uniform(-pot_r, pot_r), p.uniform(-pot_r, pot_r),
                      pot_h + p.uniform(0.08, 0.35)), r, leaf)
        return Shape((pot_r + 0.15, pot_r + 0.15), pot_h + 0.5, variant=variant)
    if variant == "spiky":
        height = p.uniform(0.4, 0.9)
        for k in range(int(p.rng.integers(6, 12))):
            angle = 360 * k / 9 + p.uniform(-15, 15)
            tilt = p.uniform(10, 35)
            quat = quat_axis_angle("z", angle)
            p.ellipsoid((0, 0, pot_h + height / 2), (0.03, 0.012, height / 2), leaf,
                        quat=_compose(quat, quat_axis_angle("x", tilt)))
        return Shape((pot_r + 0.1, pot_r + 0.1), pot_h + height, variant=variant)
    trunk_h = p.uniform(0.6, 1.2)
    p.cylinder((0, 0, pot_h + trunk_h / 2), 0.025, trunk_h / 2, p.mat("wood"))
    crown = p.uniform(0.25, 0.4)
    for _ in range(5):
        p.sphere((p.uniform(-0.15, 0.15), p.uniform(-0.15, 0.15),
                  pot_h + trunk_h + p.uniform(-0.05, 0.2)), crown * p.uniform(0.6, 1.0), leaf)
    return Shape((crown + 0.1, crown + 0.1), pot_h + trunk_h + crown + 0.2, variant=variant)


def _small_plant(p: Parts) -> Shape:
    r, h = p.uniform(0.05, 0.09), p.uniform(0.08, 0.14)
    p.cylinder((0, 0, h / 2), r, h / 2, p.mat(p.choice(("ceramic", "stone", "paint"))))
    leaf = p.mat("leaf")
    for _ in range(int(p.rng.integers(2, 5))):
        p.sphere((p.uniform(-r, r), p.uniform(-r, r), h + p.uniform(0.03, 0.12)),
                 p.uniform(0.04, 0.08), leaf)
    return Shape((r + 0.06, r + 0.06), h + 0.2, variant="small", mount="surface")


def _compose(a: list[float], b: list[float]) -> list[float]:
    """Quaternion product ``a * b`` (both ``[w, x, y, z]``)."""
    aw, ax, ay, az = a
    bw, bx, by, bz = b
    return [aw * bw - ax * bx - ay * by - az * bz, aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx, aw * bz + ax * by - ay * bx + az * bw]


def build_gym_equipment(p: Parts) -> Shape:
    """Gym equipment: a treadmill, an exercise bike, or a weight bench with a barbell."""
    variant = p.choice(("treadmill", "bike", "bench"))
    dark, metal, rubber = p.mat("dark_metal"), p.mat("metal"), p.mat("rubber")
    if variant == "treadmill":
        hx, hy = p.uniform(0.35, 0.42), p.uniform(0.8, 0.95)
        p.box((0, 0, 0.1), (hx, hy, 0.1), dark)
        p.box((0, 0.02, 0.205), (hx - 0.06, hy - 0.1, 0.006), rubber)
        for x in (-hx + 0.03, hx - 0.03):
            p.capsule((x, -hy + 0.15, 0.75), 0.025, 0.6, metal, quat=quat_axis_angle("x", 15))
        p.box((0, -hy + 0.05, 1.3), (hx, 0.08, 0.12), dark)
        return Shape((hx, hy), 1.42, variant=variant)
    if variant == "bike":
        hy = p.uniform(0.45, 0.55)
        p.box((0, 0, 0.03), (0.25, hy, 0.03), dark)
        p.capsule((0, 0.05, 0.45), 0.04, 0.4, metal, quat=quat_axis_angle("x", -25))
        p.cylinder((0, -0.3, 0.35), 0.22, 0.03, dark, axis="x")
        p.box((0, 0.3, 0.95), (0.12, 0.06, 0.03), p.mat("leather"))
        p.capsule((0, -0.35, 0.9), 0.03, 0.25, metal)
        p.cylinder((0, -0.35, 1.15), 0.02, 0.25, rubber, axis="x")
        return Shape((0.3, hy + 0.05), 1.2, variant=variant)
    length, bar_z = p.uniform(0.5, 0.65), p.uniform(0.95, 1.15)
    plate = p.uniform(0.15, 0.22)
    p.box((0, 0, 0.45), (0.15, length, 0.05), p.mat("leather"))
    p.legs(0.15, length - 0.05, 0.4, metal, round_legs=False, radius=0.025)
    y = -length + 0.15
    for x in (-0.4, 0.4):
        p.box((x, y, bar_z / 2), (0.02, 0.02, bar_z / 2), metal)
    p.cylinder((0, y, bar_z), 0.015, 0.85, metal, axis="x")
    for x in (-0.7, 0.7):
        p.cylinder((x, y, bar_z), plate, 0.03, rubber, axis="x")
    return Shape((0.9, length + 0.05), bar_z + plate, variant=variant)


def _low_shelf(p: Parts) -> Shape:
    """An open shelf unit at mid height, filled with books and boxes: against a wall, or
    standing free as a room partition."""
    hx, hy, h = p.uniform(0.4, 0.75), p.uniform(0.16, 0.2), p.uniform(0.75, 1.15)
    wood = p.finish()
    for x in (-hx, hx):
        p.box((x, 0, h / 2), (0.015, hy, h / 2), wood)
    for z in (0.02, h / 2, h - 0.015):
        p.box((0, 0, z), (hx, hy, 0.015), wood)
    for z in (0.035, h / 2 + 0.015):
        fill = p.uniform(0.3, 0.9) * hx
        p.box((-hx + 0.02 + fill, 0, z + 0.12), (fill, hy * 0.8, 0.12), p.mat("plastic"))
    if p.rng.random() < 0.5:
        return Shape((hx + 0.015, hy), h, [Surface(-hx, -hy, hx, hy, h)], mount="floor_wall")
    return Shape((hx + 0.015, hy), h, [Surface(-hx, -hy, hx, hy, h)], clearance=AISLE)


def _divider(p: Parts) -> Shape:
    """A folding room divider: three tall panels at alternating angles."""
    w, h = p.uniform(0.35, 0.5), p.uniform(1.5, 1.8)
    material = p.mat("fabric") if p.rng.random() < 0.5 else p.finish()
    for k, angle in enumerate((20, -20, 20)):
        p.box(((k - 1) * 1.85 * w, 0.1 * (k % 2) - 0.05, h / 2 + 0.03), (w, 0.015, h / 2),
              material, quat=quat_axis_angle("z", angle))
    return Shape((2.9 * w, 0.25), h + 0.03, clearance=AISLE)


def _bowl(p: Parts) -> Shape:
    r = p.uniform(0.08, 0.16)
    p.ellipsoid((0, 0, r * 0.35), (r, r, r * 0.35), p.mat(p.choice(("ceramic", "wood", "glass"))))
    if p.rng.random() < 0.5:  # fruit
        for k in range(3):
            p.sphere((r * 0.4 * (k - 1), 0.0, r * 0.6), 0.035, p.mat("plastic"))
    return Shape((r, r), r * 0.7 + 0.035, mount="surface")


def _bottles(p: Parts) -> Shape:
    for k in range(int(p.rng.integers(2, 5))):
        h, r = p.uniform(0.2, 0.32), p.uniform(0.03, 0.045)
        p.cylinder((-0.1 + 0.07 * k, 0, h / 2), r, h / 2, p.mat(p.choice(("glass", "plastic"))))
    return Shape((0.22, 0.05), 0.32, mount="surface")


def _laptop(p: Parts) -> Shape:
    w, d = p.uniform(0.15, 0.19), p.uniform(0.11, 0.13)
    shell, lid = p.mat(p.choice(("metal", "dark_metal"))), quat_axis_angle("x", -15)
    p.box((0, 0, 0.01), (w, d, 0.01), shell)
    p.box((0, -d - 0.02, 0.02 + d * 0.95), (w, 0.006, d), shell, quat=lid)
    p.box((0, -d - 0.012, 0.02 + d * 0.95), (w - 0.01, 0.002, d - 0.01), p.mat("screen"),
          quat=lid)
    return Shape((w, d + 0.05), 0.25, mount="surface")


def _box(p: Parts) -> Shape:
    s = p.uniform(0.15, 0.35)
    material = p.mat("wood") if p.rng.random() < 0.5 else p.mat("carpet")
    p.box((0, 0, s), (s * p.uniform(0.8, 1.4), s, s), material)
    return Shape((s * 1.4, s), 2 * s, mount="floor")


def _vase(p: Parts) -> Shape:
    r, h = p.uniform(0.05, 0.12), p.uniform(0.2, 0.5)
    p.ellipsoid((0, 0, h / 2), (r, r, h / 2), p.mat("ceramic") if p.rng.random() < 0.5
                else p.mat("glass"))
    return Shape((r, r), h, mount="surface" if h < 0.35 else "floor")


def _floor_lamp(p: Parts) -> Shape:
    h = p.uniform(1.4, 1.8)
    p.cylinder((0, 0, 0.015), 0.15, 0.015, p.mat("stone"))
    p.cylinder((0, 0, h / 2), 0.012, h / 2, p.mat("metal"))
    p.cylinder((0, 0, h), 0.18, 0.14, p.mat("fabric"))
    return Shape((0.18, 0.18), h + 0.14, mount="floor")


def _table_lamp(p: Parts) -> Shape:
    p.cylinder((0, 0, 0.12), 0.06, 0.12, p.mat("ceramic"))
    p.cylinder((0, 0, 0.32), 0.13, 0.09, p.mat("fabric"))
    return Shape((0.13, 0.13), 0.41, mount="surface")


def _books(p: Parts) -> Shape:
    for k in range(int(p.rng.integers(2, 6))):
        p.box((0, 0, 0.02 + 0.04 * k), (p.uniform(0.1, 0.15), p.uniform(0.07, 0.1), 0.018),
              p.mat("plastic"), quat=quat_axis_angle("z", p.uniform(-20, 20)))
    return Shape((0.15, 0.12), 0.2, mount="surface")


def _bin(p: Parts) -> Shape:
    r, h = p.uniform(0.12, 0.18), p.uniform(0.3, 0.45)
    p.cylinder((0, 0, h / 2), r, h / 2, p.mat("plastic"))
    return Shape((r, r), h, mount="floor")


def _rug(p: Parts) -> Shape:
    hx, hy = p.uniform(0.6, 1.2), p.uniform(0.4, 0.8)
    p.box((0, 0, 0.005), (hx, hy, 0.005), p.mat("carpet"))
    return Shape((hx, hy), 0.01, mount="rug")


_CLUTTER: dict[str, Callable[[Parts], Shape]] = {
    "box": _box, "vase": _vase, "floor_lamp": _floor_lamp, "table_lamp": _table_lamp,
    "books": _books, "bin": _bin, "rug": _rug, "bowl": _bowl, "bottles": _bottles,
    "laptop": _laptop, "low_shelf": _low_shelf, "divider": _divider,
}

CLUTTER_KINDS: tuple[str, ...] = tuple(_CLUTTER)


def build_clutter(p: Parts, kind: str) -> Shape:
    """Unlabelled distractors and occluders; ``kind`` is one of :data:`CLUTTER_KINDS`."""
    try:
        return _CLUTTER[kind](p)
    except KeyError:
        raise ValueError(f"unknown clutter kind {kind!r}; valid: {', '.join(CLUTTER_KINDS)}"
                         ) from None
