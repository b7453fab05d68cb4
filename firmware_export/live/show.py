"""What a connected controller is sent: an export's frames as its command bytes, in segments.

An export folder (or the files of an export made in this process) for the ``ssc32`` or
``maestro`` target holds the controller's stream as exported: ``<name>.ssc32.txt`` is one
``#<ch>P<us>...T<ms>`` line (ending CR) a frame, ``<name>.maestro.bin`` one run of 0x9F
commands a frame. The stream is cut into frames exactly as written, never rebuilt, so the
port receives the export byte for byte. The manifest's segment table says what may follow
what.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from firmware_export.routes import Routes, routes_for
from firmware_export.table import SegmentRow
from firmware_export.targets.maestro import channel_runs
from gaits.infra.errors import HexaplanError, option
from gaits.infra.input_files import parse_json_bounded, read_bytes_bounded

__all__ = ["Show", "PROTOCOLS", "PLAYERS", "show_of", "load_export_files"]

#: The live protocols and the export target each streams (or commands).
PROTOCOLS = {"ssc32": "ssc32", "maestro": "maestro", "pic18-player": "pic18-player",
             "avr-player": "avr-player"}
#: The protocols of library players: command bytes out, reported segments in.
PLAYERS = ("pic18-player", "avr-player")
#: The stream file of each streamed protocol.
STREAMS = {"ssc32": ".ssc32.txt", "maestro": ".maestro.bin"}
#: Largest export file read [bytes].
MAX_FILE_BYTES = 256 << 20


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


def load_export_files(folder: Path) -> dict[str, bytes]:
    """An export folder's files (its manifest's list), each read with a bound."""
    manifest = parse_json_bounded(read_bytes_bounded(folder / "manifest.json",
                                                     "manifest.json").decode())
    names = sorted(manifest.get("files") or {}) + ["manifest.json"]
    return {n: read_bytes_bounded(folder / n, n, MAX_FILE_BYTES) for n in names}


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


def show_of(files: Mapping[str, bytes], protocol: str, robot_name: str | None = None) -> Show:
    """The show of an export's files for ``protocol``.

    Raises:
        HexaplanError: an export for another controller or robot, or inconsistent files.
    """
    if protocol not in PROTOCOLS:
        raise HexaplanError(f"protocol: got {protocol!r}; expected one of "
                            f"{', '.join(PROTOCOLS)}")
    manifest = parse_json_bounded(files["manifest.json"].decode())
    target = PROTOCOLS[protocol]
    if target not in manifest.get("targets", []):
        raise HexaplanError(f"manifest.json: targets {manifest.get('targets')}; expected an "
                            f"export for the {target} target (export it with "
                            f"{option('targets')} {target})")
    if robot_name is not None and manifest.get("robot") != robot_name:
        raise HexaplanError(f"manifest.json: robot {manifest.get('robot')!r}; expected "
                            f"{robot_name!r}, the robot file's (an export for another robot)")
    segs = manifest.get("segments") or []
    rows = tuple(SegmentRow(s["name"], s["kind"], s["from"], s["to"], s["first_frame"],
                            s["frames"], tuple(s["next_index"])) for s in segs)
    name = _table_name(files, manifest, protocol)
    kind = ("walk" if "spec" in manifest else
            "sequence" if "sequence" in manifest else "library")
    player = manifest.get("player") or {}
    routes = None if kind == "walk" else routes_for(rows, name, player.get("commands"))
    return Show(name, protocol, _frames(manifest, files, protocol, name), rows, kind, routes,
                manifest["frame_period_us"] / 1e6, _release(manifest, protocol), manifest)


def _table_name(files: Mapping[str, bytes], manifest: Mapping[str, Any], protocol: str) -> str:
    """The table's name: its stream file's stem, else the spec's or library's name."""
    ext = STREAMS.get(protocol)
    stream = [n for n in files if ext and n.endswith(ext)]
    if stream:
        return stream[0][:-len(ext or "")]
    source = manifest.get("spec") or manifest.get("library") or {}
    return str(source.get("name", "show"))
