import errno
import os
import signal
import subprocess
import sys
import textwrap
import time

import pytest

import gaits.infra.output_folder as output
from gaits.infra.errors import HexaplanError
from gaits.infra.output_folder import MARKER, write_files


def _names(folder):
    return sorted(p.name for p in folder.iterdir())


def test_folder_holds_exactly_the_new_files(tmp_path):
    out = tmp_path / "out"
    write_files(out, {"a.txt": b"1", "b.txt": b"2"})
    assert _names(out) == [MARKER, "a.txt", "b.txt"]
    # A second output replaces the first whole: b.txt of the old one does not linger.
    write_files(out, {"a.txt": b"new", "c.txt": b"3"})
    assert _names(out) == [MARKER, "a.txt", "c.txt"]
    assert (out / "a.txt").read_bytes() == b"new"
    assert not [p for p in tmp_path.iterdir() if p.name != "out"]  # no sibling left


def test_foreign_files_are_refused_and_kept(tmp_path):
    out = tmp_path / "out"
    write_files(out, {"a.txt": b"1"})
    (out / "notes.md").write_text("mine")
    with pytest.raises(HexaplanError, match="'notes.md', which hexaplan did not write"):
        write_files(out, {"a.txt": b"2"})
    assert (out / "notes.md").read_text() == "mine" and (out / "a.txt").read_bytes() == b"1"
    (out / "notes.md").unlink()
    (out / "sub").mkdir()
    with pytest.raises(HexaplanError, match="holds the folder 'sub'"):
        write_files(out, {"a.txt": b"2"})


def test_a_home_like_folder_is_never_replaced(tmp_path):
    (tmp_path / ".bashrc").write_text("x")
    with pytest.raises(HexaplanError, match="did not write"):
        write_files(tmp_path, {"a": b"1"})
    assert _names(tmp_path) == [".bashrc"]


@pytest.mark.parametrize("name", ["main.h", "pins.inc", "summary.json", "walk.gif",
                                  "notes.ssc32.txt", ".draft.tmp", "frames.bin"])
def test_a_user_file_named_like_hexaplan_output_is_never_deleted(tmp_path, name):
    """Only the marker's list counts: a name that merely looks like hexaplan's is foreign."""
    out = tmp_path / "out"
    write_files(out, {"a.txt": b"1"})
    if name != "frames.bin":
        (out / name).write_text("mine")
    else:  # listed before, but this marker lists only a.txt: it is the user's now
        (out / name).write_bytes(b"mine")
    with pytest.raises(HexaplanError, match=f"'{name}', which hexaplan did not write"):
        write_files(out, {"a.txt": b"2", "frames.bin": b"\x01"})
    assert (out / name).read_bytes() == b"mine" and (out / "a.txt").read_bytes() == b"1"


@pytest.mark.parametrize("marker", [None, "not json", '{"files": ["a.txt"]}',
                                    '{"written_by": "hexaplan", "files": "a.txt"}',
                                    '[1, 2]', "[" * 100_000])
def test_a_folder_without_a_valid_marker_is_refused_whole(tmp_path, marker):
    out = tmp_path / "out"
    out.mkdir()
    for name in ("trajectory.csv", "summary.json", "a.txt"):
        (out / name).write_text("old")
    if marker is not None:
        (out / MARKER).write_text(marker)
    with pytest.raises(HexaplanError, match="no valid list of hexaplan's files"):
        write_files(out, {"a.txt": b"new"})
    assert (out / "a.txt").read_text() == "old" and (out / "summary.json").exists()


def test_a_listed_name_that_is_a_folder_or_a_fifo_is_refused(tmp_path):
    out = tmp_path / "out"
    write_files(out, {"a.txt": b"1", "b.txt": b"2"})
    (out / "b.txt").unlink()
    (out / "b.txt").mkdir()
    with pytest.raises(HexaplanError, match="holds the folder 'b.txt'"):
        write_files(out, {"a.txt": b"3"})
    (out / "b.txt").rmdir()
    os.mkfifo(out / "b.txt")
    with pytest.raises(HexaplanError, match="holds the file 'b.txt'"):
        write_files(out, {"a.txt": b"3"})
    assert (out / "a.txt").read_bytes() == b"1"


