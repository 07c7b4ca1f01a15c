"""Builders for things one sits or lies on: chair, stool, seating, sofa, bed, cushion."""

from __future__ import annotations

import math

from evar.world.scene.objects.parts import Parts, Shape, Surface, quat_axis_angle


def _star_base(p: Parts, radius: float, material: str) -> None:
    """An office chair's five-spoke base on casters."""
    for angle in (0, 72, 144, 216, 288):
        c, s = math.cos(math.radians(angle)), math.sin(math.radians(angle))
        p.box((c * radius / 2, s * radius / 2, 0.06), (radius / 2, 0.022, 0.018), material,
              quat=quat_axis_angle("z", angle))
        p.sphere((c * radius * 0.95, s * radius * 0.95, 0.025), 0.025, p.mat("rubber"))


ChairParts = tuple[float, float, float, str, list[Surface]]
"""What a chair helper made: footprint half-extents, top height, variant detail, and the
seat surfaces a cushion may be set on."""


def _dining_chair(p: Parts, frame: str, pad: str) -> ChairParts:
    hx, hy, seat_h = p.uniform(0.19, 0.25), p.uniform(0.19, 0.24), p.uniform(0.42, 0.48)
    back = p.choice(("slats", "solid", "padded", "ladder"))
    p.box((0, 0, seat_h), (hx, hy, 0.025), pad if back == "padded" or p.rng.random() < 0.5
          else frame)
    p.legs(hx, hy, seat_h - 0.025, frame, round_legs=p.rng.random() < 0.5, radius=0.018)
    back_h = p.uniform(0.35, 0.55)
    if back in ("slats", "ladder"):
        for x in (-hx + 0.02, hx - 0.02):
            p.box((x, -hy + 0.02, seat_h + back_h / 2), (0.015, 0.015, back_h / 2), frame)
        horizontal = back == "ladder"
        for k in range(int(p.rng.integers(2, 5))):
            if horizontal:
                p.box((0, -hy + 0.02, seat_h + back_h * (0.35 + 0.18 * k)),
                      (hx - 0.02, 0.012, 0.025), frame)
            else:
                p.box((-hx * 0.5 + k * hx / 3, -hy + 0.02, seat_h + back_h * 0.55),
                      (0.012, 0.01, back_h * 0.4), frame)
    else:
        p.box((0, -hy + 0.025, seat_h + back_h / 2), (hx, 0.025, back_h / 2),
              pad if back == "padded" else frame)
    return hx, hy, seat_h + back_h, back, []


def _office_chair(p: Parts, pad: str) -> ChairParts:
    hx, hy = p.uniform(0.22, 0.27), p.uniform(0.21, 0.25)
    seat_h, base = p.uniform(0.44, 0.52), p.mat("dark_metal")
    _star_base(p, p.uniform(0.26, 0.32), base)
    p.cylinder((0, 0, (seat_h + 0.06) / 2), 0.025, (seat_h - 0.06) / 2, base)
    p.box((0, 0.01, seat_h), (hx, hy, 0.04), pad)
    back_h = p.uniform(0.4, 0.75)
    p.box((0, -hy - 0.03, seat_h + 0.1), (0.03, 0.02, 0.1), base)
    p.box((0, -hy - 0.02, seat_h + 0.1 + back_h / 2), (hx * 0.9, 0.035, back_h / 2), pad,
          quat=quat_axis_angle("x", -6))
    arms = p.rng.random() < 0.6
    if arms:
        for x in (-hx - 0.02, hx + 0.02):
            p.box((x, 0, seat_h + 0.12), (0.02, 0.02, 0.1), base)
            p.box((x, 0.02, seat_h + 0.22), (0.03, hy * 0.6, 0.015), p.mat("rubber"))
    return hx + 0.05, hy + 0.05, seat_h + 0.1 + back_h, "arms" if arms else "armless", []


