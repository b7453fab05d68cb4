"""The planning cache's entry format: data only (JSON and numpy arrays), never code.

An entry is a JSON tree and a list of arrays (``.npy`` records, read with
``allow_pickle=False``), so reading one can build only:

- JSON scalars, bytes, tuples, lists, dicts (any hashable keys), frozensets, read-only
  mapping proxies and numpy scalars of a number or bool dtype;
- numpy arrays of a number or bool dtype (their write flag kept);
- instances of the classes in :data:`ALLOWED` (hexaplan's own planning records, toppra's
  spline and scipy's piecewise polynomials), filled field by field without calling any
  constructor or method of theirs (a named tuple: its generated ``__new__``).

Anything else is refused when written (:class:`CodecError`; the caller then does not
cache it) and when read (the entry is ignored and rebuilt). Objects and arrays met twice
are stored once and read back as one object, as they were. Depth is bounded
(:data:`MAX_DEPTH`).
"""

from __future__ import annotations

import dataclasses
import importlib
import io
import json
import struct
from types import MappingProxyType
from typing import Any

import numpy as np

__all__ = ["encode", "decode", "CodecError", "ALLOWED", "MAX_DEPTH"]

#: Deepest nesting of an entry (objects in objects).
MAX_DEPTH = 64
#: Most arrays in one entry.
MAX_ARRAYS = 100_000
#: The classes an entry may hold: hexaplan's planning records, toppra's spline and
#: scipy's piecewise polynomials (``module:qualname``).
ALLOWED = frozenset({
    "gaits.body_motion:SpeedProfile",
    "gaits.library.body_blend:BodyBlend",
    "gaits.library.pose_blend:Pose",
    "gaits.library.pose_blend:PoseBlendPath",
    "gaits.library.transition:TransitionPath",
    "gaits.library.transition:_Leg",
    "gaits.patterns:Pattern",
    "gaits.schedule:Schedule",
    "gaits.schedule:_Stance",
    "gaits.schedule:_Swing",
    "gaits.swing:SwingEnds",
    "gaits.trajectory:FootPath",
    "gaits.trajectory:FootTrajectory",
    "gaits.trajectory:GaitGeometry",
    "gaits.trajectory:_Periodic",
    "gaits.trajectory:_Walk",
    "planner.checks.safety:SafetyReport",
    "planner.ik.joint_path:JointPath",
    "planner.ik.joint_path:JointSegment",
    "planner.library.library_paths:BlendPaths",
    "planner.library.segments:Segment",
    "planner.timing.parameterisation:Binding",
    "planner.timing.parameterisation:Timing",
    "planner.timing.path_profile:SegmentTiming",
    "firmware_export.rounding.quantise:LegQuantisation",
    "firmware_export.rounding.quantise:Quantised",
    "firmware_export.tuning.candidate:Evaluation",
    "toppra.interpolator:SplineInterpolator",
    "scipy.interpolate._cubic:CubicSpline",
    "scipy.interpolate._cubic:CubicHermiteSpline",
    "scipy.interpolate._interpolate:PPoly",
})
_PPOLY = frozenset({"scipy.interpolate._cubic:CubicSpline",
                    "scipy.interpolate._cubic:CubicHermiteSpline",
                    "scipy.interpolate._interpolate:PPoly"})
_DTYPE_KINDS = frozenset("biuf")          # bool, signed, unsigned, float


class CodecError(ValueError):
    """A value the entry format does not hold, or bytes that are not an entry."""


def _class_path(cls: type) -> str:
    return f"{cls.__module__}:{cls.__qualname__}"


def _allowed_class(path: str) -> type:
    if path not in ALLOWED:
        raise CodecError(f"class {path} is not one an entry may hold")
    module, _, name = path.partition(":")
    cls = getattr(importlib.import_module(module), name, None)
    if not isinstance(cls, type) or _class_path(cls) != path:
        raise CodecError(f"class {path} not found")
    return cls


