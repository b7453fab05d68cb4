"""A persistent cache of planning results, keyed by the content that determines them.

Entries live in the user's cache folder (``$XDG_CACHE_HOME/hexaplan``, else
``~/.cache/hexaplan``), one file each, named by the SHA-256 of their key: the caller's
digest (:func:`content_digest`) of everything the result depends on, plus
:func:`code_version` (hexaplan's version and a digest of its own source files, so an entry
from any other code is never found). A file holds a header (magic, the code version, the
payload's length and SHA-256) and the pickled payload:

- an entry that is truncated, corrupt, from another version, unreadable, too large or not
  a regular file (a FIFO is not waited on) is ignored and rebuilt by the caller: its
  header or digest does not match, or it does not unpickle;
- a write goes to a unique temporary file renamed over the entry, so two processes
  writing the same entry at once each leave a whole one, and a reader never sees half;
- a folder that cannot be written (read-only, or not a folder) is used for reading only,
  or not at all: results are computed as without a cache;
- the folder is bounded: past :data:`MAX_BYTES` the least recently used entries are
  deleted down to three quarters of it (at most once every :data:`PRUNE_EVERY` writes),
  and a temporary file older than an hour (a write cut short by a kill) is deleted.

Payloads are unpickled only from the user's own cache folder and only when their digest
matches; the folder is as trusted as the user's home.
"""

from __future__ import annotations

import dataclasses
import enum
import functools
import hashlib
import os
import pickle
import struct
import tempfile
import time
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from gaits.infra.errors import HexaplanError
from gaits.infra.input_files import read_bytes_bounded
from gaits.infra.version import hexaplan_version

__all__ = ["DiskCache", "content_digest", "code_version", "default_cache_dir", "MAX_BYTES"]

#: Largest total size of the cache folder [bytes].
MAX_BYTES = 512 << 20
#: Writes between two size checks of the folder.
PRUNE_EVERY = 64
_MAGIC = b"hexaplan-cache 1\n"
_SKIP = frozenset({"source", "key_positions", "robot_doc", "robot_path", "controllers"})


def default_cache_dir() -> Path:
    """``$XDG_CACHE_HOME/hexaplan``, else ``~/.cache/hexaplan``."""
    base = os.environ.get("XDG_CACHE_HOME")
    return (Path(base) if base else Path.home() / ".cache") / "hexaplan"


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
    if x is None or isinstance(x, bool):
        h.update(b"N" if x is None else b"T" if x else b"F")
    elif isinstance(x, int | np.integer):
        h.update(b"i%d;" % int(x))
    elif isinstance(x, float | np.floating):
        h.update(b"f" + float(x).hex().encode() + b";")
    elif isinstance(x, str):
        h.update(b"s%d:" % len(x) + x.encode())
    elif isinstance(x, bytes):
        h.update(b"b%d:" % len(x) + x)
    elif isinstance(x, Path):
        h.update(b"p" + str(x).encode() + b";")
    elif isinstance(x, np.ndarray):
        a = np.ascontiguousarray(x)
        h.update(b"a" + a.dtype.str.encode() + repr(a.shape).encode() + a.tobytes())
    elif isinstance(x, enum.Enum):
        h.update(b"e" + type(x).__qualname__.encode() + b"." + x.name.encode())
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
            if f.name not in _SKIP:
                h.update(f.name.encode() + b"=")
                _feed(h, getattr(x, f.name))
        h.update(b")")
    elif hasattr(x, "model_dump") and hasattr(type(x), "model_fields"):   # pydantic
        h.update(b"M" + type(x).__qualname__.encode())
        _feed(h, {k: getattr(x, k) for k in type(x).model_fields if k not in _SKIP})
    else:
        raise TypeError(f"no content digest for {type(x).__qualname__}")


def content_digest(*parts: Any) -> str:
    """SHA-256 (hex) of ``parts``' content, not their source positions.

    Numbers to the bit, arrays by dtype, shape and bytes, dataclasses and models field by
    field.
    """
    h = hashlib.sha256()
    for part in parts:
        _feed(h, part)
    return h.hexdigest()


def _ours(path: Path) -> bool:
    """An entry file (64 hex digits) or a temporary one this cache writes."""
    name = path.name
    return path.is_file() and (name.startswith(".tmp-") or (
        len(name) == 64 and all(c in "0123456789abcdef" for c in name)))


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

    def get(self, kind: str, key: str) -> Any | None:
        """The entry of ``kind`` and ``key``, or None (absent, or not to be trusted)."""
        try:     # a regular file only, read without blocking and within the entry bound
            data = read_bytes_bounded(self._path(kind, key), "a cache entry",
                                      self.max_bytes // 8 + 4096)
        except HexaplanError:
            self.misses += 1
            return None
        value = self._decode(data)
        if value is None:
            self.misses += 1
            return None
        self.hits += 1
        try:
            os.utime(self._path(kind, key))       # recently used: pruned last
        except OSError:
            pass
        return value[0]

    def _decode(self, data: bytes) -> tuple[Any] | None:
        head = _MAGIC + self.version.encode() + b"\n"
        if not data.startswith(head) or len(data) < len(head) + 40:
            return None
        size, = struct.unpack_from("<Q", data, len(head))
        digest = data[len(head) + 8:len(head) + 40]
        payload = data[len(head) + 40:]
        if len(payload) != size or hashlib.sha256(payload).digest() != digest:
            return None
        try:
            return (pickle.loads(payload),)
        except Exception:  # noqa: BLE001 - a payload that does not unpickle is not trusted
            return None

    def put(self, kind: str, key: str, value: Any) -> None:
        """Write the entry (whole or not at all); a folder that cannot be written is left."""
        if not self._writable:
            return
        payload = pickle.dumps(value, protocol=pickle.HIGHEST_PROTOCOL)
        if len(payload) > self.max_bytes // 8:
            return                                  # too large to be worth keeping
        data = (_MAGIC + self.version.encode() + b"\n" + struct.pack("<Q", len(payload))
                + hashlib.sha256(payload).digest() + payload)
        path = self._path(kind, key)
        try:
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
        if self.writes % PRUNE_EVERY == 1:
            self.prune()

    def prune(self) -> None:
        """Delete the least recently used entries while the folder is over its bound."""
        try:
            entries = [(p.stat().st_mtime, p.stat().st_size, p)
                       for p in self.folder.glob("*/??/*") if _ours(p)]
        except OSError:
            return
        stale = time.time() - 3600           # a write a kill cut short leaves its temp file
        for when, _, path in entries:
            if path.name.startswith(".tmp-") and when < stale:
                path.unlink(missing_ok=True)
        entries = [e for e in entries if e[2].exists()]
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
