import numpy as np
import pytest

from evar.errors import ConfigError
from evar.world.scene.apartment import ApartmentConfig
from evar.world.scene.layout import ROOM_KINDS, generate_floor_plan


@pytest.mark.parametrize("seed", range(25))
def test_floor_plans_are_valid_and_connected(seed):
    plan = generate_floor_plan(np.random.default_rng(seed))
    assert 3 <= len(plan.rooms) <= 8
    assert 40 <= plan.area <= 150
    assert abs(plan.area - plan.width * plan.depth) < 1e-6  # rooms tile the outline
    assert {r.kind for r in plan.rooms} <= set(ROOM_KINDS)
    assert {"living_room", "bathroom"} <= {r.kind for r in plan.rooms}
    reached, frontier = {0}, [0]
    while frontier:
        room = frontier.pop()
        for d in plan.doorways:
            if room in d.rooms:
                other = d.rooms[1] if d.rooms[0] == room else d.rooms[0]
                if other not in reached:
                    reached.add(other)
                    frontier.append(other)
    assert reached == set(range(len(plan.rooms)))
    for d in plan.doorways:  # no wall segment crosses a doorway opening
        for w in plan.walls:
            if w.vertical == d.vertical and abs(w.line - d.line) < 1e-6:
                assert w.end <= d.center - d.width / 2 + 1e-6 or w.start >= (
                    d.center + d.width / 2 - 1e-6)


def test_room_and_area_ranges_are_respected():
    for seed in range(10):
        plan = generate_floor_plan(np.random.default_rng(seed), rooms=(3, 3), area=(40, 60))
        assert len(plan.rooms) == 3 and 40 <= plan.area <= 60


@pytest.mark.parametrize("kwargs", [{"rooms": (2, 4)}, {"rooms": (5, 9)}, {"area": (10, 60)},
                                    {"area": (100, 90)}])
def test_impossible_sizes_raise(kwargs):
    with pytest.raises(ConfigError):
        generate_floor_plan(np.random.default_rng(0), **kwargs)
    with pytest.raises(ConfigError):
        ApartmentConfig(**kwargs)
