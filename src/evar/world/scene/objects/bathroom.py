"""Builders for bathroom fixtures: sink, bathtub, shower, toilet."""

from __future__ import annotations

from evar.world.scene.objects.parts import Parts, Shape, quat_axis_angle


def _basin(p: Parts, cx: float, cy: float, z: float, hx: float, hy: float, depth: float,
           material: str) -> None:
    """An open rectangular basin: four thin walls and a floor, rim at height ``z``."""
    t = 0.02
    p.box((cx, cy, z - depth + t), (hx, hy, t), material)
    p.box((cx - hx + t, cy, z - depth / 2), (t, hy, depth / 2), material)
    p.box((cx + hx - t, cy, z - depth / 2), (t, hy, depth / 2), material)
    p.box((cx, cy - hy + t, z - depth / 2), (hx, t, depth / 2), material)
    p.box((cx, cy + hy - t, z - depth / 2), (hx, t, depth / 2), material)


def _tap(p: Parts, x: float, y: float, z: float) -> None:
    metal = p.mat("metal")
    p.cylinder((x, y, z + 0.08), 0.012, 0.08, metal)
    p.cylinder((x, y + 0.05, z + 0.15), 0.01, 0.05, metal, axis="y")


def build_sink(p: Parts) -> Shape:
    """Sink: a basin on a vanity cabinet, a pedestal basin, a wall-hung basin, or a steel
    kitchen sink set in a base unit with a draining board."""
    variant = p.choice(("vanity", "pedestal", "wall_hung", "kitchen"))
    ceramic = p.mat("ceramic")
    hx, hy, rim = p.uniform(0.25, 0.4), p.uniform(0.2, 0.25), p.uniform(0.82, 0.88)
    if variant == "kitchen":
        hx, hy, rim = p.uniform(0.45, 0.6), 0.3, p.uniform(0.88, 0.92)
        body, steel = p.finish(0.45), p.mat("metal")
        p.box((0, 0, (rim - 0.04) / 2), (hx, hy, (rim - 0.04) / 2), body)
        p.box((0, hy + 0.008, rim / 2), (hx - 0.015, 0.008, rim / 2 - 0.08), body)
        p.box((0, 0, rim - 0.02), (hx, hy, 0.02), p.mat("stone"))
        _basin(p, -hx * 0.4, 0.03, rim + 0.005, hx * 0.4, hy * 0.7, 0.16, steel)
        p.box((hx * 0.45, 0.03, rim + 0.003), (hx * 0.45, hy * 0.7, 0.003), steel)
        _tap(p, -hx * 0.4, -hy + 0.05, rim)
        return Shape((hx, hy + 0.02), rim + 0.2, variant=variant, mount="floor_wall")
    if variant == "vanity":
        wood = p.finish(0.6)
        p.box((0, 0, (rim - 0.05) / 2), (hx, hy, (rim - 0.05) / 2), wood)
        p.box((0, hy + 0.008, (rim - 0.05) / 2 + 0.03), (hx - 0.015, 0.008, (rim - 0.05) / 2
              - 0.05), wood)
        p.box((0, 0, rim - 0.025), (hx, hy, 0.025), p.mat("stone"))
        _basin(p, 0, 0.02, rim + 0.1, hx * 0.7, hy * 0.7, 0.14, ceramic)
    else:
        _basin(p, 0, 0.0, rim, hx, hy, 0.18, ceramic)
        if variant == "pedestal":
            p.cylinder((0, -0.02, (rim - 0.18) / 2), 0.08, (rim - 0.18) / 2, ceramic)
        else:
            p.cylinder((0, -hy * 0.5, rim - 0.3), 0.02, 0.06, p.mat("metal"))
    _tap(p, 0, -hy + 0.04, rim)
    return Shape((hx, hy), rim + 0.2, variant=variant, mount="floor_wall")


def build_bathtub(p: Parts) -> Shape:
    """Bathtub: built-in with a panel, free-standing on feet, or a wide rounded soaking tub."""
    variant = p.choice(("built_in", "feet", "soaking"))
    ceramic = p.mat("ceramic")
    hx, hy = p.uniform(0.7, 0.85), p.uniform(0.33, 0.4)
    rim = p.uniform(0.5, 0.6)
    if variant == "soaking":
        hy *= 1.2
        p.ellipsoid((0, 0, rim * 0.55), (hx, hy, rim * 0.55), ceramic)
        p.ellipsoid((0, 0, rim * 0.9), (hx - 0.06, hy - 0.06, 0.1), p.mat("glass"))
        _tap(p, 0, -hy - 0.05, rim)
        return Shape((hx, hy + 0.1), rim + 0.25, variant=variant, mount="floor_wall")
    lift = 0.12 if variant == "feet" else 0.0
    _basin(p, 0, 0, rim + lift, hx, hy, rim, ceramic)
    if variant == "built_in":
        p.box((0, hy + 0.01, rim / 2), (hx + 0.02, 0.01, rim / 2), p.mat("floor_tile"))
    else:
        for sx in (-1, 1):
            for sy in (-1, 1):
                p.sphere((sx * (hx - 0.1), sy * (hy - 0.08), lift / 2), lift / 2,
                         p.mat("metal"))
    _tap(p, -hx + 0.1, -hy + 0.03, rim + lift)
    return Shape((hx + 0.02, hy + 0.02), rim + lift + 0.2, variant=variant, mount="floor_wall")


