"""An export verified before it is trusted: read once, checked as ``check`` checks it.

What ``check`` and ``play`` read of an export folder (or of the files of an export made in
this process): the files its manifest lists, each a plain name inside the folder, read
once (the bytes verified are the bytes used); the manifest's schema, the checksum and
every file's SHA-256, the robot's calibration and frame period, the segment table
(:mod:`firmware_export.export_checks`) and each compressed table decoded against its frames
(:mod:`firmware_export.compressed_check`); then its frames in the robot's joint order.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from types import MappingProxyType
from typing import Any

import numpy as np

from firmware_export.compressed_check import verify_compressed
from firmware_export.export_checks import (
    listed_files,
    verify_files,
    verify_robot,
    verify_segments,
)
from firmware_export.readback import MANIFEST_MODEL, Decoded, decode, manifest_of, robot_order
from gaits.infra.errors import SourceLocation
from gaits.infra.input_files import read_bytes_bounded
from gaits.infra.validation import validate
from planner.errors import FrameDataError
from planner.frames_io import FrameFile
from planner.model.robot import Robot

__all__ = ["VerifiedExport", "read_verified", "verify_export", "read_export_frames",
           "read_export_segments"]


@dataclass(frozen=True)
class VerifiedExport:
    """An export read once and verified as ``check`` verifies it, before it is trusted.

    Attributes:
        files: every file the manifest lists, and ``manifest.json``, as read and hashed.
        manifest: the manifest as plain data (validated).
        frames: the frames in robot-file order (angles [rad], pulses [µs]).
        decoded: the decoded export (its segment table and loop).
    """

    files: Mapping[str, bytes]
    manifest: dict[str, Any]
    frames: FrameFile
    decoded: Decoded


def read_verified(folder: str | Path, robot: Robot) -> VerifiedExport:
    """An export folder read and verified (:func:`verify_export`); nothing outside it read.

    Raises:
        FrameDataError: unreadable, inconsistent, tampered or for another robot.
    """
    folder = Path(folder)
    data = read_bytes_bounded(folder / "manifest.json", "a readable manifest.json",
                              error=FrameDataError)
    manifest, doc = manifest_of(data, folder / "manifest.json")
    validate(doc, MANIFEST_MODEL, error=FrameDataError)
    files = listed_files(folder, manifest, doc)
    files["manifest.json"] = data                # the bytes parsed are the bytes verified
    return verify_export(files, robot, folder)


def verify_export(files: Mapping[str, bytes], robot: Robot, folder: Path | None = None
                  ) -> VerifiedExport:
    """An export's files verified: manifest, checksum, hashes, robot, segment table.

    ``folder`` only names the files in messages. Everything ``check`` verifies of an
    export folder before its limits (:mod:`firmware_export.export_checks`).

    Raises:
        FrameDataError: any inconsistency (one line naming the file and the key).
    """
    where = folder or Path(".")
    if "manifest.json" not in files or "frames.bin" not in files:
        raise FrameDataError(SourceLocation(where / "manifest.json"), "files", None,
                             "an export's manifest.json and frames.bin")
    manifest, doc = manifest_of(files["manifest.json"], where / "manifest.json")
    decoded = decode(manifest, files["frames.bin"], doc, where / "frames.bin")
    if not decoded.checksum_ok:
        raise FrameDataError(SourceLocation(where / "frames.bin"), "checksum", None,
                             "the CRC in manifest.json",
                             problem="frames.bin does not match the manifest's checksum")
    verify_files(files, manifest, doc)
    verify_robot(manifest, doc, robot)
    verify_segments(manifest, doc, decoded.steps)
    verify_compressed(files, manifest, doc, decoded.steps)
    try:
        order = robot_order(decoded, robot)
    except FrameDataError as err:
        raise FrameDataError(SourceLocation(where / "manifest.json"), err.key, err.value,
                             err.expected, problem="the export's servos are not the "
                             "robot's") from None
    frames = FrameFile(np.radians(decoded.angles_deg[:, order]), decoded.pulses_us[:, order],
                       "step")
    return VerifiedExport(MappingProxyType(dict(files)), manifest, frames, decoded)



def read_export_frames(folder: str | Path, robot: Robot) -> tuple[FrameFile, tuple[int, int]
                                                                   | None]:
    """Frames of an export folder in robot-file joint order, and its loop.

    (:func:`read_export_segments` also gives the segment table.)

    The checksum must match and the servos must be the robot's.

    Raises:
        FrameDataError: unreadable, inconsistent or corrupt export.
    """
    frames, decoded = _export_frames(Path(folder), robot)
    return frames, decoded.loop


def read_export_segments(folder: str | Path, robot: Robot
                         ) -> tuple[FrameFile, Decoded]:
    """Frames of an export folder in robot-file order, and the decoded export."""
    return _export_frames(Path(folder), robot)


def _export_frames(folder: Path, robot: Robot) -> tuple[FrameFile, Decoded]:
    """The frames of a verified export (:mod:`firmware_export.export_checks`)."""
    verified = read_verified(folder, robot)
    return verified.frames, verified.decoded