def test_a_fifo_marker_does_not_block(tmp_path):
    out = tmp_path / "out"
    out.mkdir()
    (out / "a.txt").write_text("old")
    os.mkfifo(out / MARKER)
    with pytest.raises(HexaplanError, match="no valid list"):
        write_files(out, {"a.txt": b"new"})


def test_failure_while_writing_changes_nothing_and_leaves_nothing(tmp_path, monkeypatch):
    out = tmp_path / "deep" / "er" / "out"
    real_fsync = os.fsync
    calls = {"n": 0}

    def disk_full(fd):
        calls["n"] += 1
        if calls["n"] == 2:
            raise OSError(errno.ENOSPC, "No space left on device")
        real_fsync(fd)

    monkeypatch.setattr(output.os, "fsync", disk_full)
    with pytest.raises(HexaplanError, match="No space left on device"):
        write_files(out, {"a": b"1", "b": b"2"})
    assert _names(tmp_path) == []  # not even the parent folders it made
    monkeypatch.setattr(output.os, "fsync", real_fsync)
    write_files(out, {"a": b"1"})
    calls["n"] = 0
    monkeypatch.setattr(output.os, "fsync", disk_full)
    with pytest.raises(HexaplanError):
        write_files(out, {"a": b"changed", "b": b"2"})
    assert _names(out) == [MARKER, "a"] and (out / "a").read_bytes() == b"1"
    assert _names(out.parent) == ["out"]


def test_unwritable_folder_is_one_line_error(tmp_path):
    blocker = tmp_path / "file"
    blocker.write_text("x")
    with pytest.raises(HexaplanError, match="cannot write output"):
        write_files(blocker / "sub", {"a": b"1"})
    with pytest.raises(HexaplanError, match="is a file; expected a folder"):
        write_files(blocker, {"a": b"1"})


def test_files_get_normal_permissions(tmp_path):
    write_files(tmp_path / "o", {"a": b"1"})
    assert os.stat(tmp_path / "o" / "a").st_mode & 0o044 == 0o044
    assert os.stat(tmp_path / "o").st_mode & 0o055 == 0o055


@pytest.mark.slow
def test_kill_9_at_any_instant_leaves_old_or_new_whole(tmp_path):
    """SIGKILL a writer at staggered instants: the folder is always one complete output."""
    out = tmp_path / "out"
    script = textwrap.dedent(f"""
        import sys
        from gaits.infra.output_folder import write_files
        tag = sys.argv[1].encode()
        files = {{f"f{{i}}.bin": tag * 200_000 for i in range(8)}}
        while True:
            write_files({str(out)!r}, files)
    """)
    write_files(out, {f"f{i}.bin": b"A" * 200_000 for i in range(8)})
    seen = set()
    for k in range(12):
        tag = "BC"[k % 2]
        proc = subprocess.Popen([sys.executable, "-c", script, tag])
        time.sleep(0.15 + 0.037 * k)
        proc.send_signal(signal.SIGKILL)
        proc.wait()
        files = sorted(p for p in out.iterdir() if p.name != MARKER)
        assert [p.name for p in files] == [f"f{i}.bin" for i in range(8)]
        contents = {p.read_bytes() for p in files}
        assert len(contents) == 1, "a mix of two outputs"
        (content,) = contents
        assert len(content) == 200_000 and content == content[:1] * 200_000
        seen.add(content[:1])
    assert seen & {b"B", b"C"}, "no writer finished in time; the test proved nothing"
    # The next write removes the hidden siblings the killed writers left.
    write_files(out, {"z": b"1"})
    assert _names(tmp_path) == ["out"]
