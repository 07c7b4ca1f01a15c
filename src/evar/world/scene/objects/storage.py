"""Builders for case goods and work surfaces: table, counter, cabinet, chest_of_drawers,
furniture (shelving, wardrobes, sideboards) and appliances."""

from __future__ import annotations

from evar.world.scene.objects.parts import AISLE, Parts, Shape, Surface


def _handle(p: Parts, x: float, y: float, z: float, material: str, vertical: bool) -> None:
    half = (0.008, 0.012, 0.06) if vertical else (0.05, 0.012, 0.008)
    p.box((x, y, z), half, material)


def _top(hx: float, hy: float, h: float, inset: float = 0.05) -> list[Surface]:
    return [Surface(-hx + inset, -hy + inset, hx - inset, hy - inset, h)]


def build_table(p: Parts) -> Shape:
    """Table: a rectangular dining table, a round pedestal table, a low coffee table, an office
    desk with a drawer pedestal, or a small side table; dining and office sets in many
    sizes."""
    variant = p.choice(("dining", "dining", "round", "coffee", "desk", "side"))
    wood = p.finish(0.7)
    if variant == "round":
        r, h = p.uniform(0.35, 0.65), p.uniform(0.7, 0.77)
        p.cylinder((0, 0, h - 0.02), r, 0.02, wood)
        p.cylinder((0, 0, h / 2), 0.05, h / 2, wood)
        p.cylinder((0, 0, 0.02), r * 0.55, 0.02, wood)
        return Shape((r, r), h, _top(r * 0.65, r * 0.65, h, 0.0), variant=variant)
    if variant == "coffee":
        hx, hy, h = p.uniform(0.4, 0.7), p.uniform(0.25, 0.4), p.uniform(0.35, 0.48)
        p.box((0, 0, h - 0.025), (hx, hy, 0.025), wood if p.rng.random() < 0.6 else p.mat("glass"))
        p.legs(hx, hy, h - 0.05, wood, round_legs=False, radius=0.025)
        p.box((0, 0, 0.12), (hx - 0.05, hy - 0.05, 0.012), wood)
        return Shape((hx, hy), h, _top(hx, hy, h), variant=variant)
    if variant == "side":
        s, h = p.uniform(0.2, 0.3), p.uniform(0.5, 0.68)
        p.box((0, 0, h - 0.02), (s, s, 0.02), wood)
        p.legs(s, s, h - 0.04, wood, radius=0.015, inset=0.03)
        return Shape((s, s), h, _top(s, s, h, 0.02), variant=variant)
    if variant == "desk":
        hx, hy, h = p.uniform(0.5, 0.85), p.uniform(0.3, 0.4), p.uniform(0.72, 0.76)
        p.box((0, 0, h - 0.02), (hx, hy, 0.02), wood)
        drawers = p.finish()
        side = 1 if p.rng.random() < 0.5 else -1
        p.box((side * (hx - 0.22), 0, (h - 0.04) / 2), (0.2, hy - 0.03, (h - 0.04) / 2), drawers)
        for k in range(3):
            z = 0.12 + k * (h - 0.2) / 3
            _handle(p, side * (hx - 0.22), hy - 0.02, z + 0.1, p.mat("metal"), False)
        legs = p.mat(p.choice(("dark_metal", "metal"))) if p.rng.random() < 0.5 else wood
        p.box((-side * (hx - 0.03), 0, (h - 0.04) / 2), (0.025, hy - 0.03, (h - 0.04) / 2), legs)
        p.box((0, -hy + 0.04, h * 0.6), (hx - 0.05, 0.01, h * 0.2), wood)
        return Shape((hx, hy), h, _top(hx, hy, h), variant=variant,
                     mount="floor_wall" if p.rng.random() < 0.7 else "floor")
    hx, hy, h = p.uniform(0.5, 1.1), p.uniform(0.35, 0.55), p.uniform(0.72, 0.78)
    p.box((0, 0, h - 0.02), (hx, hy, 0.02), wood)
    legs = wood if p.rng.random() < 0.7 else p.mat("dark_metal")
    p.legs(hx, hy, h - 0.04, legs, round_legs=p.rng.random() < 0.5, radius=0.03, inset=0.06)
    p.box((0, hy - 0.07, h - 0.08), (hx - 0.07, 0.01, 0.04), legs)
    p.box((0, -hy + 0.07, h - 0.08), (hx - 0.07, 0.01, 0.04), legs)
    return Shape((hx, hy), h, _top(hx, hy, h, 0.1), variant=variant)


