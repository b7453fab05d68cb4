"""A player's compressed table verified against its export: decoded, it is the export's frames.

``hexaplan check`` of an export folder decodes every ``<name>_<target>.hxz`` it lists
(:func:`firmware_export.compression.read_hxz`: the format's structure, a complete prefix
code, every segment's bits inside its bytes and its CRC-16) and compares each segment's
frames with that target's table: ``frames.bin`` for a target on the servo section's grid,
``<name>_<target>.csv`` less the grid's first value for a target with its own grid. Any
difference is a :class:`~planner.errors.FrameDataError` (unreadable, exit 2).
"""

from __future__ import annotations

import io
from collections.abc import Mapping
from typing import Any

import numpy as np
import numpy.typing as npt

from firmware_export.compression import read_hxz
from gaits.infra.yaml_source import YamlDocument
from planner.errors import FrameDataError

__all__ = ["verify_compressed"]


def _fail(doc: YamlDocument, name: str, problem: str) -> FrameDataError:
    return FrameDataError(doc.locate(("files", name)), f"files.{name}", None,
                          "a compressed table that decodes to the export's frames",
                          problem=f"{name}: {problem}")


def _target_frames(files: Mapping[str, bytes], manifest: dict[str, Any], name: str,
                   steps: npt.NDArray[np.int64]) -> npt.NDArray[np.int64] | None:
    """The table ``name`` compresses: its own grid's CSV, or frames.bin (None: no target)."""
    own = manifest.get("target_tables") or {}
    for target in manifest.get("targets") or []:
        if not isinstance(target, str) or not name.endswith(f"_{target}.hxz"):
            continue
        if target not in own:
            return steps
        csv_name = name[:-len(".hxz")] + ".csv"
        text = files.get(csv_name)
        offset = own[target].get("grid", {}).get("unit_offset")
        if text is None or not isinstance(offset, int):
            return None
        try:
            values = np.loadtxt(io.StringIO(text.decode()), delimiter=",", skiprows=1,
                                ndmin=2)[:, 2:]
        except ValueError:
            return None
        return np.rint(values).astype(np.int64) - offset
    return None


def verify_compressed(files: Mapping[str, bytes], manifest: dict[str, Any], doc: YamlDocument,
                      steps: npt.NDArray[np.int64]) -> int:
    """Decode every listed ``.hxz`` and compare it with its table; returns how many.

    ``steps``: (n, channels) the frames of ``frames.bin``.

    Raises:
        FrameDataError: a table that does not decode, or decodes to other frames.
    """
    segments = manifest.get("segments") or []
    checked = 0
    for name in sorted(files):
        if not name.endswith(".hxz"):
            continue
        try:
            decoded, _ = read_hxz(files[name])
        except ValueError as err:
            raise _fail(doc, name, f"unreadable: {err}") from None
        table = _target_frames(files, manifest, name, steps)
        if table is None:
            raise _fail(doc, name, "no target table of the export to compare it with")
        if len(decoded) != len(segments):
            raise _fail(doc, name, f"{len(decoded)} segments; the manifest has "
                        f"{len(segments)}")
        for i, (frames, seg) in enumerate(zip(decoded, segments, strict=True)):
            first, n = seg["first_frame"], seg["frames"]
            want = table[first:first + n]
            if frames.shape != want.shape or not np.array_equal(frames, want):
                raise _fail(doc, name, f"segment {i} ({seg['name']}) decodes to other frames "
                            "than the export's")
        checked += 1
    return checked
