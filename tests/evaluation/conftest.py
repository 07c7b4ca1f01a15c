import pytest

from evar.world.episodes.records import save_episodes
from evar.world.episodes.sampling import make_episodes


@pytest.fixture(scope="session")
def tiny(tmp_path_factory, tiny_recognizer):
    root = tmp_path_factory.mktemp("eval")
    episodes = root / "val.json.gz"
    save_episodes(episodes, make_episodes("val", count=4, apartments=1, seed=2,
                                          progress=False))
    return root, tiny_recognizer, episodes


