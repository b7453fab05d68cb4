"""A library's walking moves: each merged over the shared defaults into a gait spec.

Keys a library fixes itself (the robot, the name, the cycle count and the start and stop
flags) are refused in a move and in the defaults; the merged move is validated as a gait
spec with the source position of every key taken from the move, or from the defaults it
came from, and errors name ``moves.<name>.<key>`` or ``defaults.<key>``.
"""

from __future__ import annotations

import copy
from typing import Any

from gaits.infra.errors import InputError, SpecError
from gaits.infra.yaml_source import KeyPath, YamlDocument
from gaits.spec import GaitSpec, build_gait_spec

__all__ = ["move_spec"]


def _merge(base: Any, over: Any) -> Any:
    """``over`` merged into ``base``, mappings key by key (a copy)."""
    if isinstance(base, dict) and isinstance(over, dict):
        out = copy.deepcopy(base)
        for k, v in over.items():
            out[k] = _merge(base[k], v) if k in base else copy.deepcopy(v)
        return out
    return copy.deepcopy(over)


def _keys(data: Any, prefix: KeyPath = ()) -> list[KeyPath]:
    out: list[KeyPath] = [prefix]
    if isinstance(data, dict):
        for k, v in data.items():
            out += _keys(v, (*prefix, k))
    elif isinstance(data, list):
        for i, v in enumerate(data):
            out += _keys(v, (*prefix, i))
    return out


_FIXED_BY_LIBRARY = {("cycle", "count"): "a sequence sets the cycles of a move",
                     ("cycle", "start_from_standing"): "the library plans every start",
                     ("cycle", "end_standing"): "the library plans every stop",
                     ("name",): "the move's key names it", ("robot",): "the library's robot",
                     ("tune",): "hexaplan tune takes a gait spec, not a library"}


def move_spec(doc: YamlDocument, name: str, raw: dict[str, Any]) -> GaitSpec:
    """Validate a walking move merged over the defaults into a :class:`GaitSpec`."""
    own: KeyPath = ("moves", name)
    _refuse_fixed_keys(doc, own, raw)
    defaults = doc.data.get("defaults") or {}
    merged = _merge(defaults, raw)
    cycle = merged.setdefault("cycle", {})
    if isinstance(cycle, dict):
        cycle.update(count=1, start_from_standing=True, end_standing=True)
    merged["robot"] = doc.data["robot"]
    merged["name"] = name
    marks = _merged_marks(doc, own, merged)
    sub = YamlDocument(merged, doc.path, marks)
    try:
        return build_gait_spec(sub)
    except InputError as err:
        text = err.key
        first: KeyPath = tuple(text.split(".")) if text else ()
        prefix = "moves." + name if not text or (*own, *first[:1]) in doc.marks or \
            first[:1] == ("cycle",) else "defaults"
        if first[:1] == ("robot",):
            prefix = ""
        raise err.rekeyed(prefix) from None


def _refuse_fixed_keys(doc: YamlDocument, own: KeyPath, raw: dict[str, Any]) -> None:
    """A move and the defaults may not set what the library fixes (cycles, name, robot)."""
    for sub, origin in ((raw, own), (doc.data.get("defaults") or {}, ("defaults",))):
        for key, why in _FIXED_BY_LIBRARY.items():
            probe = sub
            for part in key:
                probe = probe.get(part) if isinstance(probe, dict) else None
            if probe is not None:
                dotted = ".".join(map(str, (*origin, *key)))
                raise SpecError(doc.locate((*origin, *key)), dotted, probe,
                                f"no such key in a library ({why})",
                                problem="not allowed in a library")


def _merged_marks(doc: YamlDocument, own: KeyPath, merged: dict[str, Any]
                  ) -> dict[KeyPath, tuple[int, int]]:
    """Where each key of the merged move was written: the move's own, else the defaults'."""
    marks: dict[KeyPath, tuple[int, int]] = {}
    origins: tuple[KeyPath, ...] = (own, ("defaults",))
    for path in _keys(merged):
        for origin in origins:
            if (*origin, *path) in doc.marks and path:
                marks[path] = doc.marks[(*origin, *path)]
                break
    for path, pos in doc.marks.items():
        if path[:1] == ("robot",):
            marks[path] = pos
    marks[()] = doc.marks.get(own, doc.marks.get((), (1, 1)))
    return marks
