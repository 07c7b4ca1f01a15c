"""Builders of the open-set categories: objects no recognizer is trained on.

They are placed only in the ``test-open`` split's apartments (see
:data:`OPEN_SET_PRIORS`), by the same placement as the 27 task categories, to measure whether
an agent's uncertainty rejects what it does not know.
"""

from __future__ import annotations

import math

from evar.task import OPEN_SET_CATEGORIES
from evar.world.scene.objects.parts import Parts, Shape, quat_axis_angle


def build_piano(p: Parts) -> Shape:
    """Upright piano: a tall case with a keyboard shelf, white and black keys, a bench-less
    front and a lid; or a low digital piano on legs."""
    case = p.mat("wood") if p.rng.random() < 0.6 else p.mat("dark_metal")
    width = p.uniform(1.2, 1.55)
    hx = width / 2
    if p.rng.random() < 0.7:
        depth, height = p.uniform(0.5, 0.62), p.uniform(1.1, 1.3)
        hy = depth / 2
        p.box((0, -0.1, height / 2), (hx, hy - 0.1, height / 2), case)
        p.box((0, hy - 0.17, 0.7), (hx, 0.17, 0.03), case)  # keyboard shelf
        for side in (-1, 1):
            p.box((side * (hx - 0.03), 0.05, 0.35), (0.03, hy - 0.05, 0.35), case)
        keys_z, keys_y, variant = 0.745, hy - 0.12, "upright"
    else:
        hy, height = 0.17, 0.78
        p.box((0, 0, 0.74), (hx, hy, 0.04), case)
        p.legs(hx, hy, 0.7, case, radius=0.02, round_legs=False)
        keys_z, keys_y, variant = 0.785, 0.05, "digital"
    p.box((0, keys_y, keys_z), (hx - 0.06, 0.08, 0.012), p.mat("ceramic"),
          rgba=(0.95, 0.95, 0.92, 1))
    for k in range(int((width - 0.12) / 0.055)):
        if k % 7 in (2, 6):
            continue
        x = -hx + 0.09 + k * 0.055
        p.box((x, keys_y - 0.02, keys_z + 0.016), (0.012, 0.05, 0.01), p.mat("dark_metal"),
              rgba=(0.05, 0.05, 0.05, 1))
    return Shape((hx, hy), height, variant=variant, mount="floor_wall")


def build_bicycle(p: Parts) -> Shape:
    """Bicycle standing on its wheels: two rims with tyres, a diamond frame, saddle and
    handlebar, seen side-on."""
    wheel_r = p.uniform(0.3, 0.36)
    base = p.uniform(0.95, 1.1)
    frame = p.mat("metal") if p.rng.random() < 0.4 else p.mat("plastic")
    tyre = p.mat("rubber")
    for x in (-base / 2, base / 2):
        for k in range(16):  # a tyre as a ring of short capsules
            angle = 360 * k / 16
            quat = quat_axis_angle("y", -angle)
            cx = x + wheel_r * math.cos(math.radians(angle))
            cz = wheel_r + wheel_r * math.sin(math.radians(angle))
            p.capsule((cx, 0, cz), 0.018, wheel_r * math.pi / 16, tyre, quat=quat)
        p.cylinder((x, 0, wheel_r), 0.04, 0.03, frame, axis="y")
    top = wheel_r + p.uniform(0.45, 0.6)
    seat_x, head_x = -base * 0.18, base * 0.32
    _bar(p, (-base / 2, wheel_r), (seat_x, top), frame)
    _bar(p, (seat_x, top), (0.0, wheel_r * 0.9), frame)
    _bar(p, (0.0, wheel_r * 0.9), (head_x, top - 0.02), frame)
    _bar(p, (seat_x, top - 0.04), (head_x, top - 0.02), frame)
    _bar(p, (head_x, top - 0.02), (base / 2, wheel_r), frame)
    _bar(p, (-base / 2, wheel_r), (0.0, wheel_r * 0.9), frame)
    p.box((seat_x, 0, top + 0.06), (0.12, 0.07, 0.025), p.mat("leather"))
    p.cylinder((head_x, 0, top + 0.1), 0.015, 0.26, p.mat("dark_metal"), axis="y")
    return Shape((base / 2 + wheel_r, 0.3), top + 0.15, variant="bicycle")