def build_shower(p: Parts) -> Shape:
    """Shower: a glass enclosure, a curtain on a rail, or a walk-in single glass panel."""
    variant = p.choice(("enclosure", "curtain", "walk_in"))
    hx = hy = p.uniform(0.4, 0.5)
    tray, metal = p.mat("ceramic"), p.mat("metal")
    p.box((0, 0, 0.04), (hx, hy, 0.04), tray)
    h = p.uniform(1.9, 2.05)
    p.cylinder((0, -hy + 0.05, h * 0.55), 0.012, h * 0.45, metal)
    p.cylinder((0, -hy + 0.2, h), 0.09, 0.012, metal)
    p.box((0, -hy + 0.12, h + 0.01), (0.01, 0.08, 0.01), metal)
    if variant == "curtain":
        cloth = p.mat("fabric")
        p.cylinder((0, hy, h + 0.05), 0.012, hx, metal, axis="x")
        for k in range(8):
            x = -hx + (k + 0.5) * hx / 4
            p.box((x, hy + (0.02 if k % 2 else 0.0), h / 2 + 0.1), (hx / 8 + 0.004, 0.012,
                  h / 2 - 0.05), cloth)
        return Shape((hx, hy + 0.03), h + 0.06, variant=variant, mount="floor_wall")
    # a tiled back wall, and frosted glass panels lower than the shower head that leave the
    # entry open; opaque, because the renderer's visible mask needs every geom to write depth
    p.box((0, -hy + 0.01, h / 2 + 0.08), (hx, 0.01, h / 2), p.mat("floor_tile"))
    glass, top = p.mat("glass"), h - p.uniform(0.2, 0.35)
    panel = hx * p.uniform(0.5, 0.65)
    p.box((hx - panel, hy, top / 2 + 0.08), (panel, 0.006, top / 2), glass)
    p.box((hx - panel, hy, top + 0.08), (panel, 0.015, 0.015), metal)
    p.box((hx - 2 * panel, hy, top / 2 + 0.08), (0.015, 0.015, top / 2), metal)
    if variant == "enclosure":
        p.box((hx, 0, top / 2 + 0.08), (0.006, hy, top / 2), glass)
        p.box((hx, 0, top + 0.08), (0.015, hy, 0.015), metal)
    return Shape((hx + 0.01, hy + 0.01), h + 0.05, variant=variant, mount="floor_wall")


def build_toilet(p: Parts) -> Shape:
    """Toilet: close-coupled with a cistern, wall-hung with a flush plate, or with a high tank."""
    variant = p.choice(("close_coupled", "wall_hung", "high_tank"))
    ceramic = p.mat("ceramic")
    seat_h = p.uniform(0.39, 0.45)
    bowl_w, bowl_l = p.uniform(0.17, 0.21), p.uniform(0.22, 0.28)
    lift = 0.18 if variant == "wall_hung" else 0.0
    if variant != "wall_hung":
        p.cylinder((0, 0.05, 0.15), 0.12, 0.15, ceramic)
    p.ellipsoid((0, 0.1, seat_h - 0.08 + lift / 4), (bowl_w, bowl_l, 0.1 + lift / 4), ceramic)
    p.ellipsoid((0, 0.1, seat_h + 0.01), (bowl_w, bowl_l - 0.01, 0.02), p.mat("plastic"))
    if variant == "close_coupled":
        p.box((0, -0.17, 0.6), (0.19, 0.09, 0.2), ceramic)
        top = 0.8
    elif variant == "wall_hung":
        p.box((0, -0.15, 1.0), (0.1, 0.01, 0.07), p.mat("metal"))
        p.box((0, -0.14, 0.45), (0.18, 0.04, 0.1), ceramic)
        top = 1.07
    else:
        p.box((0, -0.15, 1.85), (0.22, 0.1, 0.12), ceramic)
        p.cylinder((0.12, -0.13, 1.1), 0.018, 0.65, p.mat("metal"))
        p.capsule((0.12, -0.1, 1.6), 0.008, 0.15, p.mat("metal"),
                  quat=quat_axis_angle("x", 10))
        top = 1.97
    return Shape((bowl_w + 0.01, bowl_l + 0.1), top, variant=variant, mount="floor_wall")
