"""benchmarks/colour_decision.py: the colour stage's pre-written rule on hand-made results."""

import json
import runpy
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
MAIN = runpy.run_path(str(REPO / "benchmarks/colour_decision.py"))["main"]


def _result(path: Path, head: str, top1: float, episodes: str = "data/episodes/val.json.gz"
            ) -> Path:
    path.write_text(json.dumps({"recognizer": head, "episodes_file": episodes,
                                "top1": {"all": top1}}))
    return path


@pytest.mark.parametrize(("evidential", "softmax", "adopted"),
                         [(65.2, 66.0, True), (65.0, 66.0, False), (66.5, 63.0, False)])
def test_no_head_may_lose_more_than_a_point(tmp_path, evidential, softmax, adopted):
    shipped = [_result(tmp_path / "e.json", "evidential", 66.1),
               _result(tmp_path / "s.json", "softmax", 65.1)]
    colour = [_result(tmp_path / "ec.json", "evidential", evidential),
              _result(tmp_path / "sc.json", "softmax", softmax)]
    out = tmp_path / "decision.json"
    assert MAIN(["--shipped", *map(str, shipped), "--colour", *map(str, colour),
                 "--json", str(out)]) == 0
    decision = json.loads(out.read_text())
    assert decision["adopted"] is adopted
    assert decision["heads"]["evidential"]["change"] == pytest.approx(evidential - 66.1)


def test_mismatched_pairs_are_refused(tmp_path, capsys):
    shipped = _result(tmp_path / "e.json", "evidential", 66.1)
    other_split = _result(tmp_path / "ec.json", "evidential", 60.0, "data/episodes/test.json.gz")
    assert MAIN(["--shipped", str(shipped), "--colour", str(other_split)]) == 2
    assert "evaluated on data/episodes/val.json.gz and data/episodes/test.json.gz" in (
        capsys.readouterr().err)
    softmax = _result(tmp_path / "sc.json", "softmax", 60.0)
    assert MAIN(["--shipped", str(shipped), "--colour", str(softmax)]) == 2
    assert "heads differ" in capsys.readouterr().err