def _base_units(p: Parts, hx: float, hy: float, h: float, body: str, drawers: bool) -> None:
    """A run of kitchen base units on a recessed plinth: doors or drawer fronts."""
    metal = p.mat("metal")
    p.box((0, -0.02, (h - 0.04) / 2 + 0.05), (hx, hy - 0.02, (h - 0.04) / 2 - 0.05), body)
    p.box((0, -0.04, 0.05), (hx, hy - 0.05, 0.05), p.mat("rubber"))
    units = max(2, round(hx / 0.3))
    for k in range(units):
        x = -hx + (k + 0.5) * 2 * hx / units
        if not drawers:
            p.box((x, hy - 0.03, h / 2 + 0.03), (hx / units - 0.01, 0.01, h / 2 - 0.1), body)
            _handle(p, x + hx / units * 0.6, hy - 0.01, h - 0.15, metal, True)
            continue
        for row in range(3):
            z = 0.2 + row * (h - 0.3) / 3
            p.box((x, hy - 0.03, z + 0.1), (hx / units - 0.01, 0.01, (h - 0.3) / 6 - 0.01),
                  body)
            _handle(p, x, hy - 0.01, z + 0.15, metal, False)


def build_counter(p: Parts) -> Shape:
    """Kitchen counter: a run of base units with doors or drawers under a stone top, a
    free-standing kitchen island with an overhanging top, or a breakfast bar with a panelled
    front, a raised top and a foot rail."""
    variant = p.choice(("doors", "drawers", "island", "bar"))
    top, body = p.mat("stone") if p.rng.random() < 0.7 else p.mat("wood"), p.finish(0.45)
    h = p.uniform(0.86, 0.94)
    if variant == "island":
        hx, hy = p.uniform(0.6, 1.0), p.uniform(0.3, 0.45)
        _base_units(p, hx - 0.05, hy - 0.12, h - 0.04, body, p.rng.random() < 0.5)
        p.box((0, 0.0, h - 0.02), (hx, hy, 0.02), top)
        return Shape((hx, hy), h, _top(hx, hy, h), variant=variant, clearance=AISLE)
    if variant == "bar":
        hx, hy = p.uniform(0.6, 1.1), p.uniform(0.2, 0.28)
        h = p.uniform(1.0, 1.1)
        p.box((0, -0.03, (h - 0.05) / 2), (hx, hy - 0.05, (h - 0.05) / 2), body)
        n = max(2, round(hx / 0.35))
        for k in range(n):  # panels on the front
            x = -hx + (k + 0.5) * 2 * hx / n
            p.box((x, hy - 0.075, h / 2), (hx / n - 0.04, 0.008, h / 2 - 0.12), top)
        p.box((0, 0.02, h - 0.025), (hx + 0.03, hy, 0.025), top)
        p.cylinder((0, hy + 0.05, 0.2), 0.015, hx - 0.05, p.mat("metal"), axis="x")
        return Shape((hx + 0.03, hy + 0.07), h, _top(hx, hy, h), variant=variant,
                     mount="floor_wall")
    hx, hy = p.uniform(0.6, 1.4), p.uniform(0.29, 0.32)
    _base_units(p, hx, hy, h, body, variant == "drawers")
    p.box((0, 0.01, h - 0.02), (hx, hy + 0.01, 0.02), top)
    return Shape((hx, hy + 0.02), h, [Surface(-hx + 0.05, -hy + 0.05, hx - 0.05, hy, h)],
                 variant=variant, mount="floor_wall")


def _door_frame(p: Parts, x: float, y: float, z: float, hw: float, hh: float,
                material: str) -> None:
    """The stiles and rails of a glazed cabinet door in the x-z plane at depth ``y``."""
    bar = 0.03
    for dz in (-hh + bar, hh - bar):
        p.box((x, y, z + dz), (hw, 0.01, bar), material)
    for dx in (-hw + bar, hw - bar):
        p.box((x + dx, y, z), (bar, 0.01, hh), material)


