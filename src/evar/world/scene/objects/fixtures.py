"""Builders for things in or on walls: door, window, picture, mirror, tv_monitor, curtain,
fireplace, towel and clothes."""

from __future__ import annotations

from evar.world.scene.objects.parts import Parts, Shape, quat_axis_angle


def _frame(p: Parts, cx: float, cz: float, hw: float, hh: float, depth: float, bar: float,
           material: str) -> None:
    """A rectangular frame in the x-z plane, ``depth`` out from the wall."""
    y = depth / 2
    p.box((cx, y, cz + hh - bar), (hw, depth / 2, bar), material)
    p.box((cx, y, cz - hh + bar), (hw, depth / 2, bar), material)
    p.box((cx - hw + bar, y, cz), (bar, depth / 2, hh), material)
    p.box((cx + hw - bar, y, cz), (bar, depth / 2, hh), material)


def build_door(p: Parts) -> Shape:
    """Door leaf: plain slab, four raised panels, or a glazed upper half; lever or knob."""
    variant = p.choice(("slab", "panelled", "glazed"))
    material = p.mat("wood") if p.rng.random() < 0.7 else p.mat("ceramic")
    w, h, t = p.uniform(0.8, 0.95), 2.05, 0.04
    p.box((0, 0, h / 2), (w / 2, t / 2, h / 2), material)
    if variant == "panelled":
        for x in (-w / 4 + 0.02, w / 4 - 0.02):
            for z, hz in ((0.55, 0.35), (1.45, 0.45)):
                for side in (-1, 1):
                    p.box((x, side * (t / 2 + 0.006), z), (w / 4 - 0.08, 0.006, hz), material)
    elif variant == "glazed":
        p.box((0, 0, 1.45), (w / 2 - 0.1, t / 2 + 0.004, 0.4), p.mat("glass"))
    knob = p.rng.random() < 0.5
    metal = p.mat("metal")
    for side in (-1, 1):
        if knob:
            p.sphere((w / 2 - 0.08, side * (t / 2 + 0.03), 1.0), 0.03, metal)
        else:
            p.box((w / 2 - 0.13, side * (t / 2 + 0.03), 1.0), (0.06, 0.01, 0.01), metal)
    return Shape((w / 2, t / 2), h, variant=f"{variant}/{'knob' if knob else 'lever'}",
                 mount="doorway")


def build_window(p: Parts) -> Shape:
    """Window: single pane, a cross of mullions, or a tall two-leaf casement; with a sill."""
    variant = p.choice(("single", "cross", "casement"))
    frame = p.mat("ceramic") if p.rng.random() < 0.6 else p.mat("wood")
    if variant == "casement":
        w, h, bottom = p.uniform(0.8, 1.2), p.uniform(1.5, 1.9), p.uniform(0.4, 0.6)
    else:
        w, h, bottom = p.uniform(0.8, 1.8), p.uniform(1.0, 1.4), p.uniform(0.8, 1.0)
    cz = bottom + h / 2
    p.box((0, 0.006, cz), (w / 2, 0.006, h / 2), p.mat("sky"))
    _frame(p, 0, cz, w / 2, h / 2, 0.06, 0.04, frame)
    if variant == "cross":
        p.box((0, 0.03, cz), (0.02, 0.03, h / 2), frame)
        p.box((0, 0.03, cz), (w / 2, 0.03, 0.02), frame)
    elif variant == "casement":
        p.box((0, 0.03, cz), (0.025, 0.03, h / 2), frame)
    p.box((0, 0.09, bottom - 0.02), (w / 2 + 0.05, 0.09, 0.02), frame)
    return Shape((w / 2 + 0.05, 0.18), bottom + h, variant=variant, mount="outer_wall")


def build_picture(p: Parts) -> Shape:
    """Picture: a painting in a thick frame, a thin frame, or a frameless canvas."""
    variant = p.choice(("thick_frame", "thin_frame", "canvas"))
    if p.rng.random() < 0.5:
        w, h = p.uniform(0.4, 1.1), p.uniform(0.3, 0.8)
    else:
        w, h = p.uniform(0.3, 0.6), p.uniform(0.45, 0.9)
    cz = p.uniform(1.3, 1.65)
    depth = 0.04 if variant == "canvas" else 0.025
    p.box((0, depth / 2, cz), (w / 2, depth / 2, h / 2), p.mat("art"))
    if variant != "canvas":
        bar = 0.06 if variant == "thick_frame" else 0.02
        _frame(p, 0, cz, w / 2 + bar, h / 2 + bar, depth + 0.01, bar, p.mat("wood"))
    return Shape((w / 2 + 0.06, 0.04), cz + h / 2, variant=variant, mount="wall")


