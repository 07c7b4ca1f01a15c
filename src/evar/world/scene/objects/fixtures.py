"""Builders for things in or on walls: door, window, picture, mirror, tv_monitor, curtain,
fireplace, towel and clothes."""

from __future__ import annotations

import math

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
    """Door leaf sized to its doorway: plain slab, two to six raised panels, a glazed upper
    half, a full-height glass panel in a frame, or vertical planks; lever or knob."""
    variant = p.choice(("slab", "panelled", "glazed", "glass", "planks"))
    material = p.finish()
    if p.opening is not None:
        w, h = p.opening[0] - 0.04, p.opening[1] - 0.03
    else:
        w, h = p.uniform(0.8, 1.05), p.uniform(1.97, 2.3)
    t = 0.04
    p.box((0, 0, h / 2), (w / 2, t / 2, h / 2), material)
    if variant == "panelled":
        rows = int(p.rng.integers(1, 3))
        panel_h = (h - 0.2 - 0.1 * rows) / rows
        groove = p.mat("dark_metal")
        for x in (-w / 4 + 0.02, w / 4 - 0.02):
            for r in range(rows):
                z = 0.15 + panel_h / 2 + r * (panel_h + 0.1)
                p.box((x, 0, z), (w / 4 - 0.07, t / 2 + 0.003, panel_h / 2 + 0.01), groove)
                p.box((x, 0, z), (w / 4 - 0.08, t / 2 + 0.006, panel_h / 2), material)
    elif variant == "glazed":
        p.box((0, 0, h * 0.7), (w / 2 - 0.1, t / 2 + 0.004, h * 0.2), p.mat("glass"))
    elif variant == "glass":
        p.box((0, 0, h / 2), (w / 2 - 0.08, t / 2 + 0.004, h / 2 - 0.1), p.mat("glass"))
    elif variant == "planks":
        for k in range(1, 5):
            p.box((-w / 2 + k * w / 5, 0, h / 2), (0.006, t / 2 + 0.004, h / 2 - 0.01),
                  p.mat("dark_metal"))
    knob = p.rng.random() < 0.5
    metal = p.mat("metal")
    for side in (-1, 1):
        if knob:
            p.sphere((w / 2 - 0.08, side * (t / 2 + 0.03), 1.0), 0.03, metal)
        else:
            p.box((w / 2 - 0.13, side * (t / 2 + 0.03), 1.0), (0.06, 0.01, 0.01), metal)
    return Shape((w / 2, t / 2), h, variant=f"{variant}/{'knob' if knob else 'lever'}",
                 mount="doorway")


def _blind(p: Parts, w: float, cz: float, h: float) -> None:
    """A roller or venetian blind let down over the top of a window opening."""
    drop = h * p.uniform(0.2, 0.75)
    material = p.mat("blind") if p.rng.random() < 0.5 else p.mat("fabric")
    p.box((0, 0.075, cz + h / 2 - drop / 2), (w / 2 - 0.03, 0.005, drop / 2), material)
    p.cylinder((0, 0.08, cz + h / 2 - 0.02), 0.025, w / 2 - 0.02, p.mat("paint"), axis="x")


def build_window(p: Parts) -> Shape:
    """Window: single pane, a cross of mullions, a tall two-leaf casement, a sash of two stacked
    panes, or a French window to the floor; at many sizes and sill heights, sometimes with a
    blind. What it shows is one of several outdoor views."""
    variant = p.choice(("single", "cross", "casement", "sash", "french", "french"))
    frame = p.mat("paint") if p.rng.random() < 0.6 else p.mat("wood")
    if variant == "french":
        w, bottom = p.uniform(0.9, 1.6), p.uniform(0.02, 0.1)
        h = p.uniform(1.9, 2.25) - bottom
    elif variant in ("casement", "sash"):
        w, h, bottom = p.uniform(0.5, 1.2), p.uniform(1.1, 1.9), p.uniform(0.3, 0.9)
    else:
        w, h, bottom = p.uniform(0.5, 2.2), p.uniform(0.6, 1.5), p.uniform(0.5, 1.3)
    h = min(h, 2.35 - bottom)
    cz = bottom + h / 2
    p.box((0, 0.006, cz), (w / 2, 0.006, h / 2), p.mat("sky"))
    _frame(p, 0, cz, w / 2, h / 2, 0.06, 0.04, frame)
    if variant == "cross":
        p.box((0, 0.03, cz), (0.02, 0.03, h / 2), frame)
        p.box((0, 0.03, cz), (w / 2, 0.03, 0.02), frame)
    elif variant in ("casement", "french"):
        p.box((0, 0.03, cz), (0.025, 0.03, h / 2), frame)
    elif variant == "sash":
        p.box((0, 0.035, cz), (w / 2, 0.035, 0.03), frame)
    if variant != "french" and p.rng.random() < 0.7:
        p.box((0, 0.09, bottom - 0.02), (w / 2 + 0.05, 0.09, 0.02), frame)
    blind = variant != "french" and p.rng.random() < 0.5
    if blind:
        _blind(p, w, cz, h)
    return Shape((w / 2 + 0.05, 0.18), bottom + h,
                 variant=f"{variant}{'/blind' if blind else ''}", mount="outer_wall")


