import gzip
import json
import math
import re

import numpy as np
import pytest

from evar.cli.main import main
from evar.errors import ConfigError, DataFileError
from evar.task import difficulty_level, difficulty_score
from evar.world.episodes.records import (
    episode_from_record,
    load_episodes,
    quaternion_to_yaw,
    save_episodes,
    yaw_to_quaternion,
)
from evar.world.episodes.sampling import make_episodes, target_distance
from evar.world.sim.kinematics import AgentConfig
from evar.world.sim.render import Renderer

SHOWER = {  # the paper's released sample record (docs/WORLD.md), misspelling kept
    "episode_id": "0", "scene_id": "mp3d/2t7WUuJeko7/2t7WUuJeko7.glb",
    "start_position": [1.0, 0.1, -2.0], "start_rotation": [0.0, 0.38268, 0.0, 0.92388],
    "target_categrory": "shower", "target_id": 42, "target_center": [3.0, 1.2, -4.5],
    "euclidean_distance": 3.718, "unocc_percent": 0.602, "vis_percent": 0.146,
    "difficulty": 2, "obs_pixels_unocc": 3352, "obs_pixels_vis_all": 5566,
    "obs_pixels_all": 22905,
}


@pytest.fixture(scope="module")
def sampled():
    return make_episodes("val", count=12, apartments=2, seed=3, progress=False)


def test_difficulty_formula_on_the_paper_sample():
    score = difficulty_score(0.146, 3.718, 3352)
    # 0.2 * 0.146 + 0.2 * (1 - 0.718 / 3) + 0.6 * 3352 / 102400 = 0.20098
    assert score == pytest.approx(0.0292 + 0.2 * (1 - 0.718 / 3) + 0.6 * 3352 / 102400)
    assert score == pytest.approx(0.20, abs=0.005)
    assert difficulty_level(score) == 2
    assert [difficulty_level(s) for s in (0.661, 0.66, 0.33, 0.329)] == [0, 1, 1, 2]


def test_released_reader_accepts_both_spellings(tmp_path):
    correct = dict(SHOWER, episode_id="1")
    correct["target_category"] = correct.pop("target_categrory")
    path = tmp_path / "2t7WUuJeko7.json"
    path.write_text(json.dumps({"episodes": [SHOWER, correct]}))
    first, second = load_episodes(path)
    assert first.target_category == second.target_category == "shower"
    assert first.difficulty == 2 and first.obs_pixels_all == 22905
    assert first.difficulty_score == pytest.approx(difficulty_score(0.146, 3.718, 3352))
    # Habitat y-up [x, y, z] -> ours (x, -z, y)
    assert first.start_position == (1.0, 2.0, 0.1) and first.target_center == (3.0, 4.5, 1.2)
    assert first.to_record()["target_category"] == "shower"
    assert "target_categrory" not in first.to_record()


@pytest.mark.parametrize("yaw", [0.0, 1.0, -2.5, math.pi / 2])
def test_rotation_round_trip(yaw):
    assert quaternion_to_yaw(yaw_to_quaternion(yaw)) == pytest.approx(yaw)


def test_sampled_episodes_satisfy_the_rules(sampled):
    assert len(sampled) == 12
    for e in sampled:
        assert 3.0 <= e.euclidean_distance <= 6.0
        assert e.obs_pixels_unocc >= 300
        assert e.obs_pixels_unocc <= e.obs_pixels_vis_all <= e.obs_pixels_all
        assert e.unocc_percent == pytest.approx(e.obs_pixels_unocc / e.obs_pixels_vis_all)
        assert e.vis_percent == pytest.approx(e.obs_pixels_unocc / e.obs_pixels_all)
        assert e.difficulty == difficulty_level(difficulty_score(
            e.vis_percent, e.euclidean_distance, e.obs_pixels_unocc))
        assert e.reference_resolution == (640, 800)