def build_mirror(p: Parts) -> Shape:
    """Mirror: round, tall rectangular with a frame, or a frameless bathroom mirror."""
    variant = p.choice(("round", "framed", "frameless"))
    glass = p.mat("mirror")
    if variant == "round":
        r, cz = p.uniform(0.25, 0.45), p.uniform(1.4, 1.6)
        p.cylinder((0, 0.012, cz), r, 0.01, glass, axis="y")
        p.cylinder((0, 0.008, cz), r + 0.03, 0.008, p.mat("metal"), axis="y")
        return Shape((r + 0.03, 0.03), cz + r, variant=variant, mount="wall")
    w = p.uniform(0.4, 0.7) if variant == "framed" else p.uniform(0.5, 1.0)
    h = p.uniform(0.9, 1.5) if variant == "framed" else p.uniform(0.5, 0.8)
    cz = p.uniform(1.15, 1.3) if variant == "framed" else p.uniform(1.45, 1.6)
    p.box((0, 0.01, cz), (w / 2, 0.01, h / 2), glass)
    if variant == "framed":
        _frame(p, 0, cz, w / 2 + 0.05, h / 2 + 0.05, 0.03, 0.05, p.mat("wood"))
    return Shape((w / 2 + 0.05, 0.03), cz + h / 2, variant=variant, mount="wall")


def build_tv_monitor(p: Parts) -> Shape:
    """Screen: a wall-hung TV, a TV on a foot set on furniture, or a desk monitor."""
    variant = p.choice(("wall_tv", "stand_tv", "monitor"))
    screen, bezel = p.mat("screen"), p.mat("dark_metal")
    if variant == "wall_tv":
        w, cz = p.uniform(0.9, 1.5), p.uniform(1.2, 1.5)
        h = w * 9 / 16
        p.box((0, 0.025, cz), (w / 2, 0.025, h / 2), bezel)
        p.box((0, 0.052, cz), (w / 2 - 0.02, 0.003, h / 2 - 0.02), screen)
        return Shape((w / 2, 0.06), cz + h / 2, variant=variant, mount="wall")
    w = p.uniform(0.8, 1.2) if variant == "stand_tv" else p.uniform(0.45, 0.65)
    h = w * 9 / 16
    foot = 0.08 if variant == "stand_tv" else 0.12
    p.box((0, 0, 0.01), (w / 5, 0.1, 0.01), bezel)
    p.box((0, -0.02, foot / 2 + 0.01), (0.025, 0.015, foot / 2), bezel)
    cz = foot + h / 2
    p.box((0, 0, cz), (w / 2, 0.02, h / 2), bezel)
    p.box((0, 0.021, cz), (w / 2 - 0.015, 0.002, h / 2 - 0.015), screen)
    return Shape((w / 2, 0.1), foot + h, variant=variant, mount="surface")


def build_curtain(p: Parts) -> Shape:
    """Curtain beside a window: a pair of long drapes on a rod, one drape, or a short cafe pair."""
    variant = p.choice(("pair", "single", "cafe"))
    fabric, rod = p.mat("fabric"), p.mat("metal")
    top = p.uniform(2.2, 2.45) if variant != "cafe" else p.uniform(1.7, 1.9)
    length = top - 0.05 if variant != "cafe" else p.uniform(0.8, 1.0)
    width = p.uniform(1.4, 2.2) if variant != "single" else p.uniform(0.6, 0.9)
    p.cylinder((0, 0.1, top), 0.012, width / 2 + 0.08, rod, axis="x")
    panels = ((-width / 2, -width / 4), (width / 4, width / 2)) if variant != "single" else (
        (-width / 2, width / 2),)
    for x0, x1 in panels:
        folds = max(3, int((x1 - x0) / 0.08))
        for k in range(folds):
            x = x0 + (k + 0.5) * (x1 - x0) / folds
            y = 0.1 + (0.025 if k % 2 else -0.0)
            p.box((x, y, top - length / 2), ((x1 - x0) / folds / 2 + 0.005, 0.015, length / 2),
                  fabric)
    return Shape((width / 2 + 0.1, 0.13), top, variant=variant, mount="window")


