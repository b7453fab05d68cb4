"""A persistent cache of planning results, keyed by the content that determines them.

Entries live in the user's private cache folder (:mod:`gaits.infra.private_folder`:
``$HEXAPLAN_CACHE_DIR``, else ``$XDG_CACHE_HOME/hexaplan``, else ``~/.cache/hexaplan``;
mode 0700, owned by the user, checked before use; a folder that is not the user's alone
is not used). One file an entry, named by the SHA-256 of its key: the caller's digest
(:func:`content_digest`) of everything the result depends on, plus :func:`code_version`
(hexaplan's version and a digest of its own source files, so an entry from any other code
is never found). A file holds a header (magic, the code version, the entry's kind and key,
the payload's length and SHA-256) and the payload in the data-only entry format of
:mod:`gaits.infra.cache_codec` (JSON and numpy arrays: reading an entry runs no code):

- an entry that is truncated, corrupt, from another version, for another kind or key (a
  swapped or copied file), of a type its caller does not expect, unreadable, too large,
  a link or not a regular file (a FIFO is not waited on) is ignored and rebuilt by the
  caller;
- a write goes to a unique temporary file renamed over the entry, so two processes
  writing the same entry at once each leave a whole one, and a reader never sees half;
  a value the entry format cannot hold is not cached;
- a folder that cannot be written (read-only, or not a folder) is used for reading only,
  or not at all: results are computed as without a cache;
- the folder is bounded: past :data:`MAX_BYTES` the least recently used entries are
  deleted down to three quarters of it (at most once every :data:`PRUNE_EVERY` writes of
  one instance; an instance's first write prunes only if no process pruned the folder in
  the last :data:`PRUNE_INTERVAL_S`, by the folder's own modification time, so the many short
  workers of a search do not each walk the whole folder), and a temporary file older than
  an hour (a write cut short by a kill) is deleted.
  Pruning walks the folder without following a link and deletes only regular files it
  wrote (an entry's name and magic, or its temporary files' names).
"""

from __future__ import annotations

import dataclasses
import enum
import functools
import hashlib
import os
import stat
import struct
import tempfile
import time
from collections.abc import Iterator, Mapping
from pathlib import Path
from typing import Any

import numpy as np

from gaits.infra.cache_codec import CodecError, decode, encode
from gaits.infra.input_files import read_fd_bounded
from gaits.infra.private_folder import cache_root, open_private_file, private_folder
from gaits.infra.version import hexaplan_version

__all__ = ["DiskCache", "content_digest", "code_version", "default_cache_dir", "MAX_BYTES"]

#: Largest total size of the cache folder [bytes].
MAX_BYTES = 512 << 20
#: Writes between two size checks of the folder.
PRUNE_EVERY = 64
#: An instance's first write checks the size only this long after the last check [s].
PRUNE_INTERVAL_S = 60.0
_MAGIC = b"hexaplan-cache 2\n"
#: Fields that decide nothing a digest stands for: where a thing was read from, the
#: controllers' sections, and a joint's URDF name and angle map (``urdf``: only the ROS 2
#: export reads it, never from the cache, which holds no robot).
_SKIP = frozenset({"source", "key_positions", "robot_doc", "robot_path", "controllers",
                   "urdf"})


def default_cache_dir() -> Path:
    """The user's cache folder (:func:`gaits.infra.private_folder.cache_root`)."""
    return cache_root()


@functools.cache
def code_version() -> str:
    """Hexaplan's version and the SHA-256 of its packages' source files."""
    h = hashlib.sha256(hexaplan_version().encode())
    root = Path(__file__).resolve().parents[2]
    for package in ("gaits", "planner", "firmware_export"):
        for path in sorted((root / package).rglob("*")):
            if path.suffix in (".py", ".js") and path.is_file():
                h.update(str(path.relative_to(root)).encode() + b"\0" + path.read_bytes())
    return f"{hexaplan_version()}+{h.hexdigest()[:16]}"