def _shell_chair(p: Parts) -> ChairParts:
    hx, hy, seat_h = p.uniform(0.2, 0.24), p.uniform(0.2, 0.24), p.uniform(0.43, 0.47)
    shell = p.mat(p.choice(("paint", "plastic", "wood")))
    p.box((0, 0.01, seat_h), (hx, hy, 0.02), shell)
    back_h = p.uniform(0.3, 0.42)
    p.box((0, -hy - 0.01, seat_h + back_h / 2), (hx, 0.02, back_h / 2), shell,
          quat=quat_axis_angle("x", -12))
    legs = p.choice(("legs", "sled"))
    metal = p.mat(p.choice(("metal", "dark_metal")))
    if legs == "legs":
        p.legs(hx - 0.02, hy - 0.02, seat_h - 0.02, metal, radius=0.012)
    else:
        for x in (-hx + 0.02, hx - 0.02):
            p.box((x, 0, 0.01), (0.012, hy, 0.01), metal)
            p.box((x, hy - 0.02, seat_h / 2), (0.012, 0.012, seat_h / 2), metal)
            p.box((x, -hy + 0.02, seat_h / 2), (0.012, 0.012, seat_h / 2), metal)
    return hx, hy + 0.02, seat_h + back_h, legs, []


def _lounge_chair(p: Parts, frame: str, pad: str) -> ChairParts:
    hx, hy, seat_h = p.uniform(0.3, 0.38), p.uniform(0.3, 0.36), p.uniform(0.38, 0.44)
    p.legs(hx, hy, seat_h - 0.08, frame, radius=0.018, round_legs=True)
    p.box((0, 0.02, seat_h - 0.03), (hx - 0.05, hy - 0.02, 0.06), pad)
    back_h = p.uniform(0.4, 0.55)
    p.box((0, -hy + 0.05, seat_h + back_h / 2), (hx - 0.03, 0.05, back_h / 2), pad,
          quat=quat_axis_angle("x", -10))
    for x in (-hx + 0.025, hx - 0.025):
        p.box((x, 0.0, seat_h + 0.12), (0.025, hy * 0.85, 0.02), frame)
    seat = Surface(-hx + 0.07, -hy + 0.14, hx - 0.07, hy - 0.04, seat_h + 0.03)
    return hx, hy, seat_h + back_h, "lounge", [seat]


def build_chair(p: Parts) -> Shape:
    """Chair: a dining chair (slat, spindle, solid or padded back, four legs), an office chair
    (star base on casters, gas column, padded seat and back, with or without arms), a moulded
    shell chair on legs or a sled, or an upholstered lounge chair with wooden arms."""
    variant = p.choice(("dining", "dining", "office", "shell", "lounge"))
    frame = p.mat("wood") if p.rng.random() < 0.7 else p.mat(p.choice(("dark_metal", "paint")))
    pad = p.mat("fabric") if p.rng.random() < 0.8 else p.mat("leather")
    if variant == "dining":
        made = _dining_chair(p, frame, pad)
    elif variant == "office":
        made = _office_chair(p, pad)
    elif variant == "shell":
        made = _shell_chair(p)
    else:
        made = _lounge_chair(p, frame, pad)
    hx, hy, top, detail, seats = made
    return Shape((hx + 0.02, hy + 0.02), top, seats, variant=f"{variant}/{detail}")


def build_stool(p: Parts) -> Shape:
    """Stool: low round, tall bar stool with footrest, or square wooden; no back."""
    variant = p.choice(("round", "bar", "square"))
    wood = p.mat("wood")
    if variant == "bar":
        h, r = p.uniform(0.65, 0.8), p.uniform(0.16, 0.2)
        p.cylinder((0, 0, h), r, 0.03, p.mat("leather") if p.rng.random() < 0.5 else wood)
        p.legs(r * 0.75, r * 0.75, h - 0.03, p.mat("metal"), radius=0.012, inset=0.0)
        p.box((0, 0, h * 0.35), (r * 0.75, r * 0.75, 0.008), p.mat("metal"))
        return Shape((r, r), h + 0.03, variant=variant)
    if variant == "round":
        h, r = p.uniform(0.4, 0.5), p.uniform(0.15, 0.2)
        p.cylinder((0, 0, h), r, 0.025, p.mat("fabric") if p.rng.random() < 0.5 else wood)
        p.legs(r * 0.7, r * 0.7, h - 0.025, wood, count=3 if p.rng.random() < 0.5 else 4,
               radius=0.015, inset=0.0)
        return Shape((r, r), h + 0.025, variant=variant)
    h, s = p.uniform(0.4, 0.5), p.uniform(0.15, 0.19)
    p.box((0, 0, h), (s, s, 0.025), wood)
    p.legs(s, s, h - 0.025, wood, round_legs=False, radius=0.018)
    p.box((0, 0, h * 0.3), (s - 0.02, 0.01, 0.01), wood)
    return Shape((s, s), h + 0.025, variant=variant)


