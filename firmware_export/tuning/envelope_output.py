"""The files an envelope writes: ``envelope.json`` and ``envelope.png``."""

from __future__ import annotations

from firmware_export.tuning.tune_plots import envelope_png
from gaits.infra.output_folder import json_file
from planner.speed_envelope import Envelope, envelope_json

__all__ = ["envelope_files"]


def envelope_files(env: Envelope) -> dict[str, bytes]:
    """``envelope.json`` and its polar plot ``envelope.png``."""
    return {"envelope.json": json_file(envelope_json(env)), "envelope.png": envelope_png(env)}
