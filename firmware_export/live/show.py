"""What a connected controller is sent: an export's frames as its command bytes, in segments.

An export folder (or the files of an export made in this process) for the ``ssc32`` or
``maestro`` target holds the controller's stream as exported: ``<name>.ssc32.txt`` is one
``#<ch>P<us>...T<ms>`` line (ending CR) a frame, ``<name>.maestro.bin`` one run of 0x9F
commands a frame. The stream is cut into frames exactly as written, never rebuilt, so the
port receives the export byte for byte. The manifest's segment table says what may follow
what.

A show is made only of a verified export (:func:`~firmware_export.verified_export.verify_export`:
manifest, checksum, hashes, robot, segment table), and the stream itself is read back
before anything is sent (:func:`stream_pulses`): every frame one command per servo, on
the robot's channels in order, with the frame period; its pulses within one step of
``frames.bin``'s and, as the robot's joint angles, within every servo limit and the
robot's clearances (:mod:`firmware_export.frame_limits`).
"""

from __future__ import annotations

import re
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt

from firmware_export.live.protocols import PLAYERS, PROTOCOLS, STREAMS
from firmware_export.routes import MAX_SEGMENTS, Routes, routes_for
from firmware_export.table import SegmentRow
from firmware_export.targets.maestro import channel_runs
from firmware_export.verified_export import VerifiedExport
from gaits.infra.errors import HexaplanError, option
from planner.model.robot import Robot

__all__ = ["Show", "PROTOCOLS", "PLAYERS", "show_of", "stream_pulses"]

Array = npt.NDArray[np.float64]



@dataclass(frozen=True)
class Show:
    """An export ready to send.

    Attributes:
        name: the table's name.
        protocol: a key of :data:`PROTOCOLS`.
        frames: each frame's bytes for the controller (none for the PIC18 player).
        rows: the segment table.
        kind: ``walk``, ``library`` or ``sequence``.
        routes: a library's (or sequence's) goals and routes; None for a walk.
        period_s: the frame period [s].
        release: bytes that stop every servo's pulses (empty: the protocol has none).
        manifest: the export's manifest.
    """

    name: str
    protocol: str
    frames: tuple[bytes, ...]
    rows: tuple[SegmentRow, ...]
    kind: str
    routes: Routes | None
    period_s: float
    release: bytes
    manifest: Mapping[str, Any]

    def segment(self, name: str) -> int:
        """The index of the segment called ``name``."""
        for i, r in enumerate(self.rows):
            if r.name == name:
                return i
        raise HexaplanError(f"{self.name}: no segment {name!r}")


def _frames(manifest: Mapping[str, Any], files: Mapping[str, bytes], protocol: str,
            name: str) -> tuple[bytes, ...]:
    n = int(manifest["frames"])
    if protocol == "ssc32":
        data = files.get(f"{name}.ssc32.txt")
        if data is None:
            raise HexaplanError(f"{name}: the export has no {name}.ssc32.txt; expected an "
                                f"export with {option('targets')} ssc32")
        frames = tuple(line + b"\r" for line in data.split(b"\r")[:-1])
    elif protocol == "maestro":
        data = files.get(f"{name}.maestro.bin")
        if data is None:
            raise HexaplanError(f"{name}: the export has no {name}.maestro.bin; expected an "
                                f"export with {option('targets')} maestro")
        channels = tuple(s["channel"] for s in manifest["servo_order"])
        size = sum(3 + 2 * count for _, count in channel_runs(channels))
        frames = tuple(data[k:k + size] for k in range(0, len(data), size))
    else:
        return ()
    if len(frames) != n:
        raise HexaplanError(f"{name}: {len(frames)} frames in the {protocol} stream; expected "
                            f"the manifest's {n}")
    return frames


def _release(manifest: Mapping[str, Any], protocol: str) -> bytes:
    channels = [s["channel"] for s in manifest["servo_order"]]
    if protocol == "ssc32":
        return ("".join(f"#{c}P0" for c in channels) + "\r").encode()
    if protocol == "maestro":  # Set Target 0: stop sending pulses on the channel
        return b"".join(bytes([0x84, c, 0, 0]) for c in channels)
    return b""


def show_of(verified: VerifiedExport, protocol: str, robot: Robot,
            name: str = "the export") -> Show:
    """The show of a verified export for ``protocol``, its stream read back and checked.

    Raises:
        HexaplanError: an export for another controller, or a stream that is not the
            export's frames or breaks a limit (one line naming the stream, the frame and
            what was expected).
    """
    if protocol not in PROTOCOLS:
        raise HexaplanError(f"protocol: got {protocol!r}; expected one of "
                            f"{', '.join(PROTOCOLS)}")
    files, manifest = verified.files, verified.manifest
    target = PROTOCOLS[protocol]
    if target not in manifest["targets"]:
        raise HexaplanError(f"{name}: manifest.json: targets {manifest['targets']}; expected "
                            f"an export for the {target} target (export it with "
                            f"{option('targets')} {target})")
    segs = manifest["segments"]
    rows = tuple(SegmentRow(s["name"], s["kind"], s["from"], s["to"], s["first_frame"],
                            s["frames"], tuple(s["next_index"])) for s in segs)
    table = _table_name(files, manifest, protocol)
    kind = ("walk" if "spec" in manifest else
            "sequence" if "sequence" in manifest else "library")
    player = manifest.get("player") or {}
    commands = player.get("commands", manifest.get("commands"))
    if commands is not None and not (isinstance(commands, dict) and all(
            isinstance(k, str) and isinstance(v, str) for k, v in commands.items())):
        raise HexaplanError(f"{name}: manifest.json: commands: expected a mapping of goals "
                            "to command characters")
    is_player = protocol in PLAYERS
    routes = None if kind == "walk" else routes_for(
        rows, table, commands, MAX_SEGMENTS if is_player else None, is_player)
    frames = _frames(manifest, files, protocol, table)
    if frames:
        stream_pulses(verified, frames, protocol, robot, f"{table}{STREAMS[protocol]}")
    return Show(table, protocol, frames, rows, kind, routes,
                manifest["frame_period_us"] / 1e6, _release(manifest, protocol), manifest)


