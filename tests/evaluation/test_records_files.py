import json

import numpy as np
import pytest

from evar.errors import DataFileError
from evar.evaluation.rollout import Records, evaluation_records, row_records

T, K = 10, 27


def _records(ids: list[str], label: int) -> Records:
    n = len(ids)
    belief = np.zeros((n, T, K), np.float32)
    belief[:, :, label] = 0.5
    return Records(episode_ids=np.array(ids), belief=belief,
                   uncertainty=np.full((n, T), 0.5, np.float32),
                   visible=np.ones((n, T), bool), pixels=np.zeros((n, T), np.int32),
                   distance=np.ones((n, T), np.float32),
                   actions=np.zeros((n, T - 1), np.int8), labels=np.full(n, label),
                   difficulty=np.zeros(n, np.int64))


def _evaluation(tmp_path, agents: list[str]):
    """An eval JSON whose rows (two fusion rules per agent) point at two chunks each."""
    rows = []
    for index, agent in enumerate(agents):
        files = []
        for chunk in range(2):
            path = tmp_path / f"{agent}-s0-c{chunk:04d}-r0.npz"
            _records([f"{agent}-{chunk}a", f"{agent}-{chunk}b"], label=index).save(path)
            files.append(str(path))
        rows += [{"agent": agent, "recognizer": "evidential", "fusion": rule,
                  "records_files": files} for rule in ("ds", "average")]
    path = tmp_path / "eval.json"
    path.write_text(json.dumps(rows))
    return path, rows


def test_row_records_concatenates_the_chunks_in_order(tmp_path):
    _, rows = _evaluation(tmp_path, ["fixation"])
    records = row_records(rows[0])
    assert list(records.episode_ids) == ["fixation-0a", "fixation-0b", "fixation-1a",
                                         "fixation-1b"]
    assert records.belief.shape == (4, T, K)


def test_evaluation_records_picks_the_named_agent(tmp_path):
    path, _ = _evaluation(tmp_path, ["single-view", "fixation"])
    agent, records = evaluation_records(path, recognizer="evidential", agent="fixation")
    assert agent == "fixation"
    assert records.labels.tolist() == [1, 1, 1, 1]


def test_evaluation_records_needs_one_agent(tmp_path):
    path, _ = _evaluation(tmp_path, ["single-view", "fixation"])
    with pytest.raises(DataFileError, match=r"found \['fixation', 'single-view'\]"):
        evaluation_records(path, recognizer="evidential")
    with pytest.raises(DataFileError, match="found none"):
        evaluation_records(path, recognizer="softmax", agent="fixation")


def test_evaluation_records_names_a_bad_or_incomplete_file(tmp_path):
    bad = tmp_path / "bad.json"
    bad.write_text("[{")
    with pytest.raises(DataFileError, match="not an evar eval JSON file"):
        evaluation_records(bad, recognizer="evidential")
    path, _ = _evaluation(tmp_path, ["fixation"])
    (tmp_path / "fixation-s0-c0001-r0.npz").unlink()
    with pytest.raises(DataFileError, match="c0001"):
        evaluation_records(path, recognizer="evidential")


def test_a_row_without_records_files_is_a_data_error(tmp_path):
    _, rows = _evaluation(tmp_path, ["fixation"])
    with pytest.raises(DataFileError, match="names no records files"):
        row_records({**rows[0], "records_files": []})
