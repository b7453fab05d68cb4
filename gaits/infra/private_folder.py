"""The user's private cache folder, and files read from it without following links.

Whatever hexaplan keeps between runs (planning results, compiled IK libraries) lives in
one folder that only the user can write:

- its place: ``$HEXAPLAN_CACHE_DIR``, else ``$XDG_CACHE_HOME/hexaplan``, else
  ``~/.cache/hexaplan``; an empty or relative value is ignored, as the XDG base directory
  specification says (so no run ever caches under its working directory);
- :func:`private_folder` creates it with mode 0700 and, before each use, checks that it
  is a real folder (not a link), owned by the user, and writable by no one else. A folder
  of the user's that others may read but not write (an older hexaplan's 0755) is narrowed
  to 0700; any other is refused, and the run goes on without a cache (said once on
  stderr);
- :func:`open_private_file` opens a file in it without following a link, and only a
  regular file of the user's that no one else can write.
"""

from __future__ import annotations

import logging
import os
import stat
from pathlib import Path

__all__ = ["cache_root", "private_folder", "open_private_file", "PrivateFolderError"]

_WARNED: set[str] = set()
#: Says a folder that is not used (on stderr, by logging's last-resort handler, unless the
#: application configures logging).
_log = logging.getLogger("hexaplan.cache")


class PrivateFolderError(OSError):
    """A folder or file that is not the user's alone."""


def _absolute(name: str) -> Path | None:
    value = os.environ.get(name, "")
    return Path(value) if value and os.path.isabs(value) else None


def cache_root() -> Path:
    """Where hexaplan's cache lives (see the module): always an absolute path."""
    own = _absolute("HEXAPLAN_CACHE_DIR")
    if own is not None:
        return own
    xdg = _absolute("XDG_CACHE_HOME")
    return (xdg if xdg is not None else Path.home() / ".cache") / "hexaplan"


def _check(st: os.stat_result, what: str, path: Path) -> None:
    if st.st_uid != os.geteuid():
        raise PrivateFolderError(f"{what} {path} belongs to uid {st.st_uid}, not to uid "
                                 f"{os.geteuid()}")
    if st.st_mode & (stat.S_IWGRP | stat.S_IWOTH):
        raise PrivateFolderError(f"{what} {path} is writable by others (mode "
                                 f"{stat.S_IMODE(st.st_mode):04o})")


def _verified(path: Path) -> Path:
    st = os.lstat(path)
    if stat.S_ISLNK(st.st_mode) or not stat.S_ISDIR(st.st_mode):
        raise PrivateFolderError(f"{path} is not a folder (a link or a file)")
    _check(st, "folder", path)
    if stat.S_IMODE(st.st_mode) & 0o077:
        os.chmod(path, 0o700, follow_symlinks=False)
    return path


def private_folder(path: Path, create: bool = True) -> Path | None:
    """``path`` made (mode 0700) and checked as the user's alone, or None (said once).

    Checked at every call, so a caller checks before each load from it. Sub-folders
    under it need no check of their own: no one else can create anything in it.
    """
    try:
        if create and not os.path.lexists(path):
            path.parent.mkdir(parents=True, exist_ok=True)
            try:
                os.mkdir(path, 0o700)
            except FileExistsError:
                pass
        return _verified(path)
    except FileNotFoundError:
        return None
    except OSError as err:
        if str(path) not in _WARNED:
            _WARNED.add(str(path))
            _log.warning("hexaplan: cache folder not used: %s; planning goes on without it",
                         err)
        return None


def open_private_file(path: Path) -> int:
    """A read-only descriptor of ``path``: a regular file of the user's, not a link.

    Raises:
        OSError: missing, a link, not a regular file, or not the user's alone.
    """
    fd = os.open(path, os.O_RDONLY | os.O_NOFOLLOW | os.O_NONBLOCK | os.O_CLOEXEC)
    try:
        st = os.fstat(fd)
        if not stat.S_ISREG(st.st_mode):
            raise PrivateFolderError(f"{path} is not a regular file")
        _check(st, "file", path)
        return fd
    except BaseException:
        os.close(fd)
        raise