def _feed(h: Any, x: Any) -> None:
    """Canonical bytes of ``x`` into ``h`` (source positions and file paths left out)."""
    leaf = _leaf_bytes(x)
    if leaf is not None:
        h.update(leaf)
    elif isinstance(x, Mapping):
        h.update(b"m%d:" % len(x))
        for k, v in x.items():
            _feed(h, k)
            _feed(h, v)
    elif isinstance(x, list | tuple):
        h.update(b"l%d:" % len(x))
        for v in x:
            _feed(h, v)
    elif isinstance(x, set | frozenset):
        h.update(b"S" + b",".join(sorted(content_digest(v).encode() for v in x)))
    elif dataclasses.is_dataclass(x) and not isinstance(x, type):
        h.update(b"d" + type(x).__qualname__.encode() + b"(")
        for f in dataclasses.fields(x):
            value = getattr(x, f.name)
            if f.name in _SKIP or (f.metadata.get("digest") == "new" and value == f.default):
                continue       # a field added later, at its default: digests stay as they were
            h.update(f.name.encode() + b"=")
            _feed(h, value)
        h.update(b")")
    elif hasattr(x, "model_dump") and hasattr(type(x), "model_fields"):   # pydantic
        h.update(b"M" + type(x).__qualname__.encode())
        _feed(h, {k: getattr(x, k) for k in type(x).model_fields if k not in _SKIP})
    else:
        raise TypeError(f"no content digest for {type(x).__qualname__}")


def _leaf_bytes(x: Any) -> bytes | None:
    """The canonical bytes of a value that holds no others (None for a container)."""
    if x is None or isinstance(x, bool):
        return b"N" if x is None else b"T" if x else b"F"
    if isinstance(x, int | np.integer):
        return b"i%d;" % int(x)
    if isinstance(x, float | np.floating):
        return b"f" + float(x).hex().encode() + b";"
    if isinstance(x, str):
        return b"s%d:" % len(x) + x.encode()
    if isinstance(x, bytes):
        return b"b%d:" % len(x) + x
    if isinstance(x, Path):
        return b"p" + str(x).encode() + b";"
    if isinstance(x, np.ndarray):
        a = np.ascontiguousarray(x)
        return b"a" + a.dtype.str.encode() + repr(a.shape).encode() + a.tobytes()
    if isinstance(x, enum.Enum):
        return b"e" + type(x).__qualname__.encode() + b"." + x.name.encode()
    return None


def content_digest(*parts: Any) -> str:
    """SHA-256 (hex) of ``parts``' content, not their source positions.

    Numbers to the bit, arrays by dtype, shape and bytes, dataclasses and models field by
    field (a dataclass field added later, marked ``metadata={"digest": "new"}``, counts only
    when it is not at its default: what was digested before keeps its digest).
    """
    h = hashlib.sha256()
    for part in parts:
        _feed(h, part)
    return h.hexdigest()


def _entry_name(name: str) -> bool:
    return len(name) == 64 and all(c in "0123456789abcdef" for c in name)


def _files(folder: Path) -> Iterator[tuple[Path, os.stat_result]]:
    """Regular files two folders down (kind/xx/file), never through a link."""
    try:
        kinds = list(os.scandir(folder))
    except OSError:
        return
    for kind in kinds:
        if not kind.is_dir(follow_symlinks=False):
            continue
        try:
            buckets = list(os.scandir(kind.path))
        except OSError:
            continue
        for bucket in buckets:
            if not bucket.is_dir(follow_symlinks=False):
                continue
            try:
                entries = list(os.scandir(bucket.path))
            except OSError:
                continue
            for entry in entries:
                try:
                    st = entry.stat(follow_symlinks=False)
                except OSError:
                    continue
                if stat.S_ISREG(st.st_mode) and st.st_uid == os.geteuid():
                    yield Path(entry.path), st


def _written_here(path: Path) -> bool:
    """An entry file this cache wrote: its name, and its magic at the start."""
    try:
        fd = open_private_file(path)
    except OSError:
        return False
    try:
        return os.read(fd, len(_MAGIC)) == _MAGIC
    finally:
        os.close(fd)


