import pytest

from evar.world.episodes.sampling import make_episodes


@pytest.fixture(scope="session")
def episodes():
    """Six val episodes in two apartments."""
    return make_episodes("val", count=6, apartments=2, seed=3, progress=False)
