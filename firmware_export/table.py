"""The frame table every writer shares: steps in servo-channel order, plus its metadata."""

from __future__ import annotations

import binascii
import re
from dataclasses import dataclass
from fractions import Fraction

import numpy as np
import numpy.typing as npt

from planner.model.robot import Robot
from planner.plan import Plan, loop_frames

CHECKSUM_ALGORITHM = "CRC-16/CCITT-FALSE (poly 0x1021, init 0xFFFF, no reflection, no xorout)"


def crc16_ccitt(data: bytes) -> int:
    """CRC-16/CCITT-FALSE of ``data``."""
    return binascii.crc_hqx(data, 0xFFFF)


@dataclass(frozen=True)
class FrameLayout:
    """How a frame table is made: start, a looped cycle, stop.

    ``start`` frames, a ``cycle`` of frames played ``cycles`` times (the firmware loops
    it), then ``stop`` frames. ``cycle == 0`` means no loop: the table is one linear
    sequence of ``start`` frames.
    """

    start: int
    cycle: int
    cycles: int
    stop: int

    @property
    def frames(self) -> int:
        """Frames in the table."""
        return self.start + self.cycle * self.cycles + self.stop

    @property
    def loop(self) -> tuple[int, int] | None:
        """(first, last) frame of the loop, or None."""
        return (self.start, self.start + self.cycle - 1) if self.cycle else None


#: Segment kinds and their codes in firmware tables.
SEGMENT_KINDS = ("hold", "start", "loop", "transition", "stop", "pose")


@dataclass(frozen=True)
class SegmentRow:
    """One row of a frame table's segment table.

    Attributes:
        name: segment name (``loop:forward``, ``forward->turn_left``, ...).
        kind: one of :data:`SEGMENT_KINDS`.
        source, target: the moves it leaves and reaches (names).
        first: its first frame in the table.
        frames: its frame count.
        next: indices of the segments that may follow it.
    """

    name: str
    kind: str
    source: str
    target: str
    first: int
    frames: int
    next: tuple[int, ...]


@dataclass(frozen=True)
class FrameTable:
    """Quantised frames laid out for firmware.

    Attributes:
        name: C identifier stem (from the spec name).
        steps: (n, channels) step indices, columns in ascending channel order.
        channels: the channel of each column.
        labels: ``<leg>_<joint>`` of each column.
        loop_start, loop_end: first and last frame the firmware may loop (inclusive).
        period_us: frame period [µs].
        pulse_min_us: pulse of step 0 [µs].
        step_us: pulse step as an exact fraction [µs] (4.6875 = 75/16).
        steps_per_servo: number of steps of the servo model.
        segments: the segment table (what the firmware may play after what).
        moves: the move names the segment table's from/to indices refer to.
        commands: (move or pose, command character) a library chose for its player.
        watchdog_s: a library player stands after this long without a byte received [s]
            (None: never).
    """

    name: str
    steps: npt.NDArray[np.int64]
    channels: tuple[int, ...]
    labels: tuple[str, ...]
    loop_start: int
    loop_end: int
    period_us: int
    pulse_min_us: Fraction
    step_us: Fraction
    steps_per_servo: int
    segments: tuple[SegmentRow, ...] = ()
    moves: tuple[str, ...] = ()
    commands: tuple[tuple[str, str], ...] = ()
    watchdog_s: float | None = None

    @property
    def watchdog_frames(self) -> int | None:
        """The watchdog's time in whole frames (at least one; None: no watchdog)."""
        if self.watchdog_s is None:
            return None
        return max(1, round(self.watchdog_s * 1e6 / self.period_us))

    @property
    def frames(self) -> int:
        """Number of frames."""
        return int(self.steps.shape[0])

    @property
    def width(self) -> int:
        """Servos per frame."""
        return int(self.steps.shape[1])

    @property
    def bytes_per_step(self) -> int:
        """1 for up to 256 steps, else 2 (little-endian)."""
        return 1 if self.steps_per_servo <= 256 else 2

    @property
    def data(self) -> bytes:
        """The table as raw bytes, row-major (frame by frame, channel order)."""
        dtype = "<u1" if self.bytes_per_step == 1 else "<u2"
        return np.ascontiguousarray(self.steps, dtype=dtype).tobytes()

    @property
    def checksum(self) -> int:
        """CRC-16/CCITT-FALSE of :attr:`data`."""
        return crc16_ccitt(self.data)

    def pulses_us(self) -> npt.NDArray[np.float64]:
        """(n, channels) pulse widths [µs], exact."""
        pulses: npt.NDArray[np.float64] = float(self.pulse_min_us) + self.steps.astype(
            np.float64) * float(self.step_us)
        return pulses


