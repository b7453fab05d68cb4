"""The planning cache: warm runs give a cold run's bytes, an edit re-plans only what it
changed, and hostile caches (truncated, flipped, another version, two writers at once, a
folder that cannot be written) never change a result."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest
from conftest import EXAMPLES

from gaits.infra.disk_cache import DiskCache, content_digest
from gaits.library.library_file import load_library
from planner.library.library_paths import library_paths
from planner.library.library_plan import time_library

#: Each of these tests takes over a second (left out by make test-fast).
pytestmark = pytest.mark.slow

LIBRARY = EXAMPLES / "library" / "moves.yaml"
#: Entries of the example library: 9 moves and 10 transitions, paths and timing each; its
#: two held poses (stand, rest); sit_down and stand_up, paths and timing each.
ENTRIES = 2 * 9 + 2 * 10 + 2 + 2 * 2
#: Entries an edit of slow_forward's cycle changes: its own two, and the two of each of
#: its transitions (forward->slow_forward, slow_forward->forward).
EDITED = 2 + 2 * 2


def _edited(tmp_path: Path) -> Path:
    (tmp_path / "library").mkdir(exist_ok=True)
    lib = tmp_path / "library" / "moves.yaml"
    text = LIBRARY.read_text().replace("../robots/", str(EXAMPLES / "robots") + "/").replace(
        "../envelopes/", f"{EXAMPLES / 'envelopes'}/")
    assert "cycle: {time_s: 1.6}" in text
    lib.write_text(text.replace("cycle: {time_s: 1.6}", "cycle: {time_s: 1.7}"))
    return lib


def _plan(path: Path, cache: DiskCache | None):
    lib = load_library(path)
    return time_library(library_paths(lib, jobs=1, cache=cache), jobs=1, cache=cache)


def _digest(plan) -> str:
    return content_digest([(n, s.angles_rad, s.next, s.frames) for n, s in plan.segments.items()],
                       dict(plan.unplanned))


def _export(out: Path, cache_home: Path, *args: str, source: Path = LIBRARY):
    env = dict(os.environ, XDG_CACHE_HOME=str(cache_home))
    return subprocess.Popen([sys.executable, "-m", "firmware_export.cli.main", "export",
                             str(source), "-o", str(out), "--target", "ssc32",
                             "--target", "maestro", *args], env=env,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def _files(folder: Path) -> dict[str, bytes]:
    return {p.name: p.read_bytes() for p in sorted(folder.iterdir())}


def test_a_warm_cache_gives_the_bytes_of_a_cold_run(tmp_path):
    home = tmp_path / "cache"
    runs = [_export(tmp_path / "cold", home)]
    runs[0].communicate(timeout=600)
    runs.append(_export(tmp_path / "warm", home))
    runs.append(_export(tmp_path / "none", home, "--no-cache"))
    for r in runs:
        r.communicate(timeout=600)
        assert r.returncode == 0
    cold, warm, none = (_files(tmp_path / n) for n in ("cold", "warm", "none"))
    assert cold == warm == none
    assert any((home / "hexaplan").rglob("*"))


def test_an_edit_replans_only_what_it_changed_and_gives_a_cold_plan(tmp_path):
    cache = DiskCache(tmp_path / "c")
    _plan(LIBRARY, cache)
    assert (cache.hits, cache.misses, cache.writes) == (0, ENTRIES, ENTRIES)
    edited = _edited(tmp_path)
    again = DiskCache(tmp_path / "c")
    warm = _plan(edited, again)
    assert (again.hits, again.misses) == (ENTRIES - EDITED, EDITED)
    assert _digest(warm) == _digest(_plan(edited, None))


def test_the_edited_library_exports_the_cold_bytes_from_a_warm_cache(tmp_path):
    home = tmp_path / "cache"
    first = _export(tmp_path / "original", home)
    first.communicate(timeout=600)
    edited = _edited(tmp_path)
    warm = _export(tmp_path / "warm", home, source=edited)
    cold = _export(tmp_path / "cold", home, "--no-cache", source=edited)
    for r in (warm, cold):
        r.communicate(timeout=600)
        assert r.returncode == 0
    assert _files(tmp_path / "warm") == _files(tmp_path / "cold")


@pytest.mark.parametrize("damage", ["truncated", "flipped", "empty", "fifo", "folder"])
def test_a_damaged_entry_is_rebuilt_not_trusted(tmp_path, damage):
    folder = tmp_path / "c"
    want = _digest(_plan(LIBRARY, DiskCache(folder)))
    entries = [p for p in folder.rglob("*") if p.is_file()]
    assert len(entries) == ENTRIES
    for p in entries:
        data = p.read_bytes()
        if damage == "truncated":
            p.write_bytes(data[:len(data) // 2])
        elif damage == "flipped":                  # one bit of the payload
            p.write_bytes(data[:-100] + bytes([data[-100] ^ 1]) + data[-99:])
        elif damage == "fifo":                     # never waited on
            p.unlink()
            os.mkfifo(p)
        elif damage == "folder":
            p.unlink()
            p.mkdir()
        else:
            p.write_bytes(b"")
    cache = DiskCache(folder)
    assert _digest(_plan(LIBRARY, cache)) == want
    rewritten = 0 if damage == "folder" else ENTRIES      # a folder is not replaced
    assert (cache.hits, cache.misses, cache.writes) == (0, ENTRIES, rewritten)
    healed = DiskCache(folder)
    assert _digest(_plan(LIBRARY, healed)) == want
    assert healed.hits == rewritten


def test_an_entry_of_another_version_is_not_found(tmp_path):
    _plan(LIBRARY, DiskCache(tmp_path / "c", version="0.0.1+other"))
    cache = DiskCache(tmp_path / "c")
    _plan(LIBRARY, cache)
    assert cache.hits == 0 and cache.misses == ENTRIES


def test_two_processes_writing_at_once_leave_whole_entries(tmp_path):
    home = tmp_path / "cache"
    runs = [_export(tmp_path / f"out{k}", home) for k in range(2)]
    for r in runs:
        r.communicate(timeout=600)
        assert r.returncode == 0
    assert _files(tmp_path / "out0") == _files(tmp_path / "out1")
    cache = DiskCache(home / "hexaplan")
    _plan(LIBRARY, cache)
    assert cache.hits == ENTRIES and not list((home / "hexaplan").rglob(".tmp-*"))


@pytest.mark.parametrize("where", ["parent is a file", "read-only file system"])
def test_a_cache_folder_that_cannot_be_written_changes_nothing(tmp_path, where):
    if where == "parent is a file":
        (tmp_path / "file").write_text("a user's file\n")
        folder = tmp_path / "file" / "hexaplan"
    else:
        folder = Path("/proc/self/hexaplan-cache")
    cache = DiskCache(folder)
    assert _digest(_plan(LIBRARY, cache)) == _digest(_plan(LIBRARY, None))
    assert cache.writes == 0 and cache.hits == 0
    if where == "parent is a file":
        assert (tmp_path / "file").read_text() == "a user's file\n"


def test_the_folder_is_pruned_to_its_bound_and_keeps_other_files(tmp_path):
    folder = tmp_path / "c"
    folder.mkdir()
    (folder / "notes.txt").write_text("mine\n")
    bound = 4 << 20
    cache = DiskCache(folder, max_bytes=bound)
    for k in range(40):
        cache.put("blob", str(k), os.urandom(256 << 10))
    cache.prune()
    sizes = sum(p.stat().st_size for p in folder.rglob("*") if p.is_file())
    assert sizes <= bound and (folder / "notes.txt").read_text() == "mine\n"
    assert cache.get("blob", "39") is not None          # the newest kept


def test_a_temporary_file_a_kill_left_is_cleared_and_a_fresh_one_kept(tmp_path):
    """A write cut short by kill -9 leaves ``.tmp-*`` beside the entries: one older than an
    hour goes at the next prune, one of a write still under way stays."""
    folder = tmp_path / "c"
    cache = DiskCache(folder)
    cache.put("blob", "x", b"1")
    bucket = next(p.parent for p in folder.rglob("*") if p.is_file())
    old, fresh = bucket / ".tmp-old", bucket / ".tmp-new"
    old.write_bytes(b"half")
    fresh.write_bytes(b"half")
    hour_ago = os.stat(old).st_mtime - 3700
    os.utime(old, (hour_ago, hour_ago))
    cache.prune()
    assert not old.exists() and fresh.exists() and cache.get("blob", "x") == b"1"


def _size(folder) -> int:
    return sum(p.stat().st_size for p in folder.rglob("*") if p.is_file())


def test_a_first_write_prunes_only_a_minute_after_the_folders_last_prune(tmp_path):
    """The short workers of a search each make a cache and write a few entries: only the
    first write past :data:`PRUNE_INTERVAL_S` after the last prune walks the folder."""
    import time

    from gaits.infra.disk_cache import PRUNE_EVERY, PRUNE_INTERVAL_S

    folder, bound = tmp_path / "c", 4 << 20
    filler = DiskCache(folder, max_bytes=bound)
    filler.put("blob", "first", b"x")                 # its first write prunes
    for k in range(30):                               # writes 2..31: no size check
        filler.put("blob", str(k), os.urandom(256 << 10))
    assert 30 < PRUNE_EVERY and _size(folder) > bound
    for age, pruned in ((PRUNE_INTERVAL_S - 5, False), (PRUNE_INTERVAL_S + 5, True)):
        then = time.time() - age
        os.utime(folder, (then, then))                # the folder's time: its last prune
        DiskCache(folder, max_bytes=bound).put("blob", f"late {age}", b"y")
        assert (_size(folder) <= bound) == pruned, age
