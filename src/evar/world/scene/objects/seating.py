"""Builders for things one sits or lies on: chair, stool, seating, sofa, bed, cushion."""

from __future__ import annotations

from evar.world.scene.objects.parts import Parts, Shape, Surface, quat_axis_angle


def build_chair(p: Parts) -> Shape:
    """Dining/office chair: four-legged, three-legged or pedestal; slat, solid or padded back."""
    variant = p.choice(("four_leg", "three_leg", "pedestal"))
    back = p.choice(("slats", "solid", "padded"))
    arms = p.rng.random() < 0.35
    frame = p.mat("wood") if p.rng.random() < 0.7 else p.mat("dark_metal")
    pad = p.mat("fabric")
    hx, hy = p.uniform(0.2, 0.26), p.uniform(0.2, 0.25)
    seat_h = p.uniform(0.42, 0.48)
    p.box((0, 0, seat_h), (hx, hy, 0.025), pad if back == "padded" or p.rng.random() < 0.5
          else frame)
    if variant == "pedestal":
        p.cylinder((0, 0, seat_h / 2), 0.03, seat_h / 2, p.mat("dark_metal"))
        for angle in (0, 72, 144, 216, 288):
            p.box((0, 0, 0.03), (0.25, 0.02, 0.015), p.mat("dark_metal"),
                  quat=quat_axis_angle("z", angle))
    else:
        p.legs(hx, hy, seat_h - 0.025, frame, round_legs=p.rng.random() < 0.5,
               count=4 if variant == "four_leg" else 3)
    back_h = p.uniform(0.35, 0.5)
    top = seat_h + back_h
    if back == "slats":
        for x in (-hx + 0.02, hx - 0.02):
            p.box((x, -hy + 0.02, seat_h + back_h / 2), (0.015, 0.015, back_h / 2), frame)
        for k in range(int(p.rng.integers(2, 5))):
            z = seat_h + back_h * (0.35 + 0.6 * k / 4)
            p.box((0, -hy + 0.02, z), (hx - 0.02, 0.012, 0.025), frame)
    else:
        material = pad if back == "padded" else frame
        p.box((0, -hy + 0.025, seat_h + back_h / 2), (hx, 0.025, back_h / 2), material)
    if arms:
        for x in (-hx, hx):
            p.box((x, 0, seat_h + 0.2), (0.02, hy * 0.9, 0.02), frame)
            p.box((x, hy * 0.7, seat_h + 0.1), (0.015, 0.015, 0.1), frame)
    return Shape((hx + 0.02, hy + 0.02), top, variant=f"{variant}/{back}{'/arms' if arms else ''}")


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
        return Shape((hx, hy), 0.88, variant=variant)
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
    surface = Surface(-hx + arm_w + 0.1, -hy + 0.25, hx - arm_w - 0.1, -hy + 0.35, lift + 0.39)
    return Shape((hx, hy), lift + 0.3 + back_h, [surface],
                 variant=f"{seats}seat/{arms}/{base}")


def build_bed(p: Parts) -> Shape:
    """Bed: single or double, box base or legs, headboard with or without footboard."""
    size = p.choice(("single", "double", "double"))
    base = p.choice(("box", "legs"))
    footboard = p.rng.random() < 0.4
    wood, linen = p.mat("wood"), p.mat("fabric")
    hx = p.uniform(0.45, 0.5) if size == "single" else p.uniform(0.75, 0.9)
    hy = p.uniform(0.98, 1.05)
    frame_top = 0.3 if base == "box" else 0.32
    if base == "box":
        p.box((0, 0, frame_top / 2), (hx, hy, frame_top / 2), wood)
    else:
        p.box((0, 0, frame_top - 0.05), (hx, hy, 0.05), wood)
        p.legs(hx, hy, frame_top - 0.1, wood, radius=0.03, round_legs=False)
    mattress_top = frame_top + 0.22
    p.box((0, 0.02, frame_top + 0.11), (hx - 0.02, hy - 0.04, 0.11), p.mat("ceramic"))
    p.box((0, 0.25, mattress_top + 0.015), (hx, hy * 0.72, 0.02), linen)  # duvet
    head_h = p.uniform(0.9, 1.2)
    p.box((0, -hy - 0.03, head_h / 2), (hx + 0.03, 0.03, head_h / 2),
          p.mat("fabric") if p.rng.random() < 0.4 else wood)
    if footboard:
        p.box((0, hy + 0.02, 0.3), (hx + 0.03, 0.025, 0.3), wood)
    for k in range(1 if size == "single" else 2):
        x = 0.0 if size == "single" else (-1 + 2 * k) * hx / 2
        p.ellipsoid((x, -hy + 0.22, mattress_top + 0.06), (hx / 2.4 if size != "single" else 0.3,
                    0.14, 0.06), p.mat("ceramic"))
    surface = Surface(-hx + 0.1, -0.2, hx - 0.1, 0.6, mattress_top + 0.035)
    return Shape((hx + 0.03, hy + 0.06), head_h, [surface],
                 variant=f"{size}/{base}{'/footboard' if footboard else ''}")


def build_cushion(p: Parts) -> Shape:
    """Cushion: square, round, or a bolster; soft and squashed."""
    variant = p.choice(("square", "round", "bolster"))
    fabric = p.mat("fabric")
    if variant == "square":
        s = p.uniform(0.18, 0.24)
        p.ellipsoid((0, 0, s * 0.95), (s, 0.07, s), fabric, quat=quat_axis_angle("x", -12))
        return Shape((s, 0.1), 2 * s, variant=variant)
    if variant == "round":
        r = p.uniform(0.17, 0.22)
        p.cylinder((0, 0, r), r, 0.06, fabric, axis="y")
        return Shape((r, 0.07), 2 * r, variant=variant)
    r, half = p.uniform(0.08, 0.11), p.uniform(0.2, 0.3)
    p.capsule((0, 0, r), r, half, fabric, quat=quat_axis_angle("y", 90))
    return Shape((half + r, r), 2 * r, variant=variant)
