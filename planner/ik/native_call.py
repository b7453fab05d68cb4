"""Compile generated C code once (cached on disk) and call it directly on numpy buffers.

CasADi's generated functions share one calling convention::

    int name(const double** arg, double** res, long long* iw, double* w, int mem);

with every input and output a dense column-major block. A C-contiguous numpy array of
shape (n, k) is exactly a column-major (k, n) matrix, so chunks of rows are passed as
pointers into the caller's arrays: no copies and no conversion to CasADi's own matrices,
which cost far more than the compiled code itself for the small functions of the IK.
"""

from __future__ import annotations

import ctypes
import hashlib
import logging
import os
import subprocess
import tempfile
from pathlib import Path

import numpy as np
import numpy.typing as npt

from gaits.infra.private_folder import cache_root, open_private_file, private_folder

__all__ = ["NativeFunction", "compile_shared_object", "cache_dir", "load_library"]

Array = npt.NDArray[np.float64]
logger = logging.getLogger(__name__)
_PROC_FD = Path("/proc/self/fd")
#: Descriptors of loaded libraries, open for the process's life: the loader knows each
#: library by its ``/proc/self/fd/N`` name, which must never name another file.
_LOADED_FDS: list[int] = []


def cache_dir(tag: str) -> Path:
    """Where compiled libraries of ``tag`` (e.g. the code generator's version) are kept.

    Under the user's private cache folder (:mod:`gaits.infra.private_folder`).
    """
    return cache_root() / tag


def _digest_file(lib: Path) -> Path:
    return lib.with_name(lib.name + ".sha256")


def compile_shared_object(name: str, source: str, tag: str) -> Path | None:
    """The shared library of C ``source``, compiled once with ``$CC`` (default ``cc``).

    Libraries are kept in :func:`cache_dir` under a hash of the source, beside the
    SHA-256 of what was built, and written whole (built in a temporary folder, then
    renamed), so concurrent or killed builds never leave a partial library. A library is
    loaded only through :func:`load_library` (the folder the user's alone, the file's
    digest checked first); one that does not pass is built again. None when the cache
    folder is not the user's alone or no compiler works (logged): the IK then runs
    interpreted.
    """
    try:
        if private_folder(cache_root()) is None:
            raise OSError(f"the cache folder {cache_root()} is not the user's alone")
        key = hashlib.sha256(source.encode()).hexdigest()[:16]
        folder = cache_dir(tag)
        folder.mkdir(mode=0o700, exist_ok=True)
        lib = folder / f"{name}_{key}.so"
        if load_library(lib, name) is None:
            with tempfile.TemporaryDirectory(dir=folder) as tmp:
                c_file = Path(tmp) / f"{name}.c"
                c_file.write_text(source)
                built = Path(tmp) / lib.name
                subprocess.run([os.environ.get("CC", "cc"), "-O2", "-shared", "-fPIC", "-o",
                                str(built), str(c_file)], check=True, capture_output=True,
                               timeout=120)
                digest = Path(tmp) / "digest"
                digest.write_text(hashlib.sha256(built.read_bytes()).hexdigest())
                os.replace(digest, _digest_file(lib))
                os.replace(built, lib)
        if load_library(lib, name) is None:
            raise OSError(f"{lib} does not load")
        return lib
    except (OSError, subprocess.SubprocessError) as err:
        logger.info("%s is not compiled (%s); it runs interpreted", name, err)
        return None


def load_library(lib: Path, name: str) -> ctypes.CDLL | None:
    """``lib`` loaded, or None: it is loaded only when all of these hold, checked now.

    Its folder is the user's alone (a real folder, owned by the user, writable by no one
    else), the file is a regular file of the user's (not a link) that no one else can
    write, its SHA-256 is the one recorded when it was built, and it holds ``name``. The
    bytes checked are the bytes loaded: the descriptor that was hashed is the one opened
    (``/proc/self/fd``, kept open while the process runs), so the file cannot be swapped
    in between.
    """
    if private_folder(lib.parent, create=False) is None:
        return None
    try:
        want = os.read(fd := open_private_file(_digest_file(lib)), 128).decode().strip()
        os.close(fd)
        fd = open_private_file(lib)
    except (OSError, UnicodeDecodeError):
        return None
    try:
        h = hashlib.sha256()
        while chunk := os.read(fd, 1 << 20):
            h.update(chunk)
        if h.hexdigest() != want:
            logger.info("%s does not match its recorded digest; it is built again", lib)
            return None
        where = _PROC_FD / str(fd) if _PROC_FD.is_dir() else lib
        handle = ctypes.CDLL(str(where))
        if not hasattr(handle, name):
            return None
        _LOADED_FDS.append(fd)
        fd = -1
        return handle
    except OSError:
        return None
    finally:
        if fd >= 0:
            os.close(fd)


class NativeFunction:
    """One generated function, loaded once; calls are not thread-safe (one work buffer).

    Args:
        library: the shared library.
        name: the function's name in it.
        sizes: ``(sz_arg, sz_res, sz_iw, sz_w)`` as the CasADi function reports them.
        shapes_in: each input's (rows, columns), for the checks in :meth:`call_at`.
        shape_out: the single output's (rows, columns).
    """

    def __init__(self, library: Path, name: str, sizes: tuple[int, int, int, int],
                 shapes_in: tuple[tuple[int, int], ...], shape_out: tuple[int, int]) -> None:
        handle = load_library(library, name)
        if handle is None:
            raise OSError(f"{library} is not a library hexaplan built (see load_library)")
        self._lib = handle
        self._fn = getattr(self._lib, name)
        self._fn.restype = ctypes.c_int
        self._fn.argtypes = [ctypes.c_void_p] * 4 + [ctypes.c_int]
        sz_arg, sz_res, sz_iw, sz_w = sizes
        self._arg = (ctypes.c_void_p * max(sz_arg, 1))()
        self._res = (ctypes.c_void_p * max(sz_res, 1))()
        self._iw = np.zeros(max(sz_iw, 1), dtype=np.int64)
        self._w = np.zeros(max(sz_w, 1))
        self._sizes_in = tuple(r * c for r, c in shapes_in)
        self._size_out = shape_out[0] * shape_out[1]
        self.name = name

    def call_at(self, inputs: tuple[tuple[Array, int], ...], out: tuple[Array, int]) -> None:
        """Evaluate on ``(array, first element)`` pairs, writing the result into ``out``.

        Each array is C-contiguous float64 and holds its block at that flat offset.

        Raises:
            ValueError: an array that is not C-contiguous float64, or too short.
            RuntimeError: the function returned an error code.
        """
        for i, ((a, at), size) in enumerate(zip(inputs, self._sizes_in, strict=True)):
            self._arg[i] = _address(a, at, size)
        self._res[0] = _address(out[0], out[1], self._size_out)
        code = self._fn(ctypes.addressof(self._arg), ctypes.addressof(self._res),
                        self._iw.ctypes.data, self._w.ctypes.data, 0)
        if code != 0:
            raise RuntimeError(f"{self.name} returned {code}")


def _address(a: Array, at: int, size: int) -> int:
    if a.dtype != np.float64 or not a.flags.c_contiguous or at < 0 or at + size > a.size:
        raise ValueError(f"need a C-contiguous float64 array with {size} values from {at}")
    return int(a.ctypes.data) + 8 * at