def test_recorded_pixels_agree_with_a_rerender(sampled):
    from evar.world import AgentPose, build_apartment

    e = sampled[0]
    apartment = build_apartment(e.apartment_seed, e.split)
    renderer = Renderer(apartment, 640, 800)
    pose = AgentPose(e.start_position[0], e.start_position[1], e.start_yaw,
                     math.radians(e.start_tilt_deg))
    renderer.set_target(e.target_id)
    mask = renderer.render(pose, target_mask=True).target_mask
    assert abs(int(mask.sum()) - e.obs_pixels_unocc) <= max(3, 0.002 * e.obs_pixels_unocc)
    assert int(renderer.render_target_alone(pose).sum()) == e.obs_pixels_vis_all
    assert int(renderer.render_target_alone(pose, enlarged=True).sum()) == e.obs_pixels_all
    target = apartment.objects[e.target_id]
    assert target.category == e.target_category
    assert target_distance(pose.x, pose.y, target.center) == pytest.approx(e.euclidean_distance)
    renderer.close()


def test_sampling_is_deterministic_and_independent_of_workers(sampled):
    again = make_episodes("val", count=12, apartments=2, seed=3, workers=2, progress=False)
    assert [e.to_record() for e in again] == [e.to_record() for e in sampled]


def test_file_round_trip_and_reproducible_bytes(tmp_path, sampled):
    a, b = tmp_path / "a.json.gz", tmp_path / "b.json.gz"
    save_episodes(a, sampled, {"seed": 3})
    save_episodes(b, sampled, {"seed": 3})
    assert a.read_bytes() == b.read_bytes()
    loaded = load_episodes(a)
    for x, y in zip(loaded, sampled, strict=True):
        assert x.episode_id == y.episode_id and x.target_id == y.target_id
        assert np.allclose(x.start_position, y.start_position)
        assert x.start_yaw == pytest.approx(y.start_yaw)
        assert x.start_tilt_deg == y.start_tilt_deg


def test_start_tilts_are_drawn_from_the_body_and_read_as_level_when_absent(sampled):
    assert {e.start_tilt_deg for e in sampled} <= {-10.0, 0.0}
    level = make_episodes("val", count=4, apartments=1, seed=3, progress=False,
                          agent=AgentConfig(start_tilts_deg=(0.0,)))
    assert {e.start_tilt_deg for e in level} == {0.0}
    record = sampled[0].to_record()
    assert record["start_tilt_deg"] == sampled[0].start_tilt_deg
    del record["start_tilt_deg"]
    assert episode_from_record(record).start_tilt_deg == 0.0
    with pytest.raises(DataFileError, match="start_tilt_deg"):
        episode_from_record(dict(sampled[0].to_record(), start_tilt_deg="down"))
    assert episode_from_record(SHOWER).start_tilt_deg == 0.0


def test_start_tilts_must_lie_within_the_tilt_bound():
    with pytest.raises(ConfigError, match="start_tilts_deg"):
        AgentConfig(start_tilts_deg=(-40.0,))
    with pytest.raises(ConfigError, match="start_tilts_deg"):
        AgentConfig(start_tilts_deg=())


def test_bad_files_name_the_file_and_field(tmp_path, sampled):
    good = tmp_path / "good.json.gz"
    save_episodes(good, sampled)
    truncated = tmp_path / "truncated.json.gz"
    truncated.write_bytes(good.read_bytes()[:200])
    with pytest.raises(DataFileError, match=r"truncated\.json\.gz: truncated or corrupt gzip"):
        load_episodes(truncated)
    with pytest.raises(DataFileError, match="does not exist"):
        load_episodes(tmp_path / "missing.json.gz")
    with pytest.raises(DataFileError, match=r"tset: episodes file does not exist \(nor a "
                                            r"split: train, val, test"):
        load_episodes("tset")  # a mistyped split name
    record = sampled[0].to_record()
    del record["vis_percent"]
    missing = tmp_path / "missing_field.json.gz"
    missing.write_bytes(gzip.compress(json.dumps({"episodes": [record]}).encode()))
    with pytest.raises(DataFileError, match=r"missing_field.json.gz: episode 0 .*'vis_percent'"):
        load_episodes(missing)
    with pytest.raises(DataFileError, match="unknown target_category 'lamp'"):
        episode_from_record(dict(SHOWER, target_categrory="lamp"))
    with pytest.raises(DataFileError, match="difficulty"):
        episode_from_record(dict(SHOWER, difficulty=3))
    other_level = (sampled[0].difficulty + 1) % 3
    with pytest.raises(DataFileError, match=f"difficulty {other_level} contradicts "
                                            "difficulty_score"):
        episode_from_record(sampled[0].to_record() | {"difficulty": other_level})