def _bar(p: Parts, a: tuple[float, float], b: tuple[float, float], material: str) -> None:
    """A tube in the x-z plane from ``a`` to ``b``."""
    (ax, az), (bx, bz) = a, b
    length = math.hypot(bx - ax, bz - az)
    pitch = math.degrees(math.atan2(bx - ax, bz - az))
    p.capsule(((ax + bx) / 2, 0, (az + bz) / 2), 0.017, length / 2, material,
              quat=quat_axis_angle("y", pitch))


def build_guitar(p: Parts) -> Shape:
    """Guitar upright on a floor stand: a waisted body (two ellipsoids), a sound hole, a
    long neck and a head."""
    body = p.mat("wood") if p.rng.random() < 0.7 else p.mat("plastic")
    stand = p.mat("dark_metal")
    base = p.uniform(0.12, 0.18)
    lower_r, upper_r = p.uniform(0.17, 0.21), p.uniform(0.13, 0.16)
    lower_z = base + lower_r
    upper_z = lower_z + lower_r + upper_r * 0.6
    p.ellipsoid((0, 0.1, lower_z), (lower_r, 0.05, lower_r), body)
    p.ellipsoid((0, 0.1, upper_z), (upper_r, 0.05, upper_r), body)
    p.cylinder((0, 0.151, upper_z - upper_r * 0.45), 0.045, 0.002, p.mat("dark_metal"),
               axis="y", rgba=(0.05, 0.04, 0.03, 1))
    neck = p.uniform(0.42, 0.5)
    top = upper_z + upper_r
    p.box((0, 0.1, top + neck / 2), (0.025, 0.02, neck / 2), p.mat("wood"))
    p.box((0, 0.1, top + neck + 0.08), (0.04, 0.018, 0.08), body)
    for side in (-1, 1):
        p.box((side * 0.12, 0.0, base / 2), (0.015, 0.12, base / 2), stand)
    return Shape((0.24, 0.18), top + neck + 0.16, variant="guitar", mount="floor_wall")


def build_ladder(p: Parts) -> Shape:
    """Step ladder: two splayed pairs of rails with flat treads, metal or wood."""
    material = p.mat("metal") if p.rng.random() < 0.6 else p.mat("wood")
    height = p.uniform(1.1, 1.7)
    half_w = p.uniform(0.2, 0.26)
    splay = p.uniform(8, 14)
    offset = math.tan(math.radians(splay)) * height / 2
    for side in (-1, 1):
        for front in (-1, 1):
            p.box((side * half_w, front * offset / 2, height / 2), (0.02, 0.012, height / 2),
                  material, quat=quat_axis_angle("x", -front * splay))
    steps = int(height / 0.28)
    for k in range(1, steps + 1):
        z = k * height / (steps + 1)
        y = offset / 2 * (1 - z / height) * 2 - offset / 2
        p.box((0, y + 0.02, z), (half_w, 0.06, 0.012), material)
    p.box((0, 0, height + 0.015), (half_w + 0.02, 0.1, 0.015), p.mat("plastic"))
    return Shape((half_w + 0.03, offset + 0.1), height + 0.03, variant="step_ladder")


