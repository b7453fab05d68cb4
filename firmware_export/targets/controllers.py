"""Each export target's controller: its pulse grid over the servo's range, and its limits.

The servo (pulse range, speed, acceleration, torque) is the robot file's; the controller
that drives it has its own resolution and channels (the robot file's ``controllers``):

- ``pic18``: the paper's software PWM, the servo section's grid (256 x 4.6875 µs);
- ``pca9685``: 12-bit counts of ``(prescale + 1) / oscillator`` s, prescale
  ``round(oscillator / (4096 frequency)) - 1`` from the board's measured oscillator; 16
  channels a board, channel ``c`` on board ``c // 16`` (one board per I²C address);
- ``arduino``: the Servo library's ``writeMicroseconds``, whole µs within its 544-2400 µs;
- ``ssc32``: whole µs within 500-2500 µs, 32 channels, ``T`` of 1-65535 ms;
- ``maestro``: quarter µs (the 0x9F Set Multiple Targets command of the Mini Maestro 12,
  18 and 24; 14-bit targets), as many channels as the model has.

:func:`target_robot` is the robot with every servo's grid replaced by the controller's,
so every rounding mode (``limits`` included) and check runs on that grid unchanged.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

from gaits.infra.errors import HexaplanError
from planner.model.robot import Robot

__all__ = ["Grid", "target_grid", "target_robot", "check_controller", "pca9685_prescale",
           "MAESTRO_CHANNELS", "MAESTRO_SCRIPT_BYTES"]

#: Channels of each Maestro model, and its script memory [bytes].
MAESTRO_CHANNELS = {"micro6": 6, "mini12": 12, "mini18": 18, "mini24": 24}
MAESTRO_SCRIPT_BYTES = {"micro6": 1024, "mini12": 8192, "mini18": 8192, "mini24": 8192}
#: Pulse ranges the controllers' firmware accepts [µs].
ARDUINO_SERVO_US = (544, 2400)
SSC32_US = (500, 2500)
SSC32_CHANNELS = 32
MAESTRO_MAX_QUARTERS = (1 << 14) - 1
PCA9685_CHANNELS = 16


class ControllerError(HexaplanError):
    """The chosen controller cannot drive this robot (its channels or pulse range)."""


@dataclass(frozen=True)
class Grid:
    """A controller's pulse grid: pulse ``offset_us + k step_us`` for ``k < steps``.

    Attributes:
        target: the export target.
        offset_us: pulse of step 0 [µs].
        step_us: resolution [µs].
        steps: number of steps over the servo's range.
        unit: what the target writes (``step``, ``count``, ``us``, ``quarter_us``).
        unit_offset: the written value of step 0 (a PCA9685 count, µs or quarter µs).
    """

    target: str
    offset_us: float
    step_us: float
    steps: int
    unit: str
    unit_offset: int


def pca9685_prescale(oscillator_hz: float, frequency_hz: float) -> int:
    """PRE_SCALE for ``frequency_hz`` (datasheet: round(osc / (4096 f)) - 1, 3..255)."""
    return max(3, min(255, round(oscillator_hz / (4096.0 * frequency_hz)) - 1))


def _covering(lo_us: float, hi_us: float, step_us: float) -> tuple[int, int]:
    """First and last grid index with ``index * step_us`` inside [lo, hi]."""
    first = math.ceil(lo_us / step_us - 1e-9)
    last = math.floor(hi_us / step_us + 1e-9)
    return first, last


def target_grid(robot: Robot, target: str) -> Grid:
    """The pulse grid ``target`` uses for this robot's servos (one grid for all)."""
    servo = robot.joints[0].servo
    if target in ("pic18", "pic18-player"):
        return Grid(target, servo.pulse_min_us, servo.step_us, servo.steps, "step", 0)
    lo, hi = servo.pulse_min_us, servo.pulse_max_us
    c = robot.controllers
    if target == "pca9685":
        count = (pca9685_prescale(c.pca9685.oscillator_hz, c.pca9685.frequency_hz) + 1) \
            / c.pca9685.oscillator_hz * 1e6
        unit, step = "count", count
    elif target in ("arduino", "ssc32"):
        unit, step = "us", 1.0
    elif target == "maestro":
        unit, step = "quarter_us", 0.25
    else:
        raise HexaplanError(f"--target: got {target!r}; expected a known target")
    first, last = _covering(lo, hi, step)
    return Grid(target, first * step, step, last - first + 1, unit, first)


def target_robot(robot: Robot, grid: Grid) -> Robot:
    """``robot`` with every servo's pulse grid replaced by ``grid``."""
    legs = []
    for leg in robot.legs:
        a, b, c = (replace(j, servo=replace(j.servo, pulse_min_us=grid.offset_us,
                                            step_us=grid.step_us, steps=grid.steps))
                   for j in leg.joints)
        legs.append(replace(leg, joints=(a, b, c)))
    return replace(robot, legs=tuple(legs))


def check_controller(robot: Robot, target: str) -> None:
    """Refuse a controller that cannot drive the robot (channels, pulse range, commands).

    Raises:
        ControllerError: naming the controller, what the robot needs and what it has.
    """
    chans = sorted(j.channel for j in robot.joints)
    top = chans[-1]
    servo = robot.joints[0].servo
    c = robot.controllers
    where = f"{robot.name}: controllers.{target.split('-')[0]}"
    if target == "pca9685":
        boards = len(c.pca9685.addresses)
        if top >= boards * PCA9685_CHANNELS:
            need = top // PCA9685_CHANNELS + 1
            raise ControllerError(
                f"{where}.addresses: got {boards} board(s) of {PCA9685_CHANNELS} channels "
                f"for channels up to {top}; expected {need} board addresses (channel c on "
                f"board c // 16), e.g. [{', '.join(hex(0x40 + i) for i in range(need))}]")
    elif target == "maestro":
        model = c.maestro.model
        have = MAESTRO_CHANNELS[model]
        if top >= have:
            raise ControllerError(
                f"{where}.model: got {model} ({have} channels) for channels up to {top}; "
                f"expected a Maestro with at least {top + 1} channels (mini18 or mini24)")
        if round(servo.pulse_max_us * 4) > MAESTRO_MAX_QUARTERS:
            raise ControllerError(f"{where}: pulses up to {servo.pulse_max_us:g} µs; expected "
                                  f"at most {MAESTRO_MAX_QUARTERS / 4:g} µs (14-bit targets)")
    elif target == "ssc32":
        if top >= SSC32_CHANNELS:
            raise ControllerError(f"{where}: channels up to {top}; expected at most "
                                  f"{SSC32_CHANNELS - 1} (32 channels)")
        _inside(where, servo.pulse_min_us, servo.pulse_max_us, SSC32_US)
        if not 1 <= round(robot.frame_period_s * 1000) <= 65535:
            raise ControllerError(f"{where}: a frame period of {robot.frame_period_s:g} s; "
                                  "expected a T time of 1 to 65535 ms")
    elif target == "arduino":
        _inside(where, servo.pulse_min_us, servo.pulse_max_us, ARDUINO_SERVO_US)


def _inside(where: str, lo: float, hi: float, allowed: tuple[int, int]) -> None:
    if lo < allowed[0] or hi > allowed[1]:
        raise ControllerError(f"{where}: servo pulses {lo:g}-{hi:g} µs; expected them "
                              f"within the controller's {allowed[0]}-{allowed[1]} µs")
