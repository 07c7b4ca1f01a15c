import numpy as np
import pytest
import torch

from evar.agents.lookahead import candidate_scores, lookahead_labels
from evar.agents.loop import Rollout
from evar.errors import ConfigError, UnknownNameError

# Hand-made opinions over K = 3 classes, the true class 0. Fused by ds with the opinion so far
# b = (0.2, 0.2, 0.2), u = 0.4:
#   a view for class 0, b = (0.6, 0, 0), u = 0.4: numerators (0.44, 0.08, 0.08), u 0.16, mass
#     0.76, so b_0 = 0.44 / 0.76 = 0.5789 (also the top belief);
#   a confident view for class 1, b = (0, 0.9, 0), u = 0.1: (0.02, 0.56, 0.02), u 0.04, mass
#     0.64, so b_0 = 0.03125 and the top belief b_1 = 0.875;
#   a vacuous view (u = 1) leaves the opinion as it was: b_0 = 0.2 and top 0.2.
SO_FAR = ([0.2, 0.2, 0.2], 0.4)
FOR_ZERO = ([0.6, 0.0, 0.0], 0.4)
FOR_ONE = ([0.0, 0.9, 0.0], 0.1)
VACUOUS = ([0.0, 0.0, 0.0], 1.0)


def _stack(*opinions):
    return (torch.tensor([b for b, _ in opinions], dtype=torch.float64),
            torch.tensor([u for _, u in opinions], dtype=torch.float64))


def test_candidate_scores_by_hand():
    belief, u = _stack(SO_FAR)
    cb, cu = _stack(FOR_ZERO, FOR_ONE, VACUOUS, VACUOUS, VACUOUS)
    label = torch.tensor([0])
    oracle = candidate_scores(belief[0], u[0], cb, cu, label[0], "oracle")
    assert oracle.tolist() == pytest.approx([0.44 / 0.76, 0.02 / 0.64, 0.2, 0.2, 0.2])
    confident = candidate_scores(belief, u, cb[None], cu[None], label, "confident")
    assert confident[0].tolist() == pytest.approx([0.44 / 0.76, 0.56 / 0.64, 0.2, 0.2, 0.2])
    with pytest.raises(UnknownNameError, match="look-ahead objective"):
        candidate_scores(belief, u, cb[None], cu[None], label, "greedy")


def _rollout(views, previews, labels, actions):
    """A rollout of 1x1 images whose red value names an opinion in ``table``."""
    views, previews = np.array(views, np.uint8), np.array(previews, np.uint8)
    count = len(previews)
    image = lambda ids: np.repeat(ids[..., None, None, None], 3, axis=-1)  # noqa: E731
    return Rollout(episode_ids=[str(i) for i in range(count)], images=image(views),
                   boxes=np.zeros((*views.shape, 4), np.float32), masks=None,
                   visible=np.ones(views.shape, bool), pixels=np.ones(views.shape, np.int32),
                   distance=np.zeros(views.shape, np.float32),
                   poses=np.zeros((*views.shape, 4)), collided=np.zeros(views.shape, bool),
                   actions=np.array(actions, np.int8), labels=np.array(labels),
                   difficulty=np.zeros(count, np.int64), previews=image(previews),
                   preview_boxes=np.zeros((*previews.shape, 4), np.float32))


def test_labels_fuse_the_views_so_far():
    table = [SO_FAR, FOR_ZERO, FOR_ONE, VACUOUS]
    calls = []

    def recognize(images, boxes):
        calls.append(len(images))
        belief, u = _stack(*(table[i] for i in images[:, 0, 0, 0]))
        return {"belief": belief.float().numpy(), "uncertainty": u.float().numpy()}

    # step 0: from SO_FAR, class 0's view (action 3) wins for the oracle, class 1's (action 1)
    # for the confident teacher; the agent took action 0 (VACUOUS: no change), and at step 1
    # the candidates are reordered
    views = [[0, 3, 3]]
    previews = [[[3, 2, 3, 1, 3], [1, 3, 3, 3, 2]]]
    rollout = _rollout(views, previews, [0], [[0, 1]])
    assert lookahead_labels(rollout, recognize, "oracle").tolist() == [[3, 0]]
    assert lookahead_labels(rollout, recognize, "confident").tolist() == [[1, 4]]
    # the first views, then every preview (later views are previews of the actions taken)
    assert calls[:2] == [1, 10]
    # had the agent taken action 3 (class 0's view: b = (0.5789, 0.1053, 0.1053), u = 0.2105
    # so far), another class-0 view would fuse to a top belief of 0.7053 / 0.8737 = 0.807,
    # above the class-1 view's 0.2947 / 0.3842 = 0.767: the confident teacher now stays with
    # class 0
    rollout = _rollout([[0, 1, 3]], previews, [0], [[3, 1]])
    assert lookahead_labels(rollout, recognize, "confident").tolist() == [[1, 0]]
    with pytest.raises(ConfigError, match="differ from the views that followed"):
        lookahead_labels(_rollout([[0, 1, 3]], previews, [0], [[0, 4]]), recognize, "oracle")
    with pytest.raises(ConfigError, match="label"):
        lookahead_labels(_rollout(views, previews, [-1], [[0, 1]]), recognize, "oracle")
    bare = _rollout(views, previews, [0], [[0, 1]])
    bare.previews = None
    with pytest.raises(ConfigError, match="previews"):
        lookahead_labels(bare, recognize, "confident")
