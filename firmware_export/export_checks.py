"""An export folder verified before it is trusted: its files, its segment table, its robot.

``hexaplan check`` of an export folder reads nothing on faith:

- every file ``manifest.json`` lists (``files``: name -> SHA-256) is there, a regular file,
  and hashes to its entry;
- the manifest is of this format (``format_version``) and of the robot checked against:
  its name, its pulse model (the servo section's grid) and, column by column, each servo's
  channel, direction, zero, trim, centre, degrees per µs and limits;
- the segment table is one hexaplan writes: segments in frame order without overlap
  (a library's or a sequence's back to back over every frame), each named for its kind
  (``hold:``, ``start:``, ``loop:``, ``stop:``), moves that the manifest lists, successors
  for every segment but a walk's or a sequence's last, and every hold one pose held.

Any inconsistency is a :class:`~planner.errors.FrameDataError` (exit 2): a corrupt or
foreign export is unreadable, never reported as servo-limit findings.
"""

from __future__ import annotations

import hashlib
import math
import re
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from firmware_export.manifest import FORMAT_VERSION
from gaits.infra.input_files import read_bytes_bounded
from gaits.infra.yaml_source import YamlDocument
from planner.errors import FrameDataError
from planner.model.robot import Robot

__all__ = ["listed_files", "verify_files", "verify_robot", "verify_segments",
           "MAX_LISTED_FILE_BYTES"]

#: Largest file of an export folder whose hash is checked [bytes].
MAX_LISTED_FILE_BYTES = 256 << 20
_PLAIN_NAME = re.compile(r"^[A-Za-z0-9_][A-Za-z0-9_.-]{0,200}$")
_PREFIX = {"hold": "hold:", "start": "start:", "loop": "loop:", "stop": "stop:"}


def _fail(doc: YamlDocument, key: tuple[Any, ...], value: Any, expected: str,
          problem: str | None = None) -> FrameDataError:
    dotted = ".".join(str(k) for k in key)
    return FrameDataError(doc.locate(key), dotted, value, expected, problem=problem)


def listed_files(folder: Path, manifest: dict[str, Any], doc: YamlDocument
                 ) -> dict[str, bytes]:
    """The files the manifest lists, read from ``folder`` (each a plain name in it).

    Names are checked before anything is read: plain names of the folder itself (no
    path, no ``..``), so nothing outside the folder is ever opened.
    """
    files = manifest.get("files")
    if not isinstance(files, dict) or "frames.bin" not in files:
        raise _fail(doc, ("files",), None, "a mapping of every file to its SHA-256, "
                    "frames.bin among them")
    for name in files:
        if not isinstance(name, str) or not _PLAIN_NAME.match(name) or name == "manifest.json":
            raise _fail(doc, ("files",), name, "plain file names of the folder")
    total = 0
    out: dict[str, bytes] = {}
    for name in files:
        out[name] = read_bytes_bounded(folder / name, f"the exported file {name}",
                                       MAX_LISTED_FILE_BYTES, FrameDataError)
        total += len(out[name])
        if total > MAX_LISTED_FILE_BYTES:
            raise _fail(doc, ("files",), f"{total} bytes",
                        f"files of at most {MAX_LISTED_FILE_BYTES} bytes in all")
    return out


def verify_files(files: Mapping[str, bytes], manifest: dict[str, Any],
                 doc: YamlDocument) -> None:
    """Every file the manifest lists is in ``files`` and hashes to its entry."""
    listed = manifest.get("files")
    if not isinstance(listed, dict) or "frames.bin" not in listed:
        raise _fail(doc, ("files",), None, "a mapping of every file to its SHA-256, "
                    "frames.bin among them")
    for name, digest in listed.items():
        if not isinstance(name, str) or not _PLAIN_NAME.match(name) or name == "manifest.json":
            raise _fail(doc, ("files",), name, "plain file names of the folder")
        if not isinstance(digest, str) or not re.fullmatch(r"[0-9a-f]{64}", digest):
            raise _fail(doc, ("files", name), digest, "a SHA-256 in hex")
        data = files.get(name)
        if data is None:
            raise _fail(doc, ("files", name), name, "a file of the export",
                        problem=f"{name} is missing")
        if hashlib.sha256(data).hexdigest() != digest:
            raise _fail(doc, ("files", name), digest[:12] + "...",
                        f"the SHA-256 of {name} as it is in the folder",
                        problem=f"{name} is not the file the export wrote")


