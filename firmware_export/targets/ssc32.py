"""``ssc32``: a Lynxmotion SSC-32 (or SSC-32U) command stream, sent by a host frame by frame.

One line per frame: ``#<ch>P<us>`` for every servo, then ``T<ms>`` (the frame period) and a
carriage return (no line feed). 32 channels, pulses of 500-2500 µs in whole µs.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING, Any, Literal

from firmware_export.codegen.avr.avr_tables import values
from firmware_export.targets.base import (
    ControllerError,
    Grid,
    OneFileTarget,
    TargetJob,
    covering_grid,
    require_pulses_within,
)
from gaits.infra.fields import StrictModel

if TYPE_CHECKING:
    from planner.model.robot import Robot

__all__ = ["Ssc32Spec", "Ssc32Target", "TARGET", "SSC32_US", "SSC32_CHANNELS", "ssc32_stream",
           "ssc32_frame"]

#: Pulses the SSC-32 accepts [µs] and its channels.
SSC32_US = (500, 2500)
SSC32_CHANNELS = 32


class Ssc32Spec(StrictModel):
    """Lynxmotion SSC-32 or SSC-32U: 32 channels, pulses of 500-2500 µs in whole µs."""

    model: Literal["ssc32", "ssc32u"] = "ssc32u"


def ssc32_frame(channels: tuple[int, ...], us: Sequence[int], period_ms: int) -> str:
    """One frame's SSC-32 command: ``#<ch>P<us>`` for every servo, ``T<ms>``, CR."""
    cmds = "".join(f"#{ch}P{int(p)}" for ch, p in zip(channels, us, strict=True))
    return f"{cmds}T{period_ms}\r"


def ssc32_stream(job: TargetJob) -> str:
    """SSC-32 commands: one line per frame, ``#<ch>P<us>`` each servo, ``T<ms>``."""
    table = job.table
    us = values(table, job.grid.unit_offset)
    period_ms = table.period_us // 1000
    return "".join(ssc32_frame(table.channels, us[k], period_ms) for k in range(table.frames))


class Ssc32Target(OneFileTarget):
    """The SSC-32: whole µs, streamed by a host."""

    name = "ssc32"
    summary = "SSC-32 ASCII command stream (#<ch>P<us>...T<ms>)"
    order = 50
    config_key = "ssc32"
    config_model = Ssc32Spec
    streamed = True
    file_name = "{name}.ssc32.txt"

    def grid(self, robot: Robot, config: Any) -> Grid:
        """Whole µs over the servo's range."""
        return covering_grid(robot, self.name, 1.0, "us")

    def check_controller(self, robot: Robot, config: Any) -> None:
        """32 channels, its pulse range, and a frame period its ``T`` time can say."""
        where = self.where(robot)
        top = max(j.channel for j in robot.joints)
        if top >= SSC32_CHANNELS:
            raise ControllerError(where, f"servo channels up to {top}; expected at most "
                                  f"{SSC32_CHANNELS - 1} (the SSC-32 has 32 channels)")
        require_pulses_within(where, robot, SSC32_US)
        period_ms = robot.frame_period_s * 1000
        if not period_ms.is_integer() or not 1 <= period_ms <= 65535:
            raise ControllerError(where, f"a frame period of {period_ms:g} ms "
                                  "(servo.period_ms); expected a whole T time of 1 to 65535 ms")

    def content(self, job: TargetJob) -> bytes:
        """The stream."""
        return ssc32_stream(job).encode()


TARGET = Ssc32Target()