class DiskCache:
    """Entries by kind and key in ``folder`` (see the module); counts its hits and misses.

    Attributes:
        folder: where the entries live.
        version: the code version entries are written with and must match.
        hits, misses, writes: what this instance has found, missed and written.
    """

    def __init__(self, folder: Path | None = None, version: str | None = None,
                 max_bytes: int = MAX_BYTES) -> None:
        self.folder = folder if folder is not None else default_cache_dir()
        self.version = version if version is not None else code_version()
        self.max_bytes = max_bytes
        self.hits = self.misses = self.writes = 0
        self._writable = True

    def _path(self, kind: str, key: str) -> Path:
        digest = hashlib.sha256(f"{self.version}\0{kind}\0{key}".encode()).hexdigest()
        return self.folder / kind / digest[:2] / digest

    def _header(self, kind: str, key: str) -> bytes:
        return _MAGIC + self.version.encode() + b"\n" + f"{kind}\0{key}".encode() + b"\n"

    def get(self, kind: str, key: str, expect: type | tuple[type, ...] | None = None
            ) -> Any | None:
        """The entry of ``kind`` and ``key``, or None (absent, or not to be trusted).

        ``expect``: the type (or types) the caller stores there; an entry of another is
        not trusted.
        """
        if private_folder(self.folder, create=False) is None:
            self.misses += 1
            return None
        path = self._path(kind, key)
        data = self._read(path)
        value = self._decode(data, kind, key) if data is not None else None
        if value is None or (expect is not None and not isinstance(value[0], expect)):
            self.misses += 1
            return None
        self.hits += 1
        try:
            os.utime(path, follow_symlinks=False)       # recently used: pruned last
        except OSError:
            pass
        return value[0]

    def _read(self, path: Path) -> bytes | None:
        """The file's bytes: a regular file of the user's, not a link, within the bound."""
        limit = self.max_bytes // 8 + 4096
        try:
            fd = open_private_file(path)
        except OSError:
            return None
        try:
            if os.fstat(fd).st_size > limit:
                return None
            return read_fd_bounded(fd, limit)
        except OSError:
            return None
        finally:
            os.close(fd)

    def _decode(self, data: bytes, kind: str, key: str) -> tuple[Any] | None:
        head = self._header(kind, key)
        if not data.startswith(head) or len(data) < len(head) + 40:
            return None
        size, = struct.unpack_from("<Q", data, len(head))
        digest = data[len(head) + 8:len(head) + 40]
        payload = data[len(head) + 40:]
        if len(payload) != size or hashlib.sha256(payload).digest() != digest:
            return None
        try:
            return (decode(payload),)
        except CodecError:                       # not a whole entry of the format
            return None

    def put(self, kind: str, key: str, value: Any) -> None:
        """Write the entry (whole or not at all); a folder that cannot be written is left."""
        if not self._writable:
            return
        try:
            payload = encode(value)
        except CodecError:
            return                                  # not data the format holds: not kept
        if len(payload) > self.max_bytes // 8:
            return                                  # too large to be worth keeping
        data = (self._header(kind, key) + struct.pack("<Q", len(payload))
                + hashlib.sha256(payload).digest() + payload)
        path = self._path(kind, key)
        try:
            if private_folder(self.folder) is None:
                self._writable = False
                return
            path.parent.mkdir(parents=True, exist_ok=True)
            fd, tmp = tempfile.mkstemp(prefix=".tmp-", dir=path.parent)
            try:
                with os.fdopen(fd, "wb") as f:
                    f.write(data)
                os.replace(tmp, path)
            except BaseException:
                Path(tmp).unlink(missing_ok=True)
                raise
        except OSError:
            self._writable = False
            return
        self.writes += 1
        if self.writes % PRUNE_EVERY == 1 and (self.writes > 1 or self._prune_due()):
            self.prune()

    def _prune_due(self) -> bool:
        """Whether the last prune is :data:`PRUNE_INTERVAL_S` old.

        Each sets the folder's time (so does a new kind of entry: a prune put off).
        """
        try:
            st = os.lstat(self.folder)
        except OSError:
            return True
        return abs(time.time() - st.st_mtime) >= PRUNE_INTERVAL_S

    def prune(self) -> None:
        """Delete the least recently used entries while the folder is over its bound.

        Only regular files this cache wrote count and are deleted (see the module);
        links are never followed.
        """
        if private_folder(self.folder, create=False) is None:
            return
        try:
            os.utime(self.folder, follow_symlinks=False)     # pruned now (see put)
        except OSError:
            pass
        entries = []
        stale = time.time() - 3600           # a write a kill cut short leaves its temp file
        for path, st in _files(self.folder):
            if path.name.startswith(".tmp-"):
                if st.st_mtime < stale:
                    path.unlink(missing_ok=True)
            elif _entry_name(path.name) and _written_here(path):
                entries.append((st.st_mtime, st.st_size, path))
        total = sum(size for _, size, _ in entries)
        if total <= self.max_bytes:
            return
        for _, size, path in sorted(entries, key=lambda e: e[0]):
            if total <= self.max_bytes * 3 // 4:
                break
            try:
                path.unlink()
                total -= size
            except OSError:
                continue