def _same(a: float, b: float) -> bool:
    return math.isclose(a, b, rel_tol=1e-9, abs_tol=1e-6)


def verify_robot(manifest: dict[str, Any], doc: YamlDocument, robot: Robot) -> None:
    """The export was made for ``robot``: name, format, pulse model, every servo's calibration.

    (The manifest's shape was validated already.)
    """
    if manifest.get("format_version") != FORMAT_VERSION:
        raise _fail(doc, ("format_version",), manifest.get("format_version"),
                    f"{FORMAT_VERSION}, the format this hexaplan reads")
    if manifest.get("robot") != robot.name:
        raise _fail(doc, ("robot",), manifest.get("robot"),
                    f"{robot.name!r}, the robot file's name (an export for another robot?)")
    period_us = robot.frame_period_s * 1e6
    if not _same(float(manifest["frame_period_us"]), period_us):
        raise _fail(doc, ("frame_period_us",), manifest["frame_period_us"],
                    f"{period_us:g}, the robot file's servo.period_ms x 1000 (an export for "
                    "another frame period?)")
    servo = robot.joints[0].servo
    model = manifest["pulse_model"]
    for key, want in (("pulse_min_us", servo.pulse_min_us), ("step_us", servo.step_us),
                      ("steps", servo.steps)):
        if not _same(float(model[key]), float(want)):
            raise _fail(doc, ("pulse_model", key), model[key],
                        f"{want:g}, the robot file's servo.{key}")
    joints = {j.label: j for j in robot.joints}
    order = manifest["servo_order"]
    for col, row in enumerate(order):
        if row.get("column") != col:
            raise _fail(doc, ("servo_order", col, "column"), row.get("column"),
                        f"{col}, its place in servo_order")
        if col and row["channel"] <= order[col - 1]["channel"]:
            raise _fail(doc, ("servo_order", col, "channel"), row["channel"],
                        f"a channel above column {col - 1}'s {order[col - 1]['channel']} "
                        "(columns in ascending servo-channel order)")
    for col, row in enumerate(order):
        joint = joints.get(f"{row['leg']}_{row['joint']}")
        if joint is None:  # pragma: no cover - the shape check names every joint
            raise _fail(doc, ("servo_order", col), row["leg"], "one of the robot's joints")
        where = f"legs.{joint.leg}.joints.{joint.name}"
        for key, want, written in (
                ("channel", joint.channel, f"{where}.channel"),
                ("direction", joint.direction, f"{where}.direction"),
                ("zero_deg", math.degrees(joint.zero_rad), f"{where}.zero_deg"),
                ("trim_us", joint.trim_us, f"{where}.trim_us"),
                ("center_us", joint.servo.center_us, "servo.center_us"),
                ("deg_per_us", joint.servo.deg_per_us, "servo.deg_per_us"),
                ("min_deg", math.degrees(joint.lower_rad), f"{where}.min_deg"),
                ("max_deg", math.degrees(joint.upper_rad), f"{where}.max_deg")):
            got = row.get(key)
            if not isinstance(got, int | float) or isinstance(got, bool) \
                    or not _same(float(got), float(want)):
                raise _fail(doc, ("servo_order", col, key), got,
                            f"{want:g}, the robot file's {written} (an export for another "
                            "robot or calibration?)")