def c_identifier(name: str) -> str:
    """A C identifier from a spec name (``turn-on-the-spot`` -> ``turn_on_the_spot``)."""
    ident = re.sub(r"[^0-9a-zA-Z_]", "_", name).strip("_").lower() or "gait"
    return ident if not ident[0].isdigit() else f"g_{ident}"


def frame_table(name: str, steps_robot_order: npt.ArrayLike, robot: Robot, loop_start: int,
                loop_end: int, segments: tuple[SegmentRow, ...] = (),
                moves: tuple[str, ...] = (),
                commands: tuple[tuple[str, str], ...] = (),
                watchdog_s: float | None = None) -> FrameTable:
    """Reorder (n, 18) steps from robot-file order into channel order."""
    steps = np.asarray(steps_robot_order, dtype=np.int64)
    joints = robot.joints
    order = sorted(range(len(joints)), key=lambda j: joints[j].channel)
    servo = joints[0].servo
    step = Fraction(servo.step_us).limit_denominator(1 << 20)
    table = np.ascontiguousarray(steps[:, order])
    table.setflags(write=False)
    return FrameTable(
        name=c_identifier(name), steps=table,
        channels=tuple(joints[j].channel for j in order),
        labels=tuple(joints[j].label for j in order),
        loop_start=loop_start, loop_end=loop_end,
        period_us=round(robot.frame_period_s * 1e6),
        pulse_min_us=Fraction(servo.pulse_min_us).limit_denominator(1 << 20),
        step_us=step, steps_per_servo=servo.steps, segments=segments, moves=moves,
        commands=commands, watchdog_s=watchdog_s)


def walk_segments(plan: Plan) -> tuple[tuple[SegmentRow, ...], tuple[str, ...]]:
    """A single walk's segment table (start, loop, stop) and its move names.

    The loop may follow itself or go to the stop; the stop's frames are the ones after
    the last cycle (the cycles in between repeat the loop's frames).
    """
    layout = frame_layout(plan)
    name = plan.walk.spec.name
    n = int(plan.frames.times_s.shape[0])
    moves = ("stand", name)
    if layout is None:
        return (SegmentRow(f"walk:{name}", "start", "stand", name, 0, n, ()),), moves
    rows: list[tuple[str, str, str, str, int, int]] = []
    if layout.start:
        rows.append((f"start:{name}", "start", "stand", name, 0, layout.start))
    rows.append((f"loop:{name}", "loop", name, name, layout.start, layout.cycle))
    if layout.stop:
        rows.append((f"stop:{name}", "stop", name, "stand",
                     layout.start + layout.cycle * layout.cycles, layout.stop))
    index = {r[0]: i for i, r in enumerate(rows)}
    nxt = {f"start:{name}": (f"loop:{name}",),
           f"loop:{name}": (f"loop:{name}", f"stop:{name}"), f"stop:{name}": ()}
    out = tuple(SegmentRow(*r, tuple(index[x] for x in nxt[r[0]] if x in index))
                for r in rows)
    return out, moves


def frame_layout(plan: Plan) -> FrameLayout | None:
    """How the plan's frames repeat: start, the loop cycle x cycles, stop (None: no loop)."""
    frames = plan.frames
    if loop_frames(frames) is None:
        return None
    n = int(frames.times_s.shape[0])
    m = frames.loop_end - frames.loop_start + 1
    cycles = plan.walk.spec.cycles
    stop = n - frames.loop_start - m * cycles
    if stop < 0:
        return None
    return FrameLayout(frames.loop_start, m, cycles, stop)