def build_suitcase(p: Parts) -> Shape:
    """Suitcase standing on end: a rounded shell with ribs, wheels and a pulled-out or
    folded telescopic handle."""
    shell = p.mat("plastic") if p.rng.random() < 0.6 else p.mat("fabric")
    hx, hy, height = p.uniform(0.2, 0.28), p.uniform(0.11, 0.16), p.uniform(0.5, 0.75)
    p.box((0, 0, 0.05 + height / 2), (hx, hy, height / 2), shell)
    for k in (-1, 0, 1):
        p.box((k * hx * 0.6, hy + 0.004, 0.05 + height / 2), (0.012, 0.006, height / 2 - 0.02),
              shell)
    for side in (-1, 1):
        p.cylinder((side * (hx - 0.04), -hy + 0.04, 0.03), 0.03, 0.012, p.mat("rubber"),
                   axis="x")
    handle = p.uniform(0.02, 0.4)
    for side in (-1, 1):
        p.cylinder((side * 0.08, -hy + 0.02, 0.05 + height + handle / 2), 0.008, handle / 2 +
                   0.01, p.mat("dark_metal"))
    p.box((0, -hy + 0.02, 0.05 + height + handle + 0.01), (0.1, 0.015, 0.012),
          p.mat("dark_metal"))
    return Shape((hx, hy), 0.05 + height + handle + 0.03, variant="upright")


def build_globe(p: Parts) -> Shape:
    """Floor globe: a blue-and-green sphere in a tilted meridian ring on a turned stand."""
    radius = p.uniform(0.16, 0.26)
    stand = p.mat("wood") if p.rng.random() < 0.6 else p.mat("metal")
    leg = p.uniform(0.45, 0.7)
    p.cylinder((0, 0, 0.015), radius * 0.8, 0.015, stand)
    p.cylinder((0, 0, leg / 2), 0.025, leg / 2, stand)
    centre = leg + radius + 0.03
    p.ellipsoid((0, 0, centre), (radius, radius, radius), p.mat("ceramic"),
                rgba=(0.25, 0.45, 0.8, 1))  # the sea
    for k in range(3):  # continents: flattened patches just proud of the sphere
        angle = math.radians(120 * k + p.uniform(-30, 30))
        lift = p.uniform(-0.4, 0.5) * radius
        p.ellipsoid((radius * 0.55 * math.cos(angle), radius * 0.55 * math.sin(angle),
                     centre + lift), (radius * 0.5, radius * 0.5, radius * 0.45),
                    p.mat("plastic"), rgba=(0.3, 0.55, 0.25, 1))
    for k in range(12):
        angle = 360 * k / 12
        x = (radius + 0.02) * math.cos(math.radians(angle))
        z = centre + (radius + 0.02) * math.sin(math.radians(angle))
        p.capsule((x, 0, z), 0.008, (radius + 0.02) * math.pi / 12, stand,
                  quat=quat_axis_angle("y", -angle))
    return Shape((radius + 0.05, radius + 0.05), centre + radius + 0.05, variant="floor_globe")


OPEN_SET_BUILDERS = {"piano": build_piano, "bicycle": build_bicycle, "guitar": build_guitar,
                     "ladder": build_ladder, "suitcase": build_suitcase, "globe": build_globe}
"""The open-set categories, none of them a task category."""
assert tuple(OPEN_SET_BUILDERS) == OPEN_SET_CATEGORIES, "builders must follow the task's list"

OPEN_SET_PRIORS: dict[str, dict[str, float]] = {
    "piano": {"living_room": 0.35, "office": 0.15, "hallway": 0.1},
    "bicycle": {"hallway": 0.35, "gym": 0.3, "living_room": 0.1, "office": 0.1},
    "guitar": {"bedroom": 0.3, "living_room": 0.25, "office": 0.15},
    "ladder": {"kitchen": 0.15, "hallway": 0.2, "office": 0.1, "bathroom": 0.05},
    "suitcase": {"bedroom": 0.4, "hallway": 0.3},
    "globe": {"office": 0.35, "living_room": 0.15, "bedroom": 0.1},
}
"""Poisson mean count per room kind, as :data:`evar.world.scene.priors.ROOM_PRIORS`."""