def build_fireplace(p: Parts) -> Shape:
    """Fireplace: stone surround with a mantel, a brick-red hearth, or a modern black box."""
    variant = p.choice(("stone", "hearth", "modern"))
    hx, hy = p.uniform(0.6, 0.85), p.uniform(0.2, 0.3)
    dark = p.mat("rubber")
    if variant == "modern":
        h = p.uniform(0.6, 0.9)
        p.box((0, 0, 0.2 + h / 2), (hx, hy, h / 2), p.mat("dark_metal"))
        p.box((0, hy + 0.004, 0.2 + h / 2), (hx - 0.08, 0.004, h / 2 - 0.08), p.mat("glass"))
        p.box((0, 0.05, 0.1), (hx + 0.1, hy + 0.05, 0.1), p.mat("stone"))
        for k in range(3):
            p.capsule((-0.15 + 0.15 * k, hy * 0.4, 0.32), 0.04, 0.15, p.mat("wood"),
                      quat=quat_axis_angle("z", 80 + 10 * k))
        return Shape((hx + 0.1, hy + 0.1), 0.2 + h, variant=variant, mount="floor_wall")
    stone = p.mat("stone") if variant == "stone" else p.mat("wood")
    h = p.uniform(1.0, 1.25)
    opening_w, opening_h = hx * 0.55, h * 0.55
    p.box((-(hx + opening_w) / 2, 0, h / 2), ((hx - opening_w) / 2, hy, h / 2), stone)
    p.box(((hx + opening_w) / 2, 0, h / 2), ((hx - opening_w) / 2, hy, h / 2), stone)
    p.box((0, 0, (h + opening_h) / 2), (opening_w, hy, (h - opening_h) / 2), stone)
    p.box((0, -hy + 0.05, opening_h / 2), (opening_w, 0.05, opening_h / 2), dark)
    p.box((0, 0.04, h + 0.03), (hx + 0.08, hy + 0.04, 0.03), p.mat("wood"))
    if variant == "hearth":
        p.box((0, hy + 0.15, 0.02), (hx, 0.17, 0.02), p.mat("stone"))
    for k in range(3):
        p.capsule((-0.1 + 0.1 * k, 0, 0.08), 0.035, 0.13, p.mat("wood"),
                  quat=quat_axis_angle("y", 90))
    return Shape((hx + 0.08, hy + 0.3), h + 0.06, variant=variant, mount="floor_wall")


def build_towel(p: Parts) -> Shape:
    """Towel: draped over a wall bar, hung from a hook, or folded in a stack on a surface."""
    variant = p.choice(("bar", "hook", "folded"))
    cloth = p.mat("fabric")
    if variant == "folded":
        w, d = p.uniform(0.2, 0.28), p.uniform(0.14, 0.18)
        for k in range(int(p.rng.integers(2, 4))):
            p.box((0, 0, 0.025 + 0.05 * k), (w, d, 0.024), p.mat("fabric") if k else cloth)
        return Shape((w, d), 0.15, variant=variant, mount="surface")
    metal = p.mat("metal")
    if variant == "bar":
        w, z = p.uniform(0.3, 0.45), p.uniform(1.0, 1.3)
        p.cylinder((0, 0.07, z), 0.012, w + 0.05, metal, axis="x")
        for x in (-w - 0.04, w + 0.04):
            p.box((x, 0.035, z), (0.01, 0.035, 0.01), metal)
        length = p.uniform(0.3, 0.5)
        for y in (0.055, 0.085):
            p.box((0, y, z - length / 2), (w, 0.008, length / 2), cloth)
        return Shape((w + 0.06, 0.1), z + 0.02, variant=variant, mount="wall")
    z = p.uniform(1.4, 1.6)
    p.cylinder((0, 0.03, z), 0.012, 0.03, metal, axis="y")
    w, length = p.uniform(0.18, 0.25), p.uniform(0.5, 0.8)
    p.ellipsoid((0, 0.06, z - length / 2), (w, 0.03, length / 2), cloth)
    return Shape((w, 0.09), z, variant=variant, mount="wall")


def build_clothes(p: Parts) -> Shape:
    """Clothes: garments on a standing rail, coats on wall hooks, or a pile on a surface."""
    variant = p.choice(("rail", "hooks", "pile"))
    if variant == "pile":
        for k in range(int(p.rng.integers(3, 6))):
            p.box((p.uniform(-0.1, 0.1), p.uniform(-0.08, 0.08), 0.02 + 0.035 * k),
                  (p.uniform(0.15, 0.25), p.uniform(0.12, 0.18), 0.018), p.mat("fabric"),
                  quat=quat_axis_angle("z", p.uniform(-30, 30)))
        return Shape((0.3, 0.25), 0.2, variant=variant, mount="surface")
    metal = p.mat("metal")
    if variant == "hooks":
        p.box((0, 0.015, 1.7), (0.35, 0.015, 0.03), p.mat("wood"))
        for k in range(int(p.rng.integers(2, 4))):
            x = -0.25 + 0.25 * k
            length = p.uniform(0.7, 1.0)
            p.ellipsoid((x, 0.08, 1.68 - length / 2), (0.2, 0.05, length / 2), p.mat("fabric"))
        return Shape((0.45, 0.13), 1.75, variant=variant, mount="wall")
    hx, h = p.uniform(0.5, 0.7), p.uniform(1.5, 1.7)
    for x in (-hx, hx):
        p.cylinder((x, 0, h / 2), 0.015, h / 2, metal)
        p.box((x, 0, 0.02), (0.02, 0.25, 0.02), metal)
    p.cylinder((0, 0, h), 0.015, hx, metal, axis="x")
    for k in range(int(p.rng.integers(3, 7))):
        x = -hx + 0.15 + k * (2 * hx - 0.3) / 6
        length = p.uniform(0.6, 1.0)
        p.box((x, 0, h - 0.05 - length / 2), (0.03, 0.22, length / 2), p.mat("fabric"))
    return Shape((hx + 0.02, 0.26), h, variant=variant, mount="floor")