def build_cabinet(p: Parts) -> Shape:
    """Cabinet: one to three hinged doors on a plinth or legs, a glass-fronted display
    cabinet, or a wall-hung cupboard; wood or white/grey paint, low to tall."""
    variant = p.choice(("doors", "doors", "display", "wall_hung"))
    hung, glass = variant == "wall_hung", variant == "display"
    doors = int(p.rng.integers(1, 4))
    on_legs = not hung and p.rng.random() < 0.4
    wood, metal = p.finish(0.5), p.mat("metal")
    hx = p.uniform(0.2, 0.32) * doors + 0.05
    hy = p.uniform(0.15, 0.2) if hung else p.uniform(0.2, 0.3)
    h = p.uniform(0.4, 0.8) if hung else p.uniform(0.6, 1.9)
    lift = p.uniform(1.3, 1.5) if hung else 0.12 if on_legs else 0.05
    y0 = hy if hung else 0.0  # wall items hang on y = 0; floor items are centred on it
    if glass:  # an open carcass behind the glass doors
        for x in (-hx + 0.01, hx - 0.01):
            p.box((x, 0, lift + h / 2), (0.01, hy, h / 2), wood)
        p.box((0, -hy + 0.01, lift + h / 2), (hx, 0.01, h / 2), wood)
        p.box((0, 0, lift + h - 0.01), (hx, hy, 0.01), wood)
    else:
        p.box((0, y0, lift + h / 2), (hx, hy, h / 2), wood)
    if on_legs:
        p.legs(hx, hy, lift, wood, radius=0.02)
    elif not hung:
        p.box((0, -0.02, lift / 2), (hx - 0.02, hy - 0.02, lift / 2), p.mat("rubber"))
    for k in range(doors):
        x = -hx + (k + 0.5) * 2 * hx / doors
        if glass:  # glazed doors: a frame round open glazing (no transparent geoms)
            _door_frame(p, x, y0 + hy + 0.008, lift + h / 2, hx / doors - 0.012, h / 2 - 0.02,
                        wood)
        else:
            p.box((x, y0 + hy + 0.008, lift + h / 2), (hx / doors - 0.012, 0.008, h / 2 - 0.02),
                  wood)
        side = 1 if k % 2 == 0 else -1
        _handle(p, x + side * (hx / doors - 0.05), y0 + hy + 0.02, lift + h * 0.5, metal, True)
    if glass:
        for z in (0.01, h / 3, 2 * h / 3):
            p.box((0, 0.0, lift + z), (hx - 0.02, hy - 0.02, 0.01), wood)
            p.box((p.uniform(-0.5, 0.5) * hx, 0, lift + z + 0.08), (hx * 0.3, hy * 0.6, 0.07),
                  p.mat("ceramic"))
    top = lift + h
    name = f"{variant}/{doors}door{'/legs' if on_legs else ''}"
    if hung:
        return Shape((hx, 2 * hy + 0.02), top, variant=name, mount="wall")
    return Shape((hx, hy + 0.02), top, _top(hx, hy, top, 0.03), variant=name, mount="floor_wall")


def build_chest_of_drawers(p: Parts) -> Shape:
    """Chest of drawers: low wide, tall narrow, or two columns; knobs or bar pulls."""
    variant = p.choice(("low", "tall", "double"))
    wood, metal = p.finish(0.6), p.mat("metal")
    hx, rows, h = {"low": (0.5, 3, 0.8), "tall": (0.3, 5, 1.2), "double": (0.6, 4, 1.0)}[variant]
    hx *= p.uniform(0.8, 1.2)
    h *= p.uniform(0.85, 1.15)
    hy = p.uniform(0.2, 0.28)
    p.box((0, 0, 0.06 + (h - 0.06) / 2), (hx, hy, (h - 0.06) / 2), wood)
    p.legs(hx, hy, 0.06, wood, radius=0.02, round_legs=False)
    columns = 2 if variant == "double" else 1
    knobs = p.rng.random() < 0.5
    drawer_h = (h - 0.1) / rows
    for c in range(columns):
        x = 0.0 if columns == 1 else (-1 + 2 * c) * hx / 2
        for r in range(rows):
            z = 0.08 + (r + 0.5) * drawer_h
            p.box((x, hy + 0.008, z), (hx / columns - 0.015, 0.008, drawer_h / 2 - 0.012), wood)
            if knobs:
                p.sphere((x, hy + 0.025, z), 0.015, metal)
            else:
                _handle(p, x, hy + 0.025, z, metal, False)
    return Shape((hx, hy + 0.03), h, _top(hx, hy, h, 0.03),
                 variant=f"{variant}/{'knobs' if knobs else 'pulls'}", mount="floor_wall")