def verify_segments(manifest: dict[str, Any], doc: YamlDocument,
                    steps: npt.NDArray[np.int64]) -> None:
    """The segment table is one hexaplan writes (see the module's docstring).

    ``steps``: (n, channels) the decoded frames, to check that a hold holds one pose.
    """
    segments = manifest.get("segments") or []
    if not segments:
        raise _fail(doc, ("segments",), [], "the segment table hexaplan writes (one segment "
                    "at least)")
    tiled = "library" in manifest or "sequence" in manifest
    _verify_loop(manifest, doc, segments, tiled, steps.shape[0])
    graph = "library" in manifest and "sequence" not in manifest   # a whole library
    moves = set(manifest.get("moves") or [])
    end = 0
    for i, seg in enumerate(segments):
        key = ("segments", i)
        first = seg["first_frame"]
        if seg.get("index", i) != i:
            raise _fail(doc, key + ("index",), seg.get("index"), f"{i}, its place in the table")
        if first < end or (tiled and first != end):
            raise _fail(doc, key + ("first_frame",), first,
                        f"frame {end}, right after segment {i - 1}" if tiled else
                        f"a frame at or after {end}, where segment {i - 1} ends (no overlap)")
        end = first + seg["frames"]
        _verify_segment_kind(doc, key, seg, "sequence" in manifest, steps)
        _verify_segment_links(doc, key, seg, moves, not graph and i == len(segments) - 1)
    if tiled and end != steps.shape[0]:
        raise _fail(doc, ("segments",), f"{end} frames",
                    f"the {steps.shape[0]} frames of frames.bin, segment after segment")
    if graph:
        refs = {k for seg in segments for k in seg["next_index"]}
        orphans = sorted(set(range(len(segments))) - refs - _entry(segments))
        if orphans:
            raise _fail(doc, ("segments", orphans[0], "name"), segments[orphans[0]]["name"],
                        "a segment that some segment leads to (or the first hold)")


def _verify_segment_links(doc: YamlDocument, key: tuple[str | int, ...], seg: dict[str, Any],
                          moves: set[str], last_of_a_run: bool) -> None:
    """A segment's moves are the manifest's, and only a run's last segment has no next."""
    for k in ("from", "to"):
        if moves and seg.get(k) not in moves:
            raise _fail(doc, key + (k,), seg.get(k), "one of the manifest's moves")
    if not seg["next_index"] and not last_of_a_run:
        raise _fail(doc, key + ("next_index",), [], "the segments that may follow it "
                    "(only a walk's or a sequence's last segment has none)")


def _verify_segment_kind(doc: YamlDocument, key: tuple[str | int, ...], seg: dict[str, Any],
                         sequence: bool, steps: npt.NDArray[np.int64]) -> None:
    """A segment's kind is the one its name says, and a hold's frames hold one pose."""
    name, kind = seg["name"], seg["kind"]
    first, count = seg["first_frame"], seg["frames"]
    base = re.sub(r"@\d+$", "", name) if sequence else name
    prefix = _PREFIX.get(kind)
    if (prefix is not None) != base.startswith(tuple(_PREFIX.values())) or \
            (prefix is not None and not base.startswith(prefix)) or \
            (kind == "transition" and "->" not in base):
        raise _fail(doc, key + ("kind",), kind, f"the kind its name {name!r} says")
    if kind == "hold" and np.any(steps[first:first + count] != steps[first]):
        raise _fail(doc, key + ("kind",), kind, "a hold to hold one pose: its frames "
                    "differ (a moving segment labelled a hold?)")


def _verify_loop(manifest: dict[str, Any], doc: YamlDocument, segments: list[dict[str, Any]],
                 tiled: bool, frames: int) -> None:
    """The loop the manifest states is its segment table's.

    A library or a sequence states none (0 to its frame count: each segment says what
    follows it); a walk's is its one ``loop`` segment, first to last frame (a walk with
    no whole cycle has no loop segment and its loop ends past its last frame).
    """
    start, end = manifest["loop_start_frame"], manifest["loop_end_frame"]
    if tiled:
        if (start, end) != (0, frames):
            raise _fail(doc, ("loop_end_frame",), end,
                        f"{frames} with loop_start_frame 0 (a library or sequence states no "
                        f"loop; got {start} to {end})")
        return
    loops = [(i, s) for i, s in enumerate(segments) if s["kind"] == "loop"]
    if not loops and end >= frames:
        return                                  # a walk with no whole cycle: no loop
    if len(loops) != 1:
        raise _fail(doc, ("segments",), f"{len(loops)} loop segments", "one loop segment "
                    "in a walk's table")
    i, seg = loops[0]
    want = (seg["first_frame"], seg["first_frame"] + seg["frames"] - 1)
    if (start, end) != want:
        key = "loop_start_frame" if start != want[0] else "loop_end_frame"
        raise _fail(doc, (key,), manifest[key],
                    f"{want[0] if key == 'loop_start_frame' else want[1]}, the "
                    f"{'first' if key == 'loop_start_frame' else 'last'} frame of segment "
                    f"{i} ({seg['name']})")


def _entry(segments: list[dict[str, Any]]) -> set[int]:
    """The segments a firmware may start in without a predecessor: the first hold."""
    return {0} if segments and segments[0]["kind"] == "hold" else set()
