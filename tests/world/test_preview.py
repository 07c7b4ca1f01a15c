import json

from PIL import Image

from evar.cli.main import main


def test_preview_writes_three_pngs(tmp_path, capsys):
    assert main(["world", "preview", "--out", str(tmp_path), "--variants", "1"]) == 0
    for name in ("categories.png", "apartment_map.png", "views.png"):
        with Image.open(tmp_path / name) as image:
            assert image.width > 300 and image.height > 200
    with Image.open(tmp_path / "categories.png") as sheet:
        assert sheet.height == 27 * 128  # one row per category


def test_bench_world_json(tmp_path, capsys):
    out = tmp_path / "world.json"
    assert main(["bench", "world", "--frames", "20", "--apartments", "1", "--height", "64",
                 "--width", "80", "--json", str(out)]) == 0
    result = json.loads(out.read_text())
    for key in ("render_fps", "render_ceiling_per_s", "height", "width", "build_seconds_mean"):
        assert key in result
    assert result["height"] == 64 and result["render_fps"] > 0
    assert result["ratio_to_ceiling"] == result["render_fps"] / result["render_ceiling_per_s"]
