"""Write an output folder all-or-nothing, byte-identical for the same content.

The whole folder is written as a hidden sibling (``.<name>.hexaplan-<pid>-<random>``),
flushed to disk, and swapped in with one atomic rename: ``renameat2(RENAME_EXCHANGE)``
where the kernel has it, so a reader sees either the old folder or the new one and never
a mix, even when the process is killed at any instant. A folder that is replaced must hold
nothing but an earlier hexaplan output, every file listed in its ``.hexaplan-output``;
anything else in it (whatever its name) is refused, never deleted. A kill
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
from gaits.infra.input_files import parse_json_bounded, read_bytes_bounded

__all__ = ["write_files", "new_folder", "new_file", "check_writable", "json_file", "MARKER"]

#: The file in every output folder that lists what hexaplan wrote there.
MARKER = ".hexaplan-output"
_RENAME_NOREPLACE = 1
_RENAME_EXCHANGE = 2
_AT_FDCWD = -100


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def _exchange(a: Path, b: Path, flags: int = _RENAME_EXCHANGE) -> bool:
    """Swap ``a`` and ``b`` atomically; False where the kernel or libc cannot.

    With ``RENAME_NOREPLACE`` for ``flags``: move ``a`` to ``b``, which must not exist.
    """
    try:
        libc = ctypes.CDLL(None, use_errno=True)
        renameat2 = libc.renameat2
    except (OSError, AttributeError):
        return False
    renameat2.argtypes = [ctypes.c_int, ctypes.c_char_p, ctypes.c_int, ctypes.c_char_p,
                          ctypes.c_uint]
    if renameat2(_AT_FDCWD, os.fsencode(a), _AT_FDCWD, os.fsencode(b), flags) == 0:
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


def _listed(folder: Path) -> set[str] | None:
    """The files hexaplan's marker in ``folder`` lists (None: no valid marker)."""
    marker = folder / MARKER
    try:
        data = parse_json_bounded(read_bytes_bounded(marker, "hexaplan's output list").decode())
    except (HexaplanError, ValueError, UnicodeDecodeError, RecursionError):
        return None
    if not isinstance(data, dict) or data.get("written_by") != "hexaplan":
        return None
    files = data.get("files")
    if not isinstance(files, list) or not all(isinstance(f, str) for f in files):
        return None
    return set(files)


def _replaceable(folder: Path) -> None:
    """Refuse to replace a folder holding anything hexaplan's own marker does not list.

    Only the files the folder's ``.hexaplan-output`` lists (and the marker) may be there:
    a file hexaplan did not write is never deleted, whatever its name.
    """
    if not folder.exists():
        return
    if not folder.is_dir():
        raise HexaplanError(f"{folder}: is a file; expected a folder to write into")
    entries = sorted(os.scandir(folder), key=lambda e: e.name)
    if not entries:
        return
    listed = _listed(folder)
    for entry in entries:
        ours = listed is not None and (entry.name == MARKER or entry.name in listed)
        if not ours or not entry.is_file(follow_symlinks=False):
            kind = "folder" if entry.is_dir(follow_symlinks=False) else "file"
            why = "" if listed is not None else (
                " (the folder has no valid list of hexaplan's files, .hexaplan-output)")
            raise HexaplanError(
                f"{folder}: holds the {kind} '{entry.name}', which hexaplan did not write"
                f"{why}; expected a new or empty folder or an earlier hexaplan output "
                f"(nothing was changed)")


def check_writable(out_dir: str | Path) -> None:
    """Refuse, before long work, an output folder :func:`write_files` would refuse.

    It would refuse it for the same reasons later, with nothing written.
    """
    out = Path(out_dir)
    _replaceable(out.resolve() if out.is_symlink() else out.absolute())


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
    """``data`` as the JSON every output file holds: indented, keys sorted, a final newline.

    Strict JSON: a NaN or an infinity is a bug to raise (``ValueError``), never written.
    """
    return (json.dumps(data, indent=2, sort_keys=True, allow_nan=False) + "\n").encode()


def _plain_names(out: Path, files: Mapping[str, bytes], reserved: tuple[str, ...]) -> None:
    """Every name in ``files`` is a plain file name (not ``reserved``)."""
    bad = [n for n in files if not n or n in (".", "..", *reserved) or "/" in n or "\0" in n]
    if bad:
        raise HexaplanError(f"{out}: output file name {bad[0]!r}; expected a plain file name")


def write_files(out_dir: str | Path, files: Mapping[str, bytes]) -> list[Path]:
    """Make ``out_dir`` hold exactly ``files`` (name -> content), all-or-nothing.

    Returns the written paths. Raises :class:`HexaplanError` (one line) when the folder
    cannot be written or holds foreign files; the old folder, if any, is then unchanged
    and nothing is left behind.
    """
    out = Path(out_dir)
    _plain_names(out, files, (MARKER,))
    real = out.resolve() if out.is_symlink() else out.absolute()
    _replaceable(real)
    parent = real.parent
    created: list[Path] = []             # the parents this call makes, innermost first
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
        _fill(tmp, files)
        tmp = _swap_in(tmp, real)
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


