import pytest

from evar.world import Renderer, build_apartment


@pytest.fixture(scope="session")
def apartment():
    return build_apartment(1, "train")


@pytest.fixture(scope="session")
def renderer(apartment):
    r = Renderer(apartment, 128, 160)
    yield r
    r.close()
