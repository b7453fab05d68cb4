"""Errors of the firmware export."""

from __future__ import annotations

from gaits.infra.errors import HexaplanError


class PulseRangeError(HexaplanError):
    """A frame asks a servo for a pulse outside its range.

    Attributes:
        servo: ``<leg>_<joint>``.
        channel: servo channel.
        frame: frame index.
        pulse_us: the pulse asked for [µs].
        range_us: (shortest, longest) pulse the servo model allows [µs].
    """

    def __init__(self, servo: str, channel: int, frame: int, pulse_us: float,
                 range_us: tuple[float, float]) -> None:
        self.servo, self.channel, self.frame, self.pulse_us, self.range_us = (
            servo, channel, frame, pulse_us, range_us)
        super().__init__(
            f"servo {servo} (channel {channel}), frame {frame}: pulse {pulse_us:.3f} us; "
            f"expected a pulse within [{range_us[0]:.4f}, {range_us[1]:.4f}] us")


class FlashBudgetError(HexaplanError):
    """The frame table does not fit in the microcontroller's flash budget."""

    def __init__(self, table_bytes: int, budget_bytes: int, frames: int,
                 frames_that_fit: int, part: str) -> None:
        self.table_bytes, self.budget_bytes, self.frames, self.frames_that_fit = (
            table_bytes, budget_bytes, frames, frames_that_fit)
        super().__init__(
            f"{part}: the {frames}-frame table needs {table_bytes} bytes of flash; expected at "
            f"most {budget_bytes} bytes, which hold {frames_that_fit} frames")


class QuantisedLimitError(HexaplanError):
    """Quantised frames break a servo limit beyond the quantisation tolerance."""


class RoundingInfeasibleError(HexaplanError):
    """No floor/ceil rounding keeps a leg within its servo limits.

    Attributes:
        leg: the leg for which none exists.
        segments: a library's segments with none, all of one rounding pass (empty for a
            walk or a sequence).
    """

    def __init__(self, leg: str, detail: str, segments: tuple[str, ...] = ()) -> None:
        self.leg = leg
        self.detail = detail
        self.segments = segments
        super().__init__(f"leg {leg}: no rounding of the frames to servo steps keeps every "
                         f"speed and acceleration limit ({detail})")


class NotWorthRoundingError(HexaplanError):
    """An export stopped by its caller: the first re-plan that could round is not worth it.

    Attributes:
        cycle_time_s: that re-plan's cycle [s] (the export can only be slower).
    """

    def __init__(self, cycle_time_s: float) -> None:
        self.cycle_time_s = cycle_time_s
        super().__init__(f"re-planned to a {self.cycle_time_s:g} s cycle, not worth rounding")