@pytest.mark.parametrize("change,message", [
    ({"target_id": "abc"}, "'target_id' = 'abc' is not an integer >= 0"),
    ({"target_id": 31.9}, "'target_id' = 31.9 is not an integer"),
    ({"target_id": True}, "is not an integer"),
    ({"episode_id": None}, "'episode_id' = None is not a non-empty string"),
    ({"episode_id": ""}, "is not a non-empty string"),
    ({"start_position": [1e300, 0.0, 0.0]}, "'start_position' must be a list of 3 numbers"),
    ({"euclidean_distance": 9.5}, "contradicts its positions"),
    ({"apartment_seed": 2.5}, "'apartment_seed' = 2.5 is not an integer"),
    ({"difficulty_score": None}, "'difficulty_score' = None is not a number"),
    ({"difficulty_score": float("nan")}, "'difficulty_score' = nan is not a number"),
    ({"start_rotation": [0.0, 0.0, 0.0, 0.0]}, "is not a unit quaternion [0, y, 0, w]"),
    ({"start_rotation": [0.7071068, 0.0, 0.0, 0.7071068]}, "about the vertical axis"),
    ({"obs_pixels_all": 12.9}, "'obs_pixels_all' = 12.9 is not a whole number of pixels"),
    ({"obs_pixels_unocc": 10**8}, "obs_pixels_unocc <= obs_pixels_vis_all <= obs_pixels_all"),
    ({"difficulty_score": 0.1}, "difficulty_score 0.1 contradicts its fields"),
    ({"split": "bogus"}, "split 'bogus' is not one of train, val"),
    ({"reference_resolution": [-5, 0.5]}, "reference_resolution must be two whole numbers"),
    ({"generator": 4}, "'generator' = 4 is not a string"),
])
def test_invalid_fields_are_refused_not_coerced(sampled, change, message):
    assert episode_from_record(sampled[0].to_record(), "ep") == sampled[0]  # as it was made
    record = sampled[0].to_record() | change
    with pytest.raises(DataFileError, match=re.escape(message)):
        episode_from_record(record, "ep")


def test_cli_errors_are_one_line(tmp_path, capsys):
    bad = tmp_path / "bad.json.gz"
    bad.write_bytes(b"\x1f\x8b\x08\x00garbage")
    assert main(["episodes", "stats", str(bad)]) == 2
    err = capsys.readouterr().err
    assert err.startswith("evar: error:") and err.count("\n") == 1 and "bad.json.gz" in err


def test_cli_make_and_stats(tmp_path, capsys):
    out = tmp_path / "val.json.gz"
    assert main(["episodes", "make", "--split", "val", "--count", "4", "--apartments", "1",
                 "--workers", "1", "--out", str(out)]) == 0
    assert len(load_episodes(out)) == 4
    assert main(["episodes", "stats", str(out), "--json", str(tmp_path / "s.json")]) == 0
    stats = json.loads((tmp_path / "s.json").read_text())
    assert stats["episodes"] == 4 and sum(stats["by_difficulty"].values()) == 4
    assert "paper %" in capsys.readouterr().out
    assert main(["episodes", "stats", "val"]) == 0  # a split name: the shipped file
    assert "1000 episodes in 50 apartments" in capsys.readouterr().out


def test_stats_split_difficulty_by_start_tilt(sampled):
    from dataclasses import replace

    from evar.world.episodes.stats import episode_stats, format_stats

    base = sampled[0]
    made = [replace(base, episode_id=str(k), start_tilt_deg=tilt, difficulty=level)
            for k, (tilt, level) in enumerate([(0.0, 0), (0.0, 2), (-10.0, 2), (-10.0, 1),
                                               (-10.0, 2)])]
    stats = episode_stats(made)
    assert stats["by_start_tilt"] == {"-10": {"easy": 0, "moderate": 1, "hard": 2},
                                      "0": {"easy": 1, "moderate": 0, "hard": 1}}
    assert "-10                     3   0 / 33 / 67" in format_stats(stats)


