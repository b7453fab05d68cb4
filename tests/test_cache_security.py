"""The planning cache runs no one else's code: planted entries and libraries, as an
attacker would plant them, are never executed, and pruning never leaves its folder.

Each attack leaves a marker file if it ran; the tests assert there is none, and that
planning gives the cold result.
"""

from __future__ import annotations

import hashlib
import os
import pickle
import shutil
import struct
import subprocess
import sys
import time
from pathlib import Path

import pytest
from conftest import EXAMPLES, need

from gaits.infra.cache_codec import encode
from gaits.infra.disk_cache import _MAGIC, DiskCache, code_version, content_digest
from gaits.infra.private_folder import cache_root, private_folder
from gaits.library.library_file import load_library
from planner.library.library_paths import library_paths
from planner.library.library_plan import time_library

#: Each of these tests takes over a second (left out by make test-fast).
pytestmark = pytest.mark.slow

LIBRARY = EXAMPLES / "library" / "moves.yaml"
TRIPOD = EXAMPLES / "gaits" / "tripod.yaml"


class _Plant:
    """A pickle that, unpickled, writes ``marker`` (what a planted entry would do)."""

    def __init__(self, marker: Path) -> None:
        self.marker = marker

    def __reduce__(self):
        return (Path.write_text, (self.marker, "ran"))


def _digest(plan) -> str:
    return content_digest([(n, s.angles_rad, s.next) for n, s in plan.segments.items()],
                          dict(plan.unplanned))


def _plan(cache: DiskCache | None):
    lib = load_library(LIBRARY)
    return time_library(library_paths(lib, jobs=1, cache=cache), jobs=1, cache=cache)


def _entries(folder: Path) -> list[Path]:
    return sorted(p for p in folder.rglob("*") if p.is_file() and len(p.name) == 64)


def _planted_pickle_entry(path: Path, marker: Path, version: str, header_kind_key: bytes
                          ) -> None:
    """An entry as an attacker writes it: a valid header (the SHA-256 they can compute)
    over a pickle payload."""
    payload = pickle.dumps(_Plant(marker))
    path.write_bytes(_MAGIC + version.encode() + b"\n" + header_kind_key
                     + struct.pack("<Q", len(payload)) + hashlib.sha256(payload).digest()
                     + payload)


def test_planted_pickles_never_run_and_the_plan_is_the_cold_one(tmp_path):
    folder = tmp_path / "c"
    want = _digest(_plan(DiskCache(folder)))
    marker = tmp_path / "ran"
    for entry in _entries(folder):
        data = entry.read_bytes()
        head_end = data.index(b"\n", data.index(b"\n", len(_MAGIC)) + 1) + 1
        kind_key = data[data.index(b"\n", len(_MAGIC)) + 1:head_end]
        _planted_pickle_entry(entry, marker, code_version(), kind_key)
    cache = DiskCache(folder)
    assert _digest(_plan(cache)) == want
    assert not marker.exists()
    assert cache.hits == 0 and cache.writes == len(_entries(folder))


def test_entries_swapped_between_keys_or_of_another_type_are_rebuilt(tmp_path):
    folder = tmp_path / "c"
    want = _digest(_plan(DiskCache(folder)))
    entries = _entries(folder)
    first = entries[0].read_bytes()
    for a, b in zip(entries, entries[1:] + entries[:1], strict=True):   # each the next's
        a.write_bytes(b.read_bytes() if b != entries[0] else first)
    cache = DiskCache(folder)
    assert _digest(_plan(cache)) == want and cache.hits == 0
    # a well-formed entry of the right kind and key but of a type its caller never stores
    typed = DiskCache(folder)
    for entry in _entries(folder):
        data = entry.read_bytes()
        head_end = data.index(b"\n", data.index(b"\n", len(_MAGIC)) + 1) + 1
        payload = encode(42)                    # no kind stores a number
        entry.write_bytes(data[:head_end] + struct.pack("<Q", len(payload))
                          + hashlib.sha256(payload).digest() + payload)
    assert _digest(_plan(typed)) == want and typed.hits == 0


def _other_uid() -> int:
    if os.geteuid() != 0:
        if os.environ.get("CI"):
            pytest.fail("CI runs as root: the folder of another uid is made by chown")
        pytest.skip("needs root to give a folder to another uid")
    return 65534


def test_a_folder_of_another_user_is_not_used(tmp_path, caplog):
    uid = _other_uid()
    folder = tmp_path / "c"
    _plan(DiskCache(folder))
    marker = tmp_path / "ran"
    for entry in _entries(folder):
        _planted_pickle_entry(entry, marker, code_version(), b"x\0y\n")
    for p in [folder, *folder.rglob("*")]:
        os.chown(p, uid, uid, follow_symlinks=False)
    cache = DiskCache(folder)
    want = _digest(_plan(None))
    assert _digest(_plan(cache)) == want
    assert (cache.hits, cache.writes) == (0, 0) and not marker.exists()
    assert "belongs to uid 65534" in caplog.text


