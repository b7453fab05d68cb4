"""The rounding modes' names (no imports: the command line offers them as its choices).

``limits`` keeps every speed and acceleration within the servo limits by choosing the
floor or ceiling of each frame (:mod:`firmware_export.rounding.limit_rounding`); the others
round each frame on its own (:mod:`firmware_export.rounding.quantise`).
"""

from typing import Literal

__all__ = ["ROUNDING", "SEQUENCE_ROUNDING", "Rounding"]

#: Modes that round each frame on its own (usable on any set of poses).
ROUNDING: tuple[str, ...] = ("nearest", "truncate", "foot")
#: Every mode, for frame sequences; ``limits`` first, the default.
SEQUENCE_ROUNDING: tuple[str, ...] = ("limits", *ROUNDING)
#: A rounding mode.
Rounding = Literal["limits", "nearest", "truncate", "foot"]
