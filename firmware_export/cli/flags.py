"""How the command line shows the API's options in messages: as their flags."""

from __future__ import annotations

import re

__all__ = ["FLAGS", "as_flags"]

#: The API options error messages name (:func:`gaits.infra.errors.option`), as flags.
FLAGS = {"nearest_reachable": "--nearest-reachable", "rounding": "--rounding",
         "allow_quantisation": "--allow-quantisation", "sequence": "--sequence",
         "targets": "--target", "jobs": "--jobs", "gif_frames": "--gif-frames",
         "budget": "--budget", "pattern": "--pattern", "heading_step": "--heading-step-deg",
         "vary": "--vary", "min_margin": "--min-margin", "units": "--units",
         "feet": "--legs", "standing_mm": "--standing-mm", "forward": "--forward",
         "compress": "--no-compress", "input": "--input"}


def as_flags(message: str) -> str:
    """An error message with every option it names shown as its command-line flag."""
    return re.sub(r"`([a-z_]+)`", lambda m: FLAGS.get(m.group(1), m.group(0)), message)