class _Encoder:
    def __init__(self) -> None:
        self.arrays: list[np.ndarray] = []
        self.seen: dict[int, int] = {}       # id -> ref number
        self.keep: list[Any] = []            # keeps ids unique while encoding
        self.refs = 0

    def node(self, x: Any, depth: int = 0) -> Any:
        if depth > MAX_DEPTH:
            raise CodecError(f"nested deeper than {MAX_DEPTH}")
        if x is None or isinstance(x, bool | str):
            return x
        if type(x) is int or type(x) is float:
            return x
        if isinstance(x, np.generic):
            if x.dtype.kind not in _DTYPE_KINDS:
                raise CodecError(f"numpy scalar of dtype {x.dtype}")
            return {"t": "np", "d": x.dtype.str, "v": x.item()}
        if id(x) in self.seen:
            return {"t": "ref", "i": self.seen[id(x)]}
        out = self._compound(x, depth + 1)
        self.seen[id(x)] = self.refs
        self.keep.append(x)
        self.refs += 1
        out["r"] = self.seen[id(x)]
        return out

    def _compound(self, x: Any, depth: int) -> dict[str, Any]:
        if isinstance(x, np.ndarray):
            if x.dtype.kind not in _DTYPE_KINDS or x.dtype.hasobject:
                raise CodecError(f"array of dtype {x.dtype}")
            self.arrays.append(x)
            return {"t": "array", "i": len(self.arrays) - 1, "w": bool(x.flags.writeable)}
        if type(x) is bytes:
            self.arrays.append(np.frombuffer(x, dtype=np.uint8))
            return {"t": "bytes", "i": len(self.arrays) - 1}
        if type(x) in (list, tuple, frozenset):
            return {"t": type(x).__name__, "v": [self.node(v, depth) for v in x]}
        if type(x) is dict or type(x) is MappingProxyType:
            items = [[self.node(k, depth), self.node(v, depth)] for k, v in x.items()]
            return {"t": "dict" if type(x) is dict else "proxy", "v": items}
        path = _class_path(type(x))
        _allowed_class(path)
        if path in _PPOLY:
            return {"t": "ppoly", "c": path, "v": [self.node(np.asarray(x.c), depth),
                                                    self.node(np.asarray(x.x), depth),
                                                    x.extrapolate, int(x.axis)]}
        if isinstance(x, tuple) and hasattr(x, "_fields"):
            return {"t": "named", "c": path, "v": [self.node(v, depth) for v in x]}
        if dataclasses.is_dataclass(x):
            fields = {f.name: self.node(getattr(x, f.name), depth)
                      for f in dataclasses.fields(x)}
            return {"t": "data", "c": path, "v": fields}
        state = getattr(x, "__dict__", None)
        if not isinstance(state, dict) or hasattr(type(x), "__slots__"):
            raise CodecError(f"{path} has no plain attribute dictionary")
        return {"t": "obj", "c": path, "v": {k: self.node(v, depth) for k, v in state.items()}}


def encode(value: Any) -> bytes:
    """The entry bytes of ``value``: the JSON tree's length and text, then the arrays.

    Raises:
        CodecError: ``value`` holds something the format does not (see the module).
    """
    enc = _Encoder()
    tree = json.dumps(enc.node(value), separators=(",", ":"), allow_nan=True).encode()
    out = io.BytesIO()
    out.write(struct.pack("<QQ", len(tree), len(enc.arrays)))
    out.write(tree)
    for a in enc.arrays:
        buf = io.BytesIO()
        np.lib.format.write_array(buf, np.ascontiguousarray(a), allow_pickle=False)
        out.write(struct.pack("<Q", buf.tell()))
        out.write(buf.getvalue())
    return out.getvalue()


