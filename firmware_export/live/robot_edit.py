"""Write calibrated ``trim_us`` and ``direction`` values back into a robot file, in place.

Only the values change: each is found at its key's line and column (the YAML parser's own
positions) and its number replaced; a ``trim_us`` the joint does not have yet is added to
its mapping (``, trim_us: 3.0`` before a flow mapping's closing brace, or a line of its own
in a block mapping). Comments, key order, spacing, anchors and every other byte stay. The
edited text is parsed again and must hold exactly the new values, or nothing is written.
"""

from __future__ import annotations

import re
from collections.abc import Mapping
from pathlib import Path

from gaits.infra.errors import HexaplanError
from gaits.infra.yaml_source import parse_yaml

__all__ = ["edit_joints", "format_trim"]

Changes = Mapping[tuple[str, str], Mapping[str, float]]
_NUMBER = re.compile(r"[-+]?(\d+(\.\d*)?|\.\d+)([eE][-+]?\d+)?")


def format_trim(value: float) -> str:
    """A trim as the file writes it: µs, one decimal at least (``3.0``, ``-12.5``)."""
    text = f"{value:.3f}".rstrip("0")
    return text + "0" if text.endswith(".") else text


def _offset(lines: list[str], line: int, col: int) -> int:
    return sum(len(s) for s in lines[:line - 1]) + col - 1


def _replace_value(text: str, at: int, key: str, value: str) -> str:
    m = re.compile(rf"{re.escape(key)}\s*:\s*").match(text, at)
    if m is None:
        raise HexaplanError(f"{key}: not found where the parser put it")
    n = _NUMBER.match(text, m.end())
    if n is None:
        raise HexaplanError(f"{key}: its value is not a plain number")
    return text[:n.start()] + value + text[n.end():]


def _insert_trim(text: str, joint_at: int, value: str) -> str:
    """Add ``trim_us`` to the joint's mapping that starts after the key at ``joint_at``."""
    m = re.compile(r"\w+\s*:\s*").match(text, joint_at)
    if m is None:
        raise HexaplanError("joint: not found where the parser put it")
    if text[m.end()] == "{":                     # a flow mapping: before its brace
        depth, k = 0, m.end()
        while k < len(text):
            if text[k] in "{[":
                depth += 1
            elif text[k] in "}]":
                depth -= 1
                if depth == 0:
                    return text[:k] + f", trim_us: {value}" + text[k:]
            k += 1
        raise HexaplanError("joint: its flow mapping does not close")
    # a block mapping: a line of its own, indented as the joint's first key
    rest = text[m.end():]
    first = re.search(r"\n( +)\S", rest)
    if first is None:
        raise HexaplanError("joint: an empty mapping")
    indent = first.group(1)
    end = m.end() + first.start()
    lines_after = rest[first.start():].split("\n")
    used = 1
    while used < len(lines_after) and (lines_after[used].startswith(indent)
                                       or not lines_after[used].strip()):
        used += 1
    cut = end + len("\n".join(lines_after[:used]))
    return text[:cut] + f"\n{indent}trim_us: {value}" + text[cut:]


def edit_joints(text: str, path: Path, changes: Changes) -> str:
    """``text`` with each joint's ``trim_us`` and ``direction`` set as ``changes`` says.

    ``changes``: (leg, joint) -> {"trim_us": µs, "direction": 1 or -1} (either or both).

    Raises:
        HexaplanError: the file's layout hides a value (nothing is changed).
    """
    out = text
    for (leg, joint), values in sorted(changes.items()):
        for key in ("direction", "trim_us"):
            if key not in values:
                continue
            value = format_trim(values[key]) if key == "trim_us" else str(int(values[key]))
            doc = parse_yaml(out, path)
            lines = out.splitlines(keepends=True)
            where = ("legs", leg, "joints", joint, key)
            if where in doc.marks:
                out = _replace_value(out, _offset(lines, *doc.marks[where]), key, value)
            elif key == "trim_us":
                jpos = doc.marks[("legs", leg, "joints", joint)]
                out = _insert_trim(out, _offset(lines, *jpos), value)
            else:
                raise HexaplanError(f"legs.{leg}.joints.{joint}.direction: not in the file")
    check = parse_yaml(out, path).data
    for (leg, joint), values in changes.items():
        got = check["legs"][leg]["joints"][joint]
        for key, want in values.items():
            if key not in got or abs(float(got[key]) - float(want)) > 1e-9:
                raise HexaplanError(f"legs.{leg}.joints.{joint}.{key}: the edit did not hold "
                                    f"(got {got.get(key)!r}); the file was not changed")
    return out