def build_picture(p: Parts) -> Shape:
    """Picture: a painting, sketch or photograph in a thick frame, a thin frame, behind a pale
    mount, or as a frameless canvas; from postcard to large, hung low or high; or a small
    framed photograph standing on a piece of furniture, or a large canvas leaning on the
    floor against the wall."""
    variant = p.choice(("thick_frame", "thin_frame", "mounted", "canvas", "standing",
                        "leaning"))
    if variant in ("standing", "leaning"):
        return _propped_picture(p, variant)
    scale = p.uniform(0.2, 1.2)
    aspect = p.uniform(0.6, 1.6)
    w, h = scale * aspect ** 0.5, min(1.1, scale / aspect ** 0.5)
    cz = p.uniform(max(0.95, 0.85 + h / 2), max(1.0, min(1.9, 2.3 - h / 2)))
    depth = 0.04 if variant == "canvas" else 0.025
    if variant == "mounted":
        border = p.uniform(0.04, 0.12)
        p.box((0, depth / 2, cz), (w / 2 + border, depth / 2, h / 2 + border), p.mat("ceramic"))
        p.box((0, depth + 0.001, cz), (w / 2, 0.002, h / 2), p.mat("art"))
        w, h = w + 2 * border, h + 2 * border
    else:
        p.box((0, depth / 2, cz), (w / 2, depth / 2, h / 2), p.mat("art"))
    bar = 0.0
    if variant != "canvas":
        bar = p.uniform(0.04, 0.08) if variant == "thick_frame" else p.uniform(0.01, 0.025)
        frame = p.mat(p.choice(("wood", "wood", "paint", "dark_metal", "metal")))
        _frame(p, 0, cz, w / 2 + bar, h / 2 + bar, depth + 0.01, bar, frame)
    return Shape((w / 2 + bar, 0.04), cz + h / 2 + bar, variant=variant, mount="wall")


def _propped_picture(p: Parts, variant: str) -> Shape:
    """A picture tilted back on a strut (on a surface) or against the wall (on the floor)."""
    small = variant == "standing"
    w = p.uniform(0.08, 0.16) if small else p.uniform(0.3, 0.6)
    h = w * p.uniform(0.7, 1.4)
    hy = 0.06 if small else 0.14
    tilt = quat_axis_angle("x", 12 if small else 8)  # top leans back towards -y
    y = -hy + 0.01 + math.sin(math.radians(12 if small else 8)) * h
    p.box((0, y, h + 0.005), (w, 0.008, h), p.mat(p.choice(("wood", "paint", "dark_metal"))),
          quat=tilt)
    p.box((0, y + 0.009, h + 0.005), (w * 0.82, 0.002, h * 0.82), p.mat("art"), quat=tilt)
    if small:
        p.box((0, y - 0.05, h * 0.6), (0.01, 0.005, h * 0.6), p.mat("wood"),
              quat=quat_axis_angle("x", -20))
    return Shape((w, hy), 2 * h + 0.01, variant=variant,
                 mount="surface" if small else "floor_wall")


