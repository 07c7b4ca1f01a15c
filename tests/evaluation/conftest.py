import pytest
import torch

from evar.recognition.checkpoint import save_checkpoint
from evar.recognition.model import build_recognizer
from evar.world.episodes.records import save_episodes
from evar.world.episodes.sampling import make_episodes


@pytest.fixture(scope="session")
def tiny(tmp_path_factory):
    root = tmp_path_factory.mktemp("eval")
    torch.manual_seed(0)
    checkpoint = save_checkpoint(root / "tiny.safetensors", build_recognizer().eval(),
                                 resolution=(64, 80))
    episodes = root / "val.json.gz"
    save_episodes(episodes, make_episodes("val", count=4, apartments=1, seed=2,
                                          progress=False))
    return root, checkpoint, episodes