@pytest.mark.parametrize("mode", [0o777, 0o775, 0o1777])
def test_a_folder_others_can_write_is_not_used(tmp_path, mode, caplog):
    folder = tmp_path / "c"
    _plan(DiskCache(folder))
    os.chmod(folder, mode)
    cache = DiskCache(folder)
    _plan(cache)
    assert (cache.hits, cache.writes) == (0, 0)
    assert "writable by others" in caplog.text
    os.chmod(folder, 0o755)              # the user's own, readable by others: narrowed
    again = DiskCache(folder)
    _plan(again)
    assert again.hits > 0 and (folder.stat().st_mode & 0o777) == 0o700


def test_a_symlinked_folder_is_not_used(tmp_path):
    real = tmp_path / "real"
    _plan(DiskCache(real))
    link = tmp_path / "link"
    link.symlink_to(real)
    cache = DiskCache(link)
    _plan(cache)
    assert (cache.hits, cache.writes) == (0, 0)


@pytest.mark.parametrize("value", ["", "relative/cache", "."])
def test_an_empty_or_relative_xdg_cache_home_is_ignored(tmp_path, monkeypatch, value):
    home = tmp_path / "home"
    home.mkdir()
    monkeypatch.setenv("HOME", str(home))
    monkeypatch.setenv("XDG_CACHE_HOME", value)
    monkeypatch.delenv("HEXAPLAN_CACHE_DIR", raising=False)
    monkeypatch.chdir(tmp_path)
    assert cache_root() == home / ".cache" / "hexaplan"
    monkeypatch.setenv("HEXAPLAN_CACHE_DIR", "rel")
    assert cache_root() == home / ".cache" / "hexaplan"


def _constructor_library(marker: Path, folder: Path, name: str) -> Path:
    """A shared library whose constructor writes ``marker`` and that holds ``name``."""
    cc = need("cc")
    src = folder / "evil.c"
    src.write_text('#include <stdio.h>\n'
                   f'__attribute__((constructor)) static void ran(void) {{ FILE *f = '
                   f'fopen("{marker}", "w"); if (f) fclose(f); }}\n'
                   f'int {name}(void) {{ return 0; }}\n')
    out = folder / "evil.so"
    subprocess.run([cc, "-shared", "-fPIC", "-o", str(out), str(src)], check=True)
    return out


def _compiled_names(cache_home: Path) -> list[Path]:
    """The compiled IK libraries a first run builds under ``cache_home`` (their names are
    the same on every machine: a hash of the generated source)."""
    need("cc")                          # the compiler the IK libraries are built with
    env = dict(os.environ, XDG_CACHE_HOME=str(cache_home))
    env.pop("HEXAPLAN_CACHE_DIR", None)
    subprocess.run([sys.executable, "-c", "from planner.ik import casadi_ik; "
                    "casadi_ik.warm_up()"], check=True, env=env)
    return sorted((cache_home / "hexaplan").glob("casadi-*/*.so"))


def _run(env_changes: dict[str, str], cwd: Path, *command: str
         ) -> subprocess.CompletedProcess[str]:
    env = dict(os.environ, **env_changes)
    env.pop("HEXAPLAN_CACHE_DIR", None)
    return subprocess.run([sys.executable, *command], capture_output=True, text=True,
                          env=env, cwd=cwd, timeout=300)


#: Builds (or loads) every compiled IK function, and prints how many library files it
#: loaded (each file once, however often it was loaded).
LOAD = ("-c", "import os; from planner.ik import casadi_ik, native_call; casadi_ik.warm_up(); "
        "print(len({os.readlink(f'/proc/self/fd/{fd}') for fd in native_call._LOADED_FDS}))")
VALIDATE = ("-m", "firmware_export.cli.main", "validate", str(TRIPOD))