def build_mirror(p: Parts) -> Shape:
    """Mirror: round, rectangular with a frame, a frameless bathroom mirror, or a full-length
    mirror leaning on the floor; the glass shows a dim, blurred room."""
    variant = p.choice(("round", "framed", "frameless", "leaning"))
    glass = p.mat("mirror")
    if variant == "round":
        r, cz = p.uniform(0.2, 0.5), p.uniform(1.2, 1.7)
        p.cylinder((0, 0.012, cz), r, 0.01, glass, axis="-y")
        rim = p.uniform(0.01, 0.06)
        p.cylinder((0, 0.008, cz), r + rim, 0.008, p.mat(p.choice(("metal", "wood", "paint"))),
                   axis="y")
        return Shape((r + rim, 0.03), cz + r + rim, variant=variant, mount="wall")
    if variant == "leaning":
        w, h = p.uniform(0.4, 0.8), p.uniform(1.4, 1.9)
        hy, tilt = 0.13, quat_axis_angle("x", 6)  # top against the wall at local y = -hy
        y = -hy + 0.03 + 0.0525 * h
        p.box((0, y, h / 2 + 0.02), (w / 2, 0.012, h / 2), glass, quat=tilt)
        frame = p.mat(p.choice(("wood", "paint", "dark_metal")))
        for x in (-w / 2 - 0.03, w / 2 + 0.03):
            p.box((x, y - 0.005, h / 2 + 0.02), (0.03, 0.02, h / 2 + 0.02), frame, quat=tilt)
        return Shape((w / 2 + 0.06, hy), h + 0.04, variant=variant, mount="floor_wall")
    w = p.uniform(0.35, 0.9) if variant == "framed" else p.uniform(0.4, 1.2)
    h = p.uniform(0.6, 1.2) if variant == "framed" else p.uniform(0.5, 0.9)
    cz = p.uniform(max(1.1, 0.95 + h / 2), max(1.15, min(1.75, 2.3 - h / 2)))
    p.box((0, 0.01, cz), (w / 2, 0.01, h / 2), glass)
    bar = 0.0
    if variant == "framed":
        bar = p.uniform(0.02, 0.07)
        _frame(p, 0, cz, w / 2 + bar, h / 2 + bar, 0.03, bar,
               p.mat(p.choice(("wood", "paint", "metal"))))
    return Shape((w / 2 + bar, 0.03), cz + h / 2 + bar, variant=variant, mount="wall")


def build_tv_monitor(p: Parts) -> Shape:
    """Screen: a wall-hung TV, a TV on a foot set on furniture, or a desk monitor."""
    variant = p.choice(("wall_tv", "stand_tv", "monitor"))
    screen, bezel = p.mat("screen"), p.mat("dark_metal")
    if variant == "wall_tv":
        w, cz = p.uniform(0.6, 1.6), p.uniform(0.9, 1.6)
        h = w * 9 / 16
        p.box((0, 0.025, cz), (w / 2, 0.025, h / 2), bezel)
        p.box((0, 0.052, cz), (w / 2 - 0.02, 0.003, h / 2 - 0.02), screen)
        return Shape((w / 2, 0.06), cz + h / 2, variant=variant, mount="wall")
    w = p.uniform(0.6, 1.3) if variant == "stand_tv" else p.uniform(0.4, 0.7)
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


def _logs(p: Parts, z: float, y: float, count: int) -> None:
    for k in range(count):
        p.capsule((-0.1 * (count - 1) / 2 + 0.1 * k, y, z), 0.035, 0.13, p.mat("wood"),
                  quat=quat_axis_angle("y", 90))


def build_fireplace(p: Parts) -> Shape:
    """Fireplace: an open fire in a stone surround with a mantel, a plastered chimney breast to
    the ceiling with a hearth, or a black wood-burning stove on legs with its flue pipe; a
    fire burns behind every opening."""
    variant = p.choice(("surround", "chimney", "stove"))
    fire = p.mat("flame")
    if variant == "stove":
        hx, hy, h = p.uniform(0.25, 0.35), p.uniform(0.2, 0.26), p.uniform(0.55, 0.75)
        iron = p.mat("dark_metal")
        p.box((0, 0, 0.15 + h / 2), (hx, hy, h / 2), iron)
        p.legs(hx, hy, 0.15, iron, radius=0.02, round_legs=False)
        p.box((0, hy + 0.003, 0.15 + h * 0.45), (hx - 0.07, 0.004, h * 0.3), fire)
        top = p.uniform(2.1, 2.4)
        p.cylinder((0, -0.02, (0.15 + h + top) / 2), 0.065, (top - 0.15 - h) / 2, iron)
        p.box((0, 0.05, 0.01), (hx + 0.2, hy + 0.2, 0.01), p.mat("stone"))
        return Shape((hx + 0.2, hy + 0.25), top, variant=variant, mount="floor_wall")
    hx, hy = p.uniform(0.55, 0.85), p.uniform(0.2, 0.3)
    shell = p.mat("stone") if variant == "surround" else p.mat("wall")
    h = p.uniform(1.0, 1.25) if variant == "surround" else p.uniform(2.3, 2.55)
    opening_w, opening_h = hx * p.uniform(0.5, 0.65), p.uniform(0.5, 0.7)
    side = (hx - opening_w) / 2
    for x in (-(hx + opening_w) / 2, (hx + opening_w) / 2):
        p.box((x, 0, h / 2), (side, hy, h / 2), shell)
    p.box((0, 0, (h + opening_h) / 2), (opening_w, hy, (h - opening_h) / 2), shell)
    p.box((0, -hy + 0.03, opening_h / 2), (opening_w, 0.03, opening_h / 2), p.mat("rubber"))
    p.box((0, -hy + 0.065, opening_h * 0.4), (opening_w * 0.8, 0.004, opening_h * 0.35), fire)
    mantel_z = min(h, 1.25) if variant == "surround" else p.uniform(1.05, 1.3)
    p.box((0, 0.04, mantel_z + 0.03), (hx + 0.08, hy + 0.04, 0.03), p.finish())
    p.box((0, hy + 0.15, 0.02), (hx, 0.17, 0.02), p.mat("stone"))
    _logs(p, 0.08, -hy + 0.2, 3)
    return Shape((hx + 0.08, hy + 0.32), max(h, mantel_z + 0.06), variant=variant,
                 mount="floor_wall")