def _fill(folder: Path, files: Mapping[str, bytes], marker: bool = True) -> None:
    """Write ``files`` (and the marker listing them) into the new ``folder``, each synced."""
    mode = 0o666 & ~_umask()
    listing = json.dumps({"written_by": "hexaplan", "files": sorted(files)}, indent=1)
    extra = [(MARKER, (listing + "\n").encode())] if marker else []
    for name, data in [*files.items(), *extra]:
        fd = os.open(folder / name, os.O_WRONLY | os.O_CREAT | os.O_EXCL, mode)
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
            fh.flush()
            os.fsync(fh.fileno())
        os.chmod(folder / name, mode)
    os.chmod(folder, 0o777 & ~_umask())
    _fsync_dir(folder)


def _swap_in(tmp: Path, real: Path) -> Path | None:
    """Put the filled ``tmp`` at ``real`` in one step; the folder left to remove, if any.

    An existing folder is exchanged with it atomically where the system can
    (``renameat2``); else it is moved aside first and put back if the rename fails.
    """
    if not real.exists():
        os.rename(tmp, real)
        return None
    if _exchange(tmp, real):
        return tmp                       # now holds the old folder
    aside = Path(tempfile.mkdtemp(prefix=f".{real.name}.hexaplan-{os.getpid()}-",
                                  dir=real.parent))
    os.rename(real, aside / "old")
    try:
        os.rename(tmp, real)
    except OSError:
        os.rename(aside / "old", real)
        aside.rmdir()
        raise
    return aside


def _unused(out: Path, what: str) -> Path:
    """``out`` made absolute; refused when anything is there (even a dangling link)."""
    if out.exists() or out.is_symlink():
        raise HexaplanError(f"{out}: already exists; expected a new {what}'s path (nothing "
                            "there is changed)")
    return out.absolute()


def new_folder(out_dir: str | Path, files: Mapping[str, bytes]) -> list[Path]:
    """Create ``out_dir`` holding exactly ``files``, all-or-nothing; it must not exist.

    For what a user edits afterwards (``hexaplan init``): no marker is written, so no
    later output replaces the folder, and an existing path (a file, a folder, even an
    empty one) is refused, never touched. The folder appears whole with one rename
    (``renameat2(RENAME_NOREPLACE)`` where the kernel has it); a kill leaves at most a
    hidden sibling.
    """
    out = Path(out_dir)
    _plain_names(out, files, ())
    real = _unused(out, "folder")
    tmp: Path | None = None
    try:
        real.parent.mkdir(parents=True, exist_ok=True)
        tmp = Path(tempfile.mkdtemp(prefix=f".{real.name}.hexaplan-{os.getpid()}-",
                                    dir=real.parent))
        _fill(tmp, files, marker=False)
        if not _exchange(tmp, real, _RENAME_NOREPLACE):
            if real.exists():
                raise FileExistsError(errno.EEXIST, "File exists", str(real))
            os.rename(tmp, real)
        tmp = None
        _fsync_dir(real.parent)
    except OSError as err:
        raise HexaplanError(f"{out}: cannot create the folder "
                            f"({err.strerror or err.__class__.__name__})") from None
    finally:
        if tmp is not None:
            shutil.rmtree(tmp, ignore_errors=True)
    return [out / name for name in files]


def new_file(path: str | Path, data: bytes) -> Path:
    """Create the file ``path`` holding ``data``, all-or-nothing; it must not exist.

    For a file a user edits afterwards (``hexaplan import-urdf``): an existing path is
    refused, never touched; missing parent folders are made. The file is written and
    flushed as a hidden sibling, then linked into place in one step (``link`` fails if the
    name exists, even one made in the meantime); a kill leaves at most the hidden sibling.
    """
    out = Path(path)
    real = _unused(out, "file")
    tmp: Path | None = None
    try:
        real.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp_name = tempfile.mkstemp(prefix=f".{real.name}.hexaplan-{os.getpid()}-",
                                        dir=real.parent)
        tmp = Path(tmp_name)
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
            fh.flush()
            os.fsync(fh.fileno())
        os.chmod(tmp, 0o666 & ~_umask())
        os.link(tmp, real)
        _fsync_dir(real.parent)
    except OSError as err:
        raise HexaplanError(f"{out}: cannot write the file "
                            f"({err.strerror or err.__class__.__name__})") from None
    finally:
        if tmp is not None:
            tmp.unlink(missing_ok=True)
    return out