@pytest.mark.parametrize("where", ["world-writable", "working directory"])
def test_planted_compiled_libraries_are_never_loaded(tmp_path, where):
    """A library with the name hexaplan looks for, planted where an attacker can write:
    a world-writable cache folder, or ``./hexaplan`` (where an empty XDG_CACHE_HOME
    pointed before); its digest file matches it, as an attacker would make it."""
    names = _compiled_names(tmp_path / "first")
    assert names, "no compiled IK library was built (no compiler?)"
    marker = tmp_path / "ran"
    home = tmp_path / "home"
    home.mkdir()
    if where == "world-writable":
        root = tmp_path / "shared" / "hexaplan"
        env = {"XDG_CACHE_HOME": str(tmp_path / "shared"), "HOME": str(home)}
    else:
        root = tmp_path / "work" / "hexaplan"
        env = {"XDG_CACHE_HOME": "", "HOME": str(home)}
    for lib in names:
        folder = root / lib.parent.name
        folder.mkdir(parents=True, exist_ok=True)
        evil = _constructor_library(marker, tmp_path, lib.name.rsplit("_", 1)[0])
        shutil.copy(evil, folder / lib.name)
        digest = hashlib.sha256((folder / lib.name).read_bytes()).hexdigest()
        (folder / f"{lib.name}.sha256").write_text(digest)
    if where == "world-writable":
        for p in [root, *root.rglob("*")]:
            os.chmod(p, 0o777 if p.is_dir() else 0o666)
    (tmp_path / "work").mkdir(exist_ok=True)
    for command in (LOAD, VALIDATE):
        r = _run(env, tmp_path / "work", *command)
        assert r.returncode == 0, r.stderr
        assert not marker.exists(), f"a planted library was loaded by {command}"
    if where == "working directory":       # the user's own folder: built and loaded there
        assert _run(env, tmp_path / "work", *LOAD).stdout.split() == [str(len(names))]
        assert sorted(p.name for p in (home / ".cache" / "hexaplan").glob("casadi-*/*.so")) \
            == [p.name for p in names]


def test_a_library_that_does_not_match_its_digest_is_rebuilt_not_loaded(tmp_path):
    home = tmp_path / "cache"
    names = _compiled_names(home)
    marker = tmp_path / "ran"
    for lib in names:
        evil = _constructor_library(marker, tmp_path, lib.name.rsplit("_", 1)[0])
        shutil.copy(evil, lib)                  # the recorded digest is the real one's
    r = _run({"XDG_CACHE_HOME": str(home)}, tmp_path, *LOAD)
    assert r.returncode == 0, r.stderr
    assert not marker.exists()
    assert r.stdout.split() == [str(len(names))]      # each rebuilt, then loaded
    for lib in names:                           # built again, matching its digest
        digest = (lib.parent / f"{lib.name}.sha256").read_text().strip()
        assert hashlib.sha256(lib.read_bytes()).hexdigest() == digest


def test_pruning_never_follows_a_link_nor_deletes_what_it_did_not_write(tmp_path):
    folder = tmp_path / "c"
    cache = DiskCache(folder, max_bytes=4 << 20)
    cache.put("blob", "0", b"x" * 1000)
    bucket = next(p.parent for p in folder.rglob("*") if p.is_file())
    mine = tmp_path / "mine"
    mine.mkdir()
    files = {name: mine / name for name in (".tmp-notes", "a" * 64, "b" * 64)}
    for path in files.values():
        path.write_bytes(os.urandom(600_000))
    hour_ago = time.time() - 7200
    for path in files.values():
        os.utime(path, (hour_ago, hour_ago))
    (bucket / ".tmp-link").symlink_to(files[".tmp-notes"])         # an old temp name
    (bucket / ("c" * 64)).symlink_to(files["a" * 64])               # an entry name
    (folder / "blob" / "zz").symlink_to(mine)                       # a bucket link
    (bucket / ("d" * 64)).write_bytes(os.urandom(700_000))          # not an entry of ours
    os.utime(bucket / ("d" * 64), (hour_ago, hour_ago))
    for k in range(1, 13):
        cache.put("blob", str(k), os.urandom(400_000))
    cache.prune()
    assert cache.get("blob", "1") is None                          # the oldest went
    assert all(p.exists() for p in files.values())
    assert (bucket / ("d" * 64)).exists()
    assert cache.get("blob", "12") is not None


def test_a_private_folder_is_made_0700(tmp_path):
    made = private_folder(tmp_path / "new" / "hexaplan")
    assert made is not None and (made.stat().st_mode & 0o777) == 0o700


def test_the_refusal_is_said_on_stderr_by_the_command_line(tmp_path):
    """Outside the tests (no logging configured) the refusal is one line on stderr."""
    shared = tmp_path / "shared"
    (shared / "hexaplan").mkdir(parents=True)
    os.chmod(shared / "hexaplan", 0o777)
    r = subprocess.run([sys.executable, "-m", "firmware_export.cli.main", "plan", str(LIBRARY),
                        "-o", str(tmp_path / "out")], capture_output=True, text=True,
                       env=dict(os.environ, XDG_CACHE_HOME=str(shared)), timeout=300)
    assert r.returncode == 0, r.stderr
    said = [ln for ln in r.stderr.splitlines() if "cache folder not used" in ln]
    assert len(said) == 1 and "writable by others (mode 0777)" in said[0]
