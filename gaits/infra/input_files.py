"""Read an input file with a bound, never blocking: regular files only, at most N bytes.

A FIFO, a device (``/dev/zero``), a socket or a folder in place of an input is refused
before a byte is read (the file is opened non-blocking, so opening a FIFO with no writer
returns at once); a regular file larger than the bound is refused after reading one byte
past it. Every refusal is one line naming the file.
"""

from __future__ import annotations

import json
import os
import stat
from pathlib import Path
from typing import Any

from gaits.infra.errors import InputError, SourceLocation, SpecError

__all__ = ["read_bytes_bounded", "read_fd_bounded", "file_stamp", "parse_json_bounded",
           "MAX_INPUT_BYTES"]

#: Largest input file read [bytes]; a gait spec or robot file is a few kB.
MAX_INPUT_BYTES = 1 << 20

_KINDS = ((stat.S_ISDIR, "a folder"), (stat.S_ISFIFO, "a FIFO (named pipe)"),
          (stat.S_ISCHR, "a character device"), (stat.S_ISBLK, "a block device"),
          (stat.S_ISSOCK, "a socket"))


def _kind(mode: int) -> str:
    for test, name in _KINDS:
        if test(mode):
            return name
    return "not a regular file"


def read_bytes_bounded(path: Path, what: str = "a readable file", limit: int = MAX_INPUT_BYTES,
                       error: type[InputError] = SpecError) -> bytes:
    """The bytes of the regular file ``path``, at most ``limit`` of them.

    Raises:
        InputError (``error``): missing, unreadable, not a regular file, or larger.
    """
    loc = SourceLocation(Path(path))
    try:
        fd = os.open(path, os.O_RDONLY | os.O_NONBLOCK | os.O_NOCTTY)
    except FileNotFoundError as err:
        raise error(loc, "", str(path), "an existing file", problem="file not found") from err
    except IsADirectoryError as err:
        raise error(loc, "", str(path), "a file", problem="is a folder") from err
    except OSError as err:
        raise error(loc, "", str(path), what,
                    problem=f"cannot read file ({err.strerror or err})") from err
    try:
        mode = os.fstat(fd).st_mode
        if not stat.S_ISREG(mode):
            raise error(loc, "", str(path), f"{what} (a regular file)",
                        problem=f"is {_kind(mode)}")
        data = read_fd_bounded(fd, limit)
    except OSError as err:
        raise error(loc, "", str(path), what,
                    problem=f"cannot read file ({err.strerror or err})") from err
    finally:
        os.close(fd)
    if data is None:
        raise error(loc, "", None, f"a file of at most {limit} bytes", problem="file too large")
    return data


def read_fd_bounded(fd: int, limit: int) -> bytes | None:
    """Everything ``fd`` reads, or None past ``limit`` bytes (never more read than that).

    Raises:
        OSError: a read that fails.
    """
    chunks: list[bytes] = []
    size = 0
    while size <= limit:
        chunk = os.read(fd, min(1 << 20, limit + 1 - size))
        if not chunk:
            break
        chunks.append(chunk)
        size += len(chunk)
    return b"".join(chunks) if size <= limit else None


def file_stamp(path: Path) -> tuple[int, int, int, int, int] | None:
    """(device, inode, size, mtime, ctime in ns) of ``path``, not opened; None if absent.

    A change of any of them is a change of the file: an edit in place, a replacement by
    rename, a truncation. Costs one ``stat``, whatever the file's size or kind.
    """
    try:
        st = os.stat(path)
    except OSError:
        return None
    return (st.st_dev, st.st_ino, st.st_size, st.st_mtime_ns, st.st_ctime_ns)


#: Deepest nesting and longest number a JSON input may hold.
MAX_JSON_DEPTH = 32
MAX_JSON_NUMBER_CHARS = 40


def json_depth(text: str) -> int:
    """The deepest nesting of ``[`` and ``{`` in JSON ``text`` (strings skipped)."""
    depth = deepest = 0
    in_string = escaped = False
    for ch in text:
        if in_string:
            if escaped:
                escaped = False
            elif ch == "\\":
                escaped = True
            elif ch == '"':
                in_string = False
        elif ch == '"':
            in_string = True
        elif ch in "[{":
            depth += 1
            deepest = max(deepest, depth)
        elif ch in "]}":
            depth -= 1
    return deepest


def _number(text: str) -> float | int:
    if len(text) > MAX_JSON_NUMBER_CHARS:
        raise ValueError(f"a number of at most {MAX_JSON_NUMBER_CHARS} characters (got "
                         f"{len(text)})")
    return float(text) if any(c in text for c in ".eE") else int(text)


def _unique_keys(pairs: list[tuple[str, Any]]) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for key, value in pairs:
        if key in out:
            raise ValueError(f"each key once in an object (got {key!r} twice)")
        out[key] = value
    return out


def parse_json_bounded(text: str) -> Any:
    """``text`` parsed as JSON, refusing deep nesting, huge numbers and repeated keys.

    ``NaN`` and ``Infinity`` are read as floats: the validation that follows names the key
    that holds one.

    Raises:
        ValueError: naming the bound (``json.JSONDecodeError`` for a syntax error).
    """
    if json_depth(text) > MAX_JSON_DEPTH:
        raise ValueError(f"nesting at most {MAX_JSON_DEPTH} levels deep")
    return json.loads(text, parse_int=_number, parse_float=_number,
                      object_pairs_hook=_unique_keys)