def build_seating(p: Parts) -> Shape:
    """Other seating: upholstered armchair, wooden bench, or round pouf."""
    variant = p.choice(("armchair", "bench", "pouf"))
    if variant == "armchair":
        fabric = p.mat("fabric")
        hx, hy = p.uniform(0.38, 0.48), p.uniform(0.36, 0.44)
        p.box((0, 0, 0.22), (hx, hy, 0.12), fabric)
        p.box((0, 0.03, 0.38), (hx - 0.12, hy - 0.05, 0.05), fabric)
        p.box((0, -hy + 0.1, 0.58), (hx, 0.1, 0.3), fabric)
        for x in (-hx + 0.08, hx - 0.08):
            p.box((x, 0.02, 0.5), (0.08, hy - 0.02, 0.12), fabric)
        p.legs(hx, hy, 0.1, p.mat("wood"), radius=0.02)
        seat = Surface(-hx + 0.17, -hy + 0.21, hx - 0.17, hy - 0.06, 0.43)
        return Shape((hx, hy), 0.88, [seat], variant=variant)
    if variant == "bench":
        wood = p.mat("wood")
        hx, hy, h = p.uniform(0.55, 0.8), p.uniform(0.16, 0.22), p.uniform(0.42, 0.48)
        for k in range(3):
            y = -hy + (k + 0.5) * 2 * hy / 3
            p.box((0, y, h), (hx, hy / 3 - 0.01, 0.02), wood)
        for x in (-hx + 0.08, hx - 0.08):
            p.box((x, 0, (h - 0.02) / 2), (0.025, hy - 0.02, (h - 0.02) / 2), wood)
        return Shape((hx, hy), h + 0.02, [Surface(-hx, -hy, hx, hy, h + 0.02)], variant=variant)
    r, h = p.uniform(0.22, 0.3), p.uniform(0.35, 0.45)
    p.cylinder((0, 0, h / 2), r, h / 2, p.mat("fabric"))
    p.cylinder((0, 0, h), r * 0.92, 0.015, p.mat("fabric"))
    return Shape((r, r), h, variant=variant)


def build_sofa(p: Parts) -> Shape:
    """Sofa: two or three seats, with or without arms, on legs or a plinth; cushions on top."""
    seats = int(p.rng.integers(2, 4))
    arms = p.choice(("arms", "arms", "armless"))
    base = p.choice(("legs", "plinth"))
    fabric = p.mat("fabric") if p.rng.random() < 0.8 else p.mat("leather")
    seat_w = p.uniform(0.5, 0.65)
    arm_w = 0.14 if arms == "arms" else 0.0
    hx = seats * seat_w / 2 + arm_w
    hy = p.uniform(0.4, 0.48)
    lift = 0.1 if base == "legs" else 0.0
    p.box((0, 0.04, lift + 0.14), (hx, hy - 0.04, 0.14 - (0.04 if lift else 0)), fabric)
    for k in range(seats):
        x = -hx + arm_w + (k + 0.5) * seat_w
        p.box((x, 0.08, lift + 0.33), (seat_w / 2 - 0.01, hy - 0.12, 0.06), fabric)
    back_h = p.uniform(0.35, 0.45)
    p.box((0, -hy + 0.1, lift + 0.28 + back_h / 2), (hx, 0.1, back_h / 2 + 0.02), fabric)
    if arms == "arms":
        for x in (-hx + arm_w / 2, hx - arm_w / 2):
            p.box((x, 0.04, lift + 0.33), (arm_w / 2, hy - 0.04, 0.2 - lift / 2), fabric)
    if base == "legs":
        p.legs(hx, hy, lift, p.mat("wood"), radius=0.022)
    surface = Surface(-hx + arm_w + 0.1, -hy + 0.21, hx - arm_w - 0.1, -hy + 0.5, lift + 0.39)
    return Shape((hx, hy), lift + 0.3 + back_h, [surface], variant=f"{seats}seat/{arms}/{base}",
                 mount="floor_wall" if p.rng.random() < 0.6 else "floor")


