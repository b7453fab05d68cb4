"""Servo-limit checks of a frame sequence: speed, acceleration, joint limits, pulse range.

Frame quantities, with ``T`` the frame period and ``q_k`` the angles of frame ``k``:
speed ``|q_{k+1} - q_k| / T`` (each pair of frames), acceleration
``|q_{k+1} - 2 q_k + q_{k-1}| / T^2`` (each interior frame). For a looping sequence the
pairs and triples across the loop seam (last loop frame -> first loop frame) count too.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt

from gaits.infra.errors import HexaplanError
from planner.model.robot import Joint, Robot
from planner.model.servo import angles_to_pulses, pulse_range_us

Array = npt.NDArray[np.float64]
Index = npt.NDArray[np.int64]
_TOL = 1e-9


@dataclass(frozen=True)
class Violation:
    """One frame asking one servo for more than it can do.

    Attributes:
        leg, joint: where.
        frame: frame index (for speed: the first frame of the pair).
        quantity: ``speed``, ``acceleration``, ``limit`` or ``pulse``.
        value: the value asked for (deg/s, deg/s², deg or µs).
        limit: the limit it breaks (same unit).
        unit: the unit of ``value`` and ``limit``.
    """

    leg: str
    joint: str
    frame: int
    quantity: str
    value: float
    limit: float
    unit: str

    @property
    def excess(self) -> float:
        """By how much the limit is broken (same unit, positive)."""
        return abs(self.value) - abs(self.limit) if self.quantity in ("speed", "acceleration") \
            else abs(self.value - self.limit)


@dataclass(frozen=True)
class CheckReport:
    """Result of :func:`check_frames`.

    Attributes:
        violations: every violation, ordered by frame then joint.
        peak_speed_ratio: (18,) largest frame speed as a fraction of each servo's limit.
        peak_accel_ratio: (18,) largest frame acceleration as a fraction of its limit.
        frames: number of frames checked.
    """

    violations: tuple[Violation, ...]
    peak_speed_ratio: Array
    peak_accel_ratio: Array
    frames: int

    @property
    def ok(self) -> bool:
        """No violation."""
        return not self.violations

    def first(self) -> str:
        """One line on the first violation (empty when there is none)."""
        if not self.violations:
            return ""
        v = self.violations[0]
        return (f"leg {v.leg} {v.joint} frame {v.frame} {v.quantity} {v.value:.3f} {v.unit} "
                f"(limit {v.limit:.3f})")

    def table(self, limit: int = 50) -> str:
        """The violations as a text table (at most ``limit`` rows)."""
        rows = [f"{'leg':4s} {'joint':6s} {'frame':>6s} {'quantity':13s} {'value':>12s} "
                f"{'limit':>12s} {'over by':>12s} unit"]
        for v in self.violations[:limit]:
            rows.append(f"{v.leg:4s} {v.joint:6s} {v.frame:6d} {v.quantity:13s} "
                        f"{v.value:12.3f} {v.limit:12.3f} {v.excess:12.3f} {v.unit}")
        if len(self.violations) > limit:
            rows.append(f"... and {len(self.violations) - limit} more")
        return "\n".join(rows)


def quantisation_allowance(robot: Robot) -> dict[str, Array]:
    """Allowances for integer-step frames (keyword arguments of :func:`check_frames`).

    Rounding each frame to a step can add one step per frame to a speed and two steps per
    frame² to an acceleration. Returns ``speed_tolerance_deg_s`` and
    ``accel_tolerance_deg_s2``, each (18,).
    """
    step_deg = np.array([j.servo.deg_per_us * j.servo.step_us for j in robot.joints])
    period = robot.frame_period_s
    return {"speed_tolerance_deg_s": step_deg / period,
            "accel_tolerance_deg_s2": 2 * step_deg / period**2}


def _pairs(n: int, loop: tuple[int, int] | None) -> tuple[Index, Index]:
    a = np.arange(n - 1, dtype=np.int64)
    b = a + 1
    if loop is not None:
        a = np.append(a, loop[1])
        b = np.append(b, loop[0])
    return a, b


def _triples(n: int, loop: tuple[int, int] | None) -> tuple[Index, Index, Index]:
    m = np.arange(1, n - 1, dtype=np.int64)
    prev, nxt = m - 1, m + 1
    if loop is not None and loop[1] > loop[0]:
        s, e = loop
        prev = np.concatenate([prev, [e - 1, e]])
        m = np.concatenate([m, [e, s]])
        nxt = np.concatenate([nxt, [s, s + 1]])
    return prev, m, nxt


def check_frames(angles_rad: npt.ArrayLike, robot: Robot, *,
                 loop: tuple[int, int] | None = None,
                 pulses_us: npt.ArrayLike | None = None,
                 speed_tolerance_deg_s: npt.ArrayLike = 0.0,
                 accel_tolerance_deg_s2: npt.ArrayLike = 0.0) -> CheckReport:
    """Check (n, 18) frames of joint angles [rad] against every servo's limits.

    Args:
        angles_rad: (n, 18) joint angles, robot-file joint order.
        robot: limits and calibration.
        loop: (first, last) frame of a loop the firmware repeats, or None.
        pulses_us: (n, 18) the pulses actually sent, if known (else from the angles).
        speed_tolerance_deg_s: (18,) or scalar allowance added to the speed limits (e.g.
            the quantisation of integer steps); peak ratios are against the bare limits.
        accel_tolerance_deg_s2: the same for the acceleration limits.
    """
    q = np.asarray(angles_rad, dtype=float)
    joints: Sequence[Joint] = robot.joints
    if q.ndim != 2 or q.shape[1] != len(joints) or q.shape[0] < 1:
        raise HexaplanError(f"frames: got an array of shape {q.shape}; expected (n >= 1, "
                            f"{len(joints)}) joint angles")
    if not np.isfinite(q).all():
        raise HexaplanError("frames: got non-finite joint angles; expected finite numbers")
    n = q.shape[0]
    if loop is not None and not 0 <= loop[0] <= loop[1] < n:
        raise HexaplanError(f"loop: got {loop[0]} {loop[1]}; expected 0 <= first <= last < "
                            f"{n}, the number of frames")
    period = robot.frame_period_s
    v_max = np.degrees(np.asarray(robot.max_speed_rad_s))
    a_max = np.degrees(np.asarray(robot.max_accel_rad_s2))
    deg = np.degrees(q)
    found: list[Violation] = []

    def add(mask: npt.NDArray[np.bool_], frames: Index, values: Array, limits: Array,
            quantity: str, unit: str) -> None:
        for k, j in zip(*np.nonzero(mask), strict=True):
            joint = joints[j]
            lim = limits[k, j] if limits.ndim == 2 else limits[j]
            found.append(Violation(joint.leg, joint.name, int(frames[k]), quantity,
                                   float(values[k, j]), float(lim), unit))

    speed_ratio = np.zeros(18)
    accel_ratio = np.zeros(18)
    if n >= 2:
        a, b = _pairs(n, loop)
        speed = (deg[b] - deg[a]) / period
        speed_ratio = np.max(np.abs(speed) / v_max, axis=0)
        v_allowed = v_max + np.asarray(speed_tolerance_deg_s, dtype=float)
        add(np.abs(speed) > v_allowed * (1 + _TOL), a, speed, v_max, "speed", "deg/s")
    if n >= 3:
        p, m, x = _triples(n, loop)
        accel = (deg[x] - 2 * deg[m] + deg[p]) / period**2
        accel_ratio = np.max(np.abs(accel) / a_max, axis=0)
        a_allowed = a_max + np.asarray(accel_tolerance_deg_s2, dtype=float)
        add(np.abs(accel) > a_allowed * (1 + _TOL), m, accel, a_max, "acceleration", "deg/s^2")
    lo = np.degrees([j.lower_rad for j in joints])
    hi = np.degrees([j.upper_rad for j in joints])
    frames = np.arange(n, dtype=np.int64)
    add(deg < lo - _TOL, frames, deg, lo, "limit", "deg")
    add(deg > hi + _TOL, frames, deg, hi, "limit", "deg")
    pulses = angles_to_pulses(q, joints) if pulses_us is None else np.asarray(pulses_us, float)
    p_lo, p_hi = pulse_range_us(joints)
    add(pulses < p_lo - _TOL, frames, pulses, p_lo, "pulse", "us")
    add(pulses > p_hi + _TOL, frames, pulses, p_hi, "pulse", "us")
    found.sort(key=lambda v: (v.frame, robot.leg_names.index(v.leg), v.joint, v.quantity))
    speed_ratio.setflags(write=False)
    accel_ratio.setflags(write=False)
    return CheckReport(tuple(found), speed_ratio, accel_ratio, n)


def check_segments(angles_rad: npt.ArrayLike, segments: Sequence[tuple[str, int, int,
                                                                     tuple[int, ...]]],
                   robot: Robot, pulses_us: npt.ArrayLike | None = None,
                   **tolerances: Any) -> tuple[list[str], int]:
    """Check every segment of a segment table and every junction a firmware can take.

    Args:
        angles_rad: (n, 18) the table's frames [rad], robot-file order.
        segments: (name, first frame, frames, next indices) per segment.
        robot: limits.
        pulses_us: (n, 18) the pulses sent, if known.
        tolerances: passed to :func:`check_frames` (the quantisation allowance).

    Returns:
        (one line per finding, number of junctions checked). A segment that may follow
        itself is checked around its seam; each junction with the two frames either side.
    """
    q = np.asarray(angles_rad, dtype=float)
    p = None if pulses_us is None else np.asarray(pulses_us, dtype=float)
    out: list[str] = []
    junctions = 0
    for i, (name, first, count, nxt) in enumerate(segments):
        span = slice(first, first + count)
        loop = (0, count - 1) if i in nxt else None
        rep = check_frames(q[span], robot, loop=loop,
                           pulses_us=None if p is None else p[span], **tolerances)
        if not rep.ok:
            out.append(f"{name}: {rep.first()} (frame counted from its first)")
        for k in nxt:
            if k == i:
                continue
            junctions += 1
            other = segments[k]
            # the two frames either side as played: a one-frame segment that follows
            # itself (a held pose) plays its frame again
            tail = list(range(first + max(count - 2, 0), first + count))
            if count == 1 and i in nxt:
                tail = [first, first]
            head = list(range(other[1], other[1] + min(other[2], 2)))
            if other[2] == 1 and k in other[3]:
                head = [other[1], other[1]]
            idx = tail + head
            rep = check_frames(q[idx], robot, pulses_us=None if p is None else p[idx],
                               **tolerances)
            if not rep.ok:
                out.append(f"{name} -> {other[0]}: {rep.first()} (frame counted from "
                           f"{len(tail)} before the junction)")
    return out, junctions
