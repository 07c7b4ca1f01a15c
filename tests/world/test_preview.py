from PIL import Image

from evar.cli.main import main


def test_preview_writes_three_pngs(tmp_path, capsys):
    assert main(["world", "preview", "--out", str(tmp_path), "--variants", "1"]) == 0
    for name in ("categories.png", "apartment_map.png", "views.png"):
        with Image.open(tmp_path / name) as image:
            assert image.width > 300 and image.height > 200
    with Image.open(tmp_path / "categories.png") as sheet:
        assert sheet.height == 27 * 128  # one row per category
