import os

import pytest

from gaits.errors import HexaplanError
from planner.output import write_files


def test_all_or_nothing(tmp_path):
    out = tmp_path / "out"
    write_files(out, {"a.txt": b"1", "b.txt": b"2"})
    assert sorted(p.name for p in out.iterdir()) == ["a.txt", "b.txt"]
    # A second write whose last file cannot be created changes nothing.
    (out / "c.txt").mkdir()
    with pytest.raises(HexaplanError, match="is a folder"):
        write_files(out, {"a.txt": b"new", "b.txt": b"new", "c.txt": b"new"})
    assert (out / "a.txt").read_bytes() == b"1" and (out / "b.txt").read_bytes() == b"2"
    assert not [p for p in out.iterdir() if p.name.endswith(".tmp")]


def test_unwritable_folder_is_one_line_error(tmp_path):
    blocker = tmp_path / "file"
    blocker.write_text("x")
    with pytest.raises(HexaplanError, match="cannot create the output folder"):
        write_files(blocker / "sub", {"a": b"1"})


def test_files_get_normal_permissions(tmp_path):
    write_files(tmp_path, {"a": b"1"})
    mode = os.stat(tmp_path / "a").st_mode & 0o777
    assert mode & 0o044 == 0o044  # readable by group and others, like any new file