def _ssc32_pulses(frames: tuple[bytes, ...], channels: tuple[int, ...], period_ms: int,
                  stream: str) -> Array:
    want = re.compile(rb"".join(rb"#%dP(\d{1,4})" % c for c in channels)
                      + rb"T%d\r" % period_ms)
    out = np.empty((len(frames), len(channels)))
    for k, line in enumerate(frames):
        m = want.fullmatch(line)
        if m is None:
            raise HexaplanError(f"{stream}: frame {k}: got {line[:60]!r}; expected "
                                f"#<ch>P<us> for channels {list(channels)} in order, then "
                                f"T{period_ms} and CR")
        out[k] = [int(g) for g in m.groups()]
    return out


def _maestro_pulses(frames: tuple[bytes, ...], channels: tuple[int, ...], stream: str
                    ) -> Array:
    out = np.empty((len(frames), len(channels)))
    runs = channel_runs(channels)
    for k, data in enumerate(frames):
        at, col = 0, 0
        for first, count in runs:
            head = bytes(data[at:at + 3])
            if head != bytes([0x9F, count, channels[first]]):
                raise HexaplanError(f"{stream}: frame {k}: got {head.hex(' ')}; expected "
                                    f"9f {count:02x} {channels[first]:02x} (Set Multiple "
                                    f"Targets of channels {channels[first]}-"
                                    f"{channels[first] + count - 1})")
            at += 3
            for _ in range(count):
                lo, hi = data[at], data[at + 1]
                if lo > 0x7F or hi > 0x7F:
                    raise HexaplanError(f"{stream}: frame {k}: got target bytes {lo:02x} "
                                        f"{hi:02x}; expected 7-bit bytes")
                out[k, col] = ((hi << 7) | lo) / 4.0
                at, col = at + 2, col + 1
        if at != len(data):
            raise HexaplanError(f"{stream}: frame {k}: {len(data)} bytes; expected {at}")
    return out


def stream_pulses(verified: VerifiedExport, frames: tuple[bytes, ...], protocol: str,
                  robot: Robot, stream: str) -> Array:
    """The pulses [µs] (n, 18) a stream sends, robot-file order, checked as they are sent.

    Each frame is parsed strictly (one command per servo on the manifest's channels, in
    order, with the frame period); each pulse must be within one step (``frames.bin``'s
    plus the stream's own) of ``frames.bin``'s, and the pulses, as the robot's joint
    angles, within every limit :func:`~firmware_export.frame_limits.frame_findings` checks.

    Raises:
        HexaplanError: the first frame that is not.
    """
    from firmware_export.frame_limits import frame_findings

    manifest = verified.manifest
    order = manifest["servo_order"]
    channels = tuple(int(s["channel"]) for s in order)
    if protocol == "ssc32":
        sent, grid_us = _ssc32_pulses(frames, channels,
                                      manifest["frame_period_us"] // 1000, stream), 1.0
    else:
        sent, grid_us = _maestro_pulses(frames, channels, stream), 0.25
    decoded = verified.decoded
    tolerance = float(manifest["pulse_model"]["step_us"]) + grid_us + 1e-9
    gap = np.abs(sent - decoded.pulses_us)
    if np.any(gap > tolerance):
        k, c = (int(v) for v in np.argwhere(gap > tolerance)[0])
        raise HexaplanError(f"{stream}: frame {k}: channel {channels[c]} gets "
                            f"{sent[k, c]:g} us; expected {decoded.pulses_us[k, c]:g} us "
                            f"(frames.bin) within {tolerance:g} us")
    col = {key: np.array([float(s[key]) for s in order])
           for key in ("zero_deg", "direction", "center_us", "trim_us", "deg_per_us")}
    deg = col["zero_deg"] + col["direction"] * (sent - col["center_us"] - col["trim_us"]) \
        * col["deg_per_us"]
    idx = [decoded.labels.index(j.label) for j in robot.joints]
    segments = decoded.segments if decoded.loop is None else ()
    found = frame_findings(np.radians(deg[:, idx]), robot, sent[:, idx], segments,
                           decoded.loop)
    if not found.ok:
        raise HexaplanError(f"{stream}: {found.lines[0]}; expected every frame sent within "
                            "the robot's limits")
    out: Array = sent[:, idx]
    return out


def _table_name(files: Mapping[str, bytes], manifest: Mapping[str, Any], protocol: str) -> str:
    """The table's name: its stream file's stem, else the spec's or library's name."""
    ext = STREAMS.get(protocol)
    stream = [n for n in files if ext and n.endswith(ext)]
    if stream:
        return stream[0][:-len(ext or "")]
    source = manifest.get("spec") or manifest.get("library") or {}
    return str(source.get("name", "show"))