def _same_record(a: object, b: object) -> bool:
    """Equal records, floats compared to 1e-9 relative (sampling on another CPU may round a
    quaternion's last digit differently)."""
    if isinstance(a, float) and isinstance(b, float):
        return math.isclose(a, b, rel_tol=1e-9, abs_tol=1e-12)
    if isinstance(a, dict) and isinstance(b, dict):
        return a.keys() == b.keys() and all(_same_record(a[k], b[k]) for k in a)
    if isinstance(a, list | tuple) and isinstance(b, list | tuple):
        return len(a) == len(b) and all(_same_record(x, y) for x, y in zip(a, b, strict=True))
    return a == b


def test_same_record_tolerates_rounding_only():
    assert _same_record({"q": [0.0, -0.6740071982561733]}, {"q": [0.0, -0.6740071982561732]})
    assert not _same_record({"q": [0.0, -0.674]}, {"q": [0.0, -0.675]})
    assert not _same_record({"id": "a"}, {"id": "b"})


def test_shipped_splits_are_reproducible_from_their_seeds():
    from collections import Counter
    from pathlib import Path

    from evar.world.episodes.sampling import sample_apartment_episodes

    root = Path(__file__).resolve().parents[2] / "data" / "episodes"
    for split, per_apartment, natural in (("test", 30, 2700), ("val", 20, 1000),
                                          ("val-shift", 20, 1000)):
        shipped = load_episodes(root / f"{split}.json.gz")
        assert sum("-t" not in e.episode_id for e in shipped) == natural
        again = sample_apartment_episodes(split, 1, per_apartment, seed=0)
        first = [e for e in shipped if e.apartment_seed == 1 and "-t" not in e.episode_id]
        assert len(again) == len(first)
        for a, b in zip(again, first, strict=True):  # floats to rounding: CPUs differ in ulps
            assert _same_record(a.to_record(), b.to_record()), a.episode_id
    counts = Counter(e.target_category for e in load_episodes(root / "test.json.gz"))
    assert min(counts.values()) >= 40 and len(counts) == 27  # the test split's floor


def test_category_floor_tops_up_short_categories_only(capsys):
    from collections import Counter

    natural = make_episodes("val", count=4, apartments=1, seed=3, progress=False)
    floored = make_episodes("val", count=4, apartments=1, seed=3, category_floor=2,
                            progress=False)
    # two apartments cannot hold every category: the ones still short are named
    warned = capsys.readouterr().err
    assert "val: the category floor of 2 was not reached in 2 apartments for " in warned
    assert [e for e in floored if "-t" not in e.episode_id] == natural  # untouched
    extra = [e for e in floored if "-t" in e.episode_id]
    assert extra, "apartments 0-1 have categories short of 2 episodes"
    before, after = Counter(e.target_category for e in natural), Counter(
        e.target_category for e in floored)
    for category, count in after.items():
        assert count <= max(before[category], 2)  # never beyond the floor
    for e in extra:  # sampled by the same rule
        assert before[e.target_category] < 2
        assert 3.0 <= e.euclidean_distance <= 6.0 and e.obs_pixels_unocc >= 300
    assert len({e.episode_id for e in floored}) == len(floored)
    named = warned.split(" for ", 1)[1]
    from evar.task import CATEGORIES

    missing = [c for c in CATEGORIES if after[c] < 2]
    assert missing and all(f"{c} ({after[c]})" in named for c in missing)


def test_open_set_objects_only_in_test_open_apartments():
    from evar.task import OPEN_SET_CATEGORIES, UNKNOWN_CLASS
    from evar.world import build_apartment

    found = set()
    for seed in range(3):
        assert not {o.category for o in build_apartment(seed, "test").objects} & set(
            OPEN_SET_CATEGORIES)
        found |= {o.category for o in build_apartment(seed, "test-open").objects}
    assert found & set(OPEN_SET_CATEGORIES)
    episodes = make_episodes("test-open", count=8, apartments=1, progress=False)
    unknown = [e for e in episodes if e.target_category in OPEN_SET_CATEGORIES]
    assert unknown and 2 * len(unknown) == len(episodes)  # as many known as unknown
    assert {e.target_category_index for e in unknown} == {UNKNOWN_CLASS}
    for e in episodes:  # sampled and scored as the test split
        assert 3.0 <= e.euclidean_distance <= 6.0 and e.obs_pixels_unocc >= 300
        assert e.difficulty == difficulty_level(difficulty_score(
            e.vis_percent, e.euclidean_distance, e.obs_pixels_unocc))