def build_furniture(p: Parts) -> Shape:
    """Miscellaneous furniture: open shelving, a tall wardrobe, or a low sideboard on legs."""
    variant = p.choice(("shelving", "wardrobe", "sideboard"))
    wood = p.finish(0.6)
    if variant == "shelving":
        hx, hy, h = p.uniform(0.35, 0.6), p.uniform(0.15, 0.2), p.uniform(1.2, 2.0)
        for x in (-hx, hx):
            p.box((x, 0, h / 2), (0.015, hy, h / 2), wood)
        p.box((0, -hy, h / 2), (hx, 0.005, h / 2), wood)
        shelves = int(p.rng.integers(3, 6))
        for k in range(shelves + 1):
            z = 0.03 + k * (h - 0.05) / shelves
            p.box((0, 0, z), (hx, hy, 0.012), wood)
            if 0 < k < shelves and p.rng.random() < 0.7:  # books
                for b in range(int(p.rng.integers(3, 8))):
                    bx = -hx + 0.05 + b * 0.045
                    bh = p.uniform(0.1, 0.16)
                    p.box((bx, 0, z + bh / 2 + 0.012), (0.018, hy * 0.75, bh / 2), p.mat("plastic"))
        return Shape((hx + 0.015, hy), h, variant=variant, mount="floor_wall")
    if variant == "wardrobe":
        hx, hy, h = p.uniform(0.45, 0.8), p.uniform(0.28, 0.32), p.uniform(1.8, 2.1)
        p.box((0, 0, h / 2), (hx, hy, h / 2), wood)
        p.box((0, hy, 0.04), (hx, 0.01, 0.04), p.mat("rubber"))
        for x in (-hx / 2, hx / 2):
            p.box((x, hy + 0.006, h / 2 + 0.04), (hx / 2 - 0.01, 0.006, h / 2 - 0.06), wood)
        for x in (-0.04, 0.04):
            _handle(p, x, hy + 0.02, h * 0.5, p.mat("metal"), True)
        return Shape((hx, hy + 0.02), h, variant=variant, mount="floor_wall")
    hx, hy, h = p.uniform(0.6, 0.9), p.uniform(0.2, 0.25), p.uniform(0.6, 0.75)
    p.box((0, 0, 0.2 + (h - 0.2) / 2), (hx, hy, (h - 0.2) / 2), wood)
    p.legs(hx, hy, 0.2, p.mat("dark_metal"), radius=0.015, inset=0.05)
    p.box((0, hy + 0.005, 0.2 + (h - 0.2) / 2), (hx - 0.03, 0.005, (h - 0.2) / 2 - 0.03),
          p.mat("fabric"))
    return Shape((hx, hy + 0.01), h, _top(hx, hy, h, 0.03), variant=variant,
                 mount="floor_wall")


def build_appliances(p: Parts) -> Shape:
    """Appliances: a fridge, a washing machine, or an oven with a hob; white, grey or steel."""
    variant = p.choice(("fridge", "washer", "oven"))
    shell = p.mat("paint") if p.rng.random() < 0.65 else p.mat("metal")
    dark = p.mat("dark_metal")
    if variant == "fridge":
        hx, hy, h = p.uniform(0.28, 0.45), p.uniform(0.3, 0.34), p.uniform(1.4, 1.95)
        p.box((0, 0, h / 2), (hx, hy, h / 2), shell)
        split = h * p.uniform(0.55, 0.7)
        p.box((0, hy + 0.01, split / 2), (hx - 0.01, 0.01, split / 2 - 0.01), shell)
        p.box((0, hy + 0.01, (split + h) / 2), (hx - 0.01, 0.01, (h - split) / 2 - 0.01), shell)
        for z in (split - 0.25, split + 0.2):
            _handle(p, hx - 0.06, hy + 0.035, z, dark, True)
        return Shape((hx, hy + 0.04), h, variant=variant, mount="floor_wall")
    if variant == "washer":
        s, h = p.uniform(0.29, 0.31), p.uniform(0.84, 0.88)
        p.box((0, 0, h / 2), (s, s, h / 2), shell)
        p.cylinder((0, s + 0.01, h * 0.45), 0.17, 0.012, p.mat("glass"), axis="y")
        p.cylinder((0, s + 0.005, h * 0.45), 0.2, 0.006, dark, axis="y")
        p.box((0, s + 0.005, h - 0.07), (s - 0.03, 0.005, 0.04), dark)
        return Shape((s, s + 0.02), h, [Surface(-s, -s, s, s, h)], variant=variant,
                     mount="floor_wall")
    s, h = p.uniform(0.29, 0.31), p.uniform(0.86, 0.9)
    p.box((0, 0, h / 2), (s, s, h / 2), shell)
    p.box((0, s + 0.006, h * 0.42), (s - 0.04, 0.006, h * 0.25), p.mat("screen"))
    _handle(p, 0, s + 0.03, h * 0.72, p.mat("metal"), False)
    p.box((0, 0, h + 0.006), (s, s, 0.006), dark)
    for x in (-0.12, 0.12):
        for y in (-0.12, 0.12):
            p.cylinder((x, y, h + 0.014), 0.07, 0.003, p.mat("rubber"))
    return Shape((s, s + 0.03), h, variant=variant, mount="floor_wall")