def build_bed(p: Parts) -> Shape:
    """Bed: single or double, box base or legs, headboard with or without footboard."""
    size = p.choice(("single", "double", "double"))
    base = p.choice(("box", "legs"))
    footboard = p.rng.random() < 0.4
    wood, linen = p.finish(0.65), p.mat("fabric")
    hx = p.uniform(0.45, 0.55) if size == "single" else p.uniform(0.7, 0.95)
    hy = p.uniform(0.98, 1.05)
    frame_top = 0.3 if base == "box" else 0.32
    if base == "box":
        p.box((0, 0, frame_top / 2), (hx, hy, frame_top / 2), wood)
    else:
        p.box((0, 0, frame_top - 0.05), (hx, hy, 0.05), wood)
        p.legs(hx, hy, frame_top - 0.1, wood, radius=0.03, round_legs=False)
    mattress_top = frame_top + 0.22
    p.box((0, 0.02, frame_top + 0.11), (hx - 0.02, hy - 0.04, 0.11), p.mat("fabric"))
    p.box((0, 0.25, mattress_top + 0.015), (hx, hy * 0.72, 0.02), linen)  # duvet
    head_h = p.uniform(0.9, 1.2)
    p.box((0, -hy - 0.03, head_h / 2), (hx + 0.03, 0.03, head_h / 2),
          p.mat("fabric") if p.rng.random() < 0.4 else wood)
    if footboard:
        p.box((0, hy + 0.02, 0.3), (hx + 0.03, 0.025, 0.3), wood)
    for k in range(1 if size == "single" else 2):
        x = 0.0 if size == "single" else (-1 + 2 * k) * hx / 2
        p.ellipsoid((x, -hy + 0.22, mattress_top + 0.06), (hx / 2.4 if size != "single" else 0.3,
                    0.14, 0.06), p.mat("fabric"))
    surface = Surface(-hx + 0.1, -0.2, hx - 0.1, 0.6, mattress_top + 0.035)
    return Shape((hx + 0.03, hy + 0.06), head_h, [surface], mount="floor_wall",
                 variant=f"{size}/{base}{'/footboard' if footboard else ''}")


def build_cushion(p: Parts) -> Shape:
    """Cushion: a plump square pillow, a long lumbar pillow, a bolster, or a flat boxed seat
    pad with piping; leaning back a little. Set on a sofa, bed, armchair, bench or lounge
    chair (``SURFACE_HOSTS``), never on the floor."""
    variant = p.choice(("square", "lumbar", "bolster", "boxed"))
    fabric = p.mat("fabric")
    lean = quat_axis_angle("x", -12)
    if variant in ("square", "lumbar"):
        hx = p.uniform(0.17, 0.25) if variant == "square" else p.uniform(0.22, 0.3)
        hz = hx * p.uniform(0.9, 1.0) if variant == "square" else p.uniform(0.12, 0.16)
        # a square outline with rounded corners and a puffed-up middle
        p.box((0, 0, hz), (hx, 0.05, hz * 0.8), fabric, quat=lean)
        p.box((0, 0, hz), (hx * 0.88, 0.05, hz), fabric, quat=lean)
        p.ellipsoid((0, 0, hz), (hx * 0.9, 0.07, hz * 0.9), fabric, quat=lean)
        return Shape((hx, 0.1), 2 * hz, variant=variant, mount="surface")
    if variant == "boxed":
        hx, hy = p.uniform(0.18, 0.25), p.uniform(0.18, 0.25)
        p.box((0, 0, 0.05), (hx, hy, 0.045), fabric)
        p.box((0, 0, 0.05), (hx + 0.006, hy + 0.006, 0.006), p.mat("fabric"))
        return Shape((hx + 0.01, hy + 0.01), 0.1, variant=variant, mount="surface")
    r, half = p.uniform(0.08, 0.11), p.uniform(0.2, 0.3)
    p.capsule((0, 0, r), r, half, fabric, quat=quat_axis_angle("y", 90))
    for x in (-half - r * 0.6, half + r * 0.6):
        p.cylinder((x, 0, r), r * 0.5, 0.01, p.mat("fabric"), axis="x")
    return Shape((half + r, r), 2 * r, variant=variant, mount="surface")
