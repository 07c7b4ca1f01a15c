import pytest

from evar.agents.frames import CollectConfig, collect
from evar.world.episodes.records import save_episodes
from evar.world.episodes.sampling import make_episodes

TINY = CollectConfig(shards=2, apartments_per_shard=1, episodes_per_apartment=2, height=64,
                     width=80, seed=0)


@pytest.fixture(scope="session")
def frames_dir(tmp_path_factory):
    root = tmp_path_factory.mktemp("frames")
    collect(root, TINY, progress=False)
    return root


@pytest.fixture(scope="session")
def val_file(tmp_path_factory):
    path = tmp_path_factory.mktemp("episodes") / "val.json.gz"
    save_episodes(path, make_episodes("val", count=6, apartments=1, seed=9, progress=False))
    return path