def _hanging_towel(p: Parts, x: float, y: float, z: float, w: float, cloth: str) -> None:
    """A towel folded over a bar at height ``z``: a rounded fold and two hanging layers."""
    front, back = p.uniform(0.3, 0.55), p.uniform(0.25, 0.5)
    p.cylinder((x, y, z), 0.022, w, cloth, axis="x")
    p.box((x, y + 0.016, z - front / 2), (w, 0.007, front / 2), cloth)
    p.box((x, y - 0.016, z - back / 2), (w, 0.007, back / 2), cloth)


def build_towel(p: Parts) -> Shape:
    """Towel: folded over a wall bar, hanging from a ring, draped on a leaning ladder rack, or
    folded in a stack on a surface; soft towelling with woven bands."""
    variant = p.choice(("bar", "ring", "ladder", "folded"))
    cloth = p.mat("towel")
    if variant == "folded":
        w, d = p.uniform(0.16, 0.26), p.uniform(0.12, 0.18)
        for k in range(int(p.rng.integers(2, 5))):
            material = cloth if p.rng.random() < 0.6 else p.mat("towel")
            p.box((0, 0, 0.03 + 0.055 * k), (w, d, 0.022), material)
            p.cylinder((0, d, 0.03 + 0.055 * k), 0.027, w, material, axis="x")
        return Shape((w, d + 0.03), 0.25, variant=variant, mount="surface")
    metal = p.mat("metal")
    if variant == "bar":
        w, z = p.uniform(0.2, 0.45), p.uniform(0.9, 1.5)
        p.cylinder((0, 0.07, z), 0.01, w + 0.06, metal, axis="x")
        for x in (-w - 0.05, w + 0.05):
            p.box((x, 0.035, z), (0.01, 0.035, 0.01), metal)
        _hanging_towel(p, 0, 0.07, z, w, cloth)
        return Shape((w + 0.07, 0.1), z + 0.03, variant=variant, mount="wall")
    if variant == "ring":
        z, w = p.uniform(1.1, 1.6), p.uniform(0.12, 0.2)
        p.cylinder((0, 0.02, z + 0.08), 0.025, 0.02, metal, axis="y")
        p.cylinder((0, 0.06, z), 0.08, 0.006, metal, axis="y")
        length = p.uniform(0.4, 0.7)
        p.box((0, 0.06, z - length / 2), (w, 0.012, length / 2), cloth)
        p.cylinder((0, 0.06, z), 0.03, w, cloth, axis="x")
        return Shape((w + 0.02, 0.09), z + 0.11, variant=variant, mount="wall")
    w, h = p.uniform(0.2, 0.3), p.uniform(1.4, 1.7)
    tilt = quat_axis_angle("x", 8)
    wood = p.mat("wood")
    for x in (-w - 0.02, w + 0.02):
        p.box((x, 0.0, h / 2), (0.018, 0.018, h / 2), wood, quat=tilt)
    def lean(z: float) -> float:  # the rails' y at height z (tan 8 degrees)
        return (h / 2 - z) * 0.1405

    rungs = (0.45, 0.8, 1.15)
    for z in rungs:
        p.cylinder((0, lean(z), z), 0.012, w + 0.02, wood, axis="x")
    for z in rungs[: int(p.rng.integers(1, 4))]:
        _hanging_towel(p, 0, lean(z), z + 0.02, w - 0.02, p.mat("towel"))
    return Shape((w + 0.04, 0.12), h, variant=variant, mount="floor_wall")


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
