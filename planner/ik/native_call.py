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

__all__ = ["NativeFunction", "compile_shared_object", "cache_dir"]

Array = npt.NDArray[np.float64]
logger = logging.getLogger(__name__)


def cache_dir(tag: str) -> Path:
    """Where compiled libraries of ``tag`` (e.g. the code generator's version) are kept.

    ``$HEXAPLAN_CACHE_DIR``, else ``$XDG_CACHE_HOME/hexaplan`` or ``~/.cache/hexaplan``.
    """
    root = os.environ.get("HEXAPLAN_CACHE_DIR")
    base = Path(root) if root else Path(os.environ.get("XDG_CACHE_HOME",
                                                       Path.home() / ".cache")) / "hexaplan"
    return base / tag


def compile_shared_object(name: str, source: str, tag: str) -> Path | None:
    """The shared library of C ``source``, compiled once with ``$CC`` (default ``cc``).

    Libraries are cached in :func:`cache_dir` under a hash of the source and written
    whole (built in a temporary folder, then renamed), so concurrent or killed builds
    never leave a partial library; a cached file that does not load (damaged, or built
    elsewhere) is built again. None when no compiler works (logged).
    """
    try:
        key = hashlib.sha256(source.encode()).hexdigest()[:16]
        folder = cache_dir(tag)
        lib = folder / f"{name}_{key}.so"
        if not _loads(lib, name):
            folder.mkdir(parents=True, exist_ok=True)
            with tempfile.TemporaryDirectory(dir=folder) as tmp:
                c_file = Path(tmp) / f"{name}.c"
                c_file.write_text(source)
                built = Path(tmp) / lib.name
                subprocess.run([os.environ.get("CC", "cc"), "-O2", "-shared", "-fPIC", "-o",
                                str(built), str(c_file)], check=True, capture_output=True,
                               timeout=120)
                os.replace(built, lib)
        if not _loads(lib, name):
            raise OSError(f"{lib} does not load")
        return lib
    except (OSError, subprocess.SubprocessError) as err:
        logger.info("%s is not compiled (%s); it runs interpreted", name, err)
        return None


def _loads(lib: Path, name: str) -> bool:
    """Whether ``lib`` exists, loads and holds ``name``."""
    try:
        return lib.is_file() and hasattr(ctypes.CDLL(str(lib)), name)
    except OSError:
        return False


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
        self._lib = ctypes.CDLL(str(library))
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
