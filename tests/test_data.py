import os
from pathlib import Path

from evar.data import portable_path, recorded_file, shipped_file


def test_shipped_files_are_recorded_by_repository_path_and_found_again(tmp_path):
    shipped = shipped_file("checkpoints/recognizer-evidential.safetensors")
    assert portable_path(shipped) == "checkpoints/recognizer-evidential.safetensors"
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    cwd = Path.cwd()
    os.chdir(elsewhere)  # another working directory: the relative path is not there
    try:
        assert recorded_file("checkpoints/recognizer-evidential.safetensors") == shipped
        mine = tmp_path / "mine.safetensors"
        mine.write_bytes(b"x")
        assert portable_path(mine) == str(mine.resolve())  # outside the repository: absolute
        assert recorded_file(portable_path(mine)) == mine.resolve()
        assert recorded_file("nowhere/lost.safetensors") == Path("nowhere/lost.safetensors")
    finally:
        os.chdir(cwd)
