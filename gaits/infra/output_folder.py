"""Write an output folder all-or-nothing, byte-identical for the same content.

The whole folder is written as a hidden sibling (``.<name>.hexaplan-<pid>-<random>``),
flushed to disk, and swapped in with one atomic rename: ``renameat2(RENAME_EXCHANGE)``
where the kernel has it, so a reader sees either the old folder or the new one and never
a mix, even when the process is killed at any instant. A folder that is replaced must hold
nothing but an earlier hexaplan output (listed in its ``.hexaplan-output`` file, or named
as hexaplan names its files); anything else in it is refused, never deleted. A kill
leaves at most the hidden sibling, which the next write to that folder removes.
"""

from __future__ import annotations

import ctypes
import errno
import json
import os
import re
import shutil
import tempfile
from collections.abc import Mapping
from pathlib import Path

from gaits.infra.errors import HexaplanError

__all__ = ["write_files", "json_file", "MARKER"]

#: The file in every output folder that lists what hexaplan wrote there.
MARKER = ".hexaplan-output"
#: Names hexaplan writes (for folders written before the marker existed).
_KNOWN = re.compile(
    r"^(trajectory\.csv|summary\.json|frames\.bin|frames\.csv|manifest\.json|compare\.json|"
    r"compare\.png|paper_study\.json|workspace\.png|joint_angles\.png|joint_speed\.png|"
    r"foot_paths\.png|stability\.png|torque\.png|walk\.gif|simulation\.json|simulation\.gif|"
    r"[a-z_][a-z0-9_]*(\.h|\.inc|_pca9685\.h|_arduino\.h|\.ssc32\.txt|\.maestro\.bin)|"
    r"\..+\.tmp)$")
_RENAME_EXCHANGE = 2
_AT_FDCWD = -100


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def _exchange(a: Path, b: Path) -> bool:
    """Swap ``a`` and ``b`` atomically; False where the kernel or libc cannot."""
    try:
        libc = ctypes.CDLL(None, use_errno=True)
        renameat2 = libc.renameat2
    except (OSError, AttributeError):
        return False
    renameat2.argtypes = [ctypes.c_int, ctypes.c_char_p, ctypes.c_int, ctypes.c_char_p,
                          ctypes.c_uint]
    if renameat2(_AT_FDCWD, os.fsencode(a), _AT_FDCWD, os.fsencode(b), _RENAME_EXCHANGE) == 0:
        return True
    code = ctypes.get_errno()
    if code in (errno.ENOSYS, errno.EINVAL, errno.ENOTSUP):
        return False
    raise OSError(code, os.strerror(code), str(b))


def _fsync_dir(path: Path) -> None:
    fd = os.open(path, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def _replaceable(folder: Path) -> None:
    """Refuse to replace a folder holding anything but an earlier hexaplan output."""
    if not folder.exists():
        return
    if not folder.is_dir():
        raise HexaplanError(f"{folder}: is a file; expected a folder to write into")
    listed: set[str] = set()
    marker = folder / MARKER
    if marker.is_file():
        try:
            listed = set(json.loads(marker.read_text(encoding="utf-8"))["files"])
        except (OSError, ValueError, KeyError, TypeError):
            listed = set()
    for entry in sorted(os.scandir(folder), key=lambda e: e.name):
        ours = entry.name == MARKER or entry.name in listed or _KNOWN.match(entry.name)
        if not ours or not entry.is_file(follow_symlinks=False):
            kind = "folder" if entry.is_dir(follow_symlinks=False) else "file"
            raise HexaplanError(
                f"{folder}: holds the {kind} '{entry.name}', which hexaplan did not write; "
                f"expected a new or empty folder or an earlier hexaplan output (nothing "
                f"was changed)")


def _remove_stale(parent: Path, name: str) -> None:
    """Remove hidden siblings left by writers that were killed."""
    pattern = re.compile(rf"^\.{re.escape(name)}\.hexaplan-(\d+)-")
    for entry in parent.iterdir() if parent.is_dir() else ():
        m = pattern.match(entry.name)
        if not m or not entry.is_dir():
            continue
        pid = int(m.group(1))
        if pid != os.getpid():
            try:
                os.kill(pid, 0)
                continue  # still writing
            except ProcessLookupError:
                pass
            except PermissionError:
                continue
        shutil.rmtree(entry, ignore_errors=True)


def json_file(data: object) -> bytes:
    """``data`` as the JSON every output file holds: indented, keys sorted, a final newline."""
    return (json.dumps(data, indent=2, sort_keys=True) + "\n").encode()


def write_files(out_dir: str | Path, files: Mapping[str, bytes]) -> list[Path]:
    """Make ``out_dir`` hold exactly ``files`` (name -> content), all-or-nothing.

    Returns the written paths. Raises :class:`HexaplanError` (one line) when the folder
    cannot be written or holds foreign files; the old folder, if any, is then unchanged
    and nothing is left behind.
    """
    out = Path(out_dir)
    bad = [n for n in files if not n or n in (".", "..", MARKER) or "/" in n or "\0" in n]
    if bad:
        raise HexaplanError(f"{out}: output file name {bad[0]!r}; expected a plain file name")
    real = out.resolve() if out.is_symlink() else out.absolute()
    _replaceable(real)
    parent = real.parent
    created: list[Path] = []
    probe = parent
    while not probe.exists():
        created.append(probe)
        probe = probe.parent
    tmp: Path | None = None
    try:
        parent.mkdir(parents=True, exist_ok=True)
        _remove_stale(parent, real.name)
        tmp = Path(tempfile.mkdtemp(prefix=f".{real.name}.hexaplan-{os.getpid()}-",
                                    dir=parent))
        mode = 0o666 & ~_umask()
        listing = json.dumps({"written_by": "hexaplan", "files": sorted(files)}, indent=1)
        for name, data in [*files.items(), (MARKER, (listing + "\n").encode())]:
            fd = os.open(tmp / name, os.O_WRONLY | os.O_CREAT | os.O_EXCL, mode)
            with os.fdopen(fd, "wb") as fh:
                fh.write(data)
                fh.flush()
                os.fsync(fh.fileno())
            os.chmod(tmp / name, mode)
        os.chmod(tmp, 0o777 & ~_umask())
        _fsync_dir(tmp)
        if real.exists():
            if not _exchange(tmp, real):
                aside = Path(tempfile.mkdtemp(prefix=f".{real.name}.hexaplan-{os.getpid()}-",
                                              dir=parent))
                os.rename(real, aside / "old")
                try:
                    os.rename(tmp, real)
                except OSError:
                    os.rename(aside / "old", real)
                    aside.rmdir()
                    raise
                tmp = aside
        else:
            os.rename(tmp, real)
            tmp = None
        _fsync_dir(parent)
    except OSError as err:
        if tmp is not None and tmp.exists() and tmp != real:
            shutil.rmtree(tmp, ignore_errors=True)
            tmp = None
        for folder in created:
            try:
                folder.rmdir()
            except OSError:
                break
        raise HexaplanError(f"{out}: cannot write output "
                            f"({err.strerror or err.__class__.__name__})") from None
    finally:
        if tmp is not None:
            shutil.rmtree(tmp, ignore_errors=True)
    return [out / name for name in files]