class _Decoder:
    def __init__(self, arrays: list[np.ndarray]) -> None:
        self.arrays = arrays
        self.refs: dict[int, Any] = {}

    def node(self, n: Any, depth: int = 0) -> Any:
        if depth > MAX_DEPTH:
            raise CodecError(f"nested deeper than {MAX_DEPTH}")
        if n is None or isinstance(n, bool | int | float | str):
            return n
        if not isinstance(n, dict) or not isinstance(n.get("t"), str):
            raise CodecError("not an entry node")
        tag = n["t"]
        if tag == "ref":
            ref = n.get("i")
            if type(ref) is not int or ref not in self.refs:
                raise CodecError("a reference to nothing")
            return self.refs[ref]
        if tag == "np":
            dtype = np.dtype(str(n.get("d")))
            if dtype.kind not in _DTYPE_KINDS:
                raise CodecError(f"numpy scalar of dtype {dtype}")
            return dtype.type(n.get("v"))
        value = self._compound(tag, n, depth + 1)
        ref = n.get("r")
        if type(ref) is not int:
            raise CodecError("a node without its reference number")
        self.refs[ref] = value
        return value

    def _items(self, n: dict[str, Any]) -> list[Any]:
        items = n.get("v")
        if not isinstance(items, list):
            raise CodecError("a node without its items")
        return items

    def _compound(self, tag: str, n: dict[str, Any], depth: int) -> Any:
        if tag in ("array", "bytes"):
            return self._array(tag, n)
        if tag in ("list", "tuple", "frozenset"):
            values = [self.node(v, depth) for v in self._items(n)]
            return {"list": list, "tuple": tuple, "frozenset": frozenset}[tag](values)
        if tag in ("dict", "proxy"):
            pairs = self._items(n)
            if not all(isinstance(p, list) and len(p) == 2 for p in pairs):
                raise CodecError("a mapping item is not a pair")
            d = {self.node(k, depth): self.node(v, depth) for k, v in pairs}
            return d if tag == "dict" else MappingProxyType(d)
        cls = _allowed_class(str(n.get("c")))
        if tag == "ppoly" and _class_path(cls) in _PPOLY:
            return self._ppoly(cls, n, depth)
        if tag == "named" and issubclass(cls, tuple) and hasattr(cls, "_fields"):
            values = [self.node(v, depth) for v in self._items(n)]
            if len(values) != len(cls._fields):
                raise CodecError(f"{cls.__qualname__}: {len(values)} fields")
            return cls(*values)
        return self._object(tag, cls, n, depth)

    def _array(self, tag: str, n: dict[str, Any]) -> Any:
        i = n.get("i")
        if type(i) is not int or not 0 <= i < len(self.arrays):
            raise CodecError("an array index out of range")
        a = self.arrays[i]
        if tag == "bytes":
            return a.tobytes()
        a.setflags(write=bool(n.get("w")))
        return a

    def _ppoly(self, cls: type, n: dict[str, Any], depth: int) -> Any:
        c, x, extrapolate, axis = self._items(n)
        cv, xv = self.node(c, depth), self.node(x, depth)
        if not isinstance(cv, np.ndarray) or not isinstance(xv, np.ndarray) or \
                type(axis) is not int:
            raise CodecError("a piecewise polynomial without its arrays")
        return cls.construct_fast(cv, xv, extrapolate, axis)  # type: ignore[attr-defined]

    def _object(self, tag: str, cls: type, n: dict[str, Any], depth: int) -> Any:
        """A dataclass (``data``) or a plain object (``obj``), field by field."""
        state = n.get("v")
        if not isinstance(state, dict) or not all(isinstance(k, str) for k in state):
            raise CodecError("an object without its fields")
        if tag == "data" and dataclasses.is_dataclass(cls):
            names = [f.name for f in dataclasses.fields(cls)]
            if sorted(names) != sorted(state):
                raise CodecError(f"{cls.__qualname__}: fields {sorted(state)}")
            obj = object.__new__(cls)
            for name in names:
                object.__setattr__(obj, name, self.node(state[name], depth))
            return obj
        if tag == "obj" and not dataclasses.is_dataclass(cls):
            obj = object.__new__(cls)
            obj.__dict__.update({k: self.node(v, depth) for k, v in state.items()})
            return obj
        raise CodecError(f"a {tag!r} node of {cls.__qualname__}")


def decode(data: bytes) -> Any:
    """The value of entry bytes from :func:`encode`.

    Raises:
        CodecError: the bytes are not a whole entry, or hold what the format does not.
    """
    view = memoryview(data)
    try:
        tree_len, count = struct.unpack_from("<QQ", view, 0)
        if count > MAX_ARRAYS or 16 + tree_len > len(view):
            raise CodecError("sizes past the entry")
        tree = json.loads(bytes(view[16:16 + tree_len]))
        at = 16 + tree_len
        arrays = []
        for _ in range(count):
            size, = struct.unpack_from("<Q", view, at)
            at += 8
            if at + size > len(view):
                raise CodecError("an array past the entry")
            a = np.lib.format.read_array(io.BytesIO(bytes(view[at:at + size])),
                                         allow_pickle=False)
            if a.dtype.kind not in _DTYPE_KINDS:
                raise CodecError(f"array of dtype {a.dtype}")
            arrays.append(a)
            at += size
        if at != len(view):
            raise CodecError("bytes after the last array")
    except (struct.error, ValueError, RecursionError) as err:
        if isinstance(err, CodecError):
            raise
        raise CodecError(f"not an entry ({err})") from None
    try:
        return _Decoder(arrays).node(tree)
    except (TypeError, ValueError, AttributeError, RecursionError, ImportError) as err:
        if isinstance(err, CodecError):
            raise
        raise CodecError(f"not an entry ({type(err).__name__}: {err})") from None

