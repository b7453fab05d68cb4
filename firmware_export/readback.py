"""Decode an export folder from ``frames.bin`` and ``manifest.json`` alone."""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from firmware_export.table import crc16_ccitt
from gaits.errors import HexaplanError

Array = npt.NDArray[np.float64]


@dataclass(frozen=True)
class Decoded:
    """Frames decoded from an export.

    Attributes:
        steps: (n, channels) steps, manifest column order.
        pulses_us: (n, channels) pulses [µs].
        angles_deg: (n, channels) joint angles [deg].
        labels: ``<leg>_<joint>`` per column.
        checksum_ok: the manifest's checksum matches ``frames.bin``.
    """

    steps: npt.NDArray[np.int64]
    pulses_us: Array
    angles_deg: Array
    labels: tuple[str, ...]
    checksum_ok: bool


def read_export(out_dir: str | Path) -> Decoded:
    """Decode ``frames.bin`` with the pulse model and calibration in ``manifest.json``."""
    folder = Path(out_dir)
    try:
        manifest = json.loads((folder / "manifest.json").read_text())
        data = (folder / "frames.bin").read_bytes()
    except (OSError, json.JSONDecodeError) as err:
        raise HexaplanError(f"{folder}: not a readable hexaplan export ({err})") from err
    return decode(manifest, data)


def decode(manifest: dict[str, Any], data: bytes) -> Decoded:
    """Decode frame bytes with a manifest's pulse model and calibration."""
    model = manifest["pulse_model"]
    width = manifest["channels"]
    dtype = "<u1" if model["bytes_per_step"] == 1 else "<u2"
    steps = np.frombuffer(data, dtype=dtype).astype(np.int64).reshape(-1, width)
    pulses = model["pulse_min_us"] + steps * model["step_us"]
    order = manifest["servo_order"]
    col = {key: np.array([s[key] for s in order], dtype=float)
           for key in ("zero_deg", "direction", "center_us", "trim_us", "deg_per_us")}
    angles = col["zero_deg"] + col["direction"] * (pulses - col["center_us"] - col["trim_us"]) \
        * col["deg_per_us"]
    checksum_ok = f"0x{crc16_ccitt(data):04X}" == manifest["checksum"]["value"]
    labels = tuple(f"{s['leg']}_{s['joint']}" for s in order)
    return Decoded(steps, pulses, angles, labels, checksum_ok)
