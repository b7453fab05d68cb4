"""Angles -> pulse widths -> integer servo steps, with four rounding modes.

- ``limits`` (the default for exports): per leg, the floor/ceil choice over the whole
  sequence that keeps every speed and acceleration limit in integer steps, with the
  smallest worst (then mean) foot error (:mod:`firmware_export.rounding.limit_rounding`).
- ``nearest``: round each pulse to the nearest step (the paper's advice).
- ``truncate``: keep the integer part, as the paper's MCU did (kept to reproduce its error).
- ``foot``: per leg and frame, of the 8 floor/ceil combinations of its three joints' steps,
  the one whose forward kinematics puts the foot closest to the planned foot.

A pulse outside a servo's range is refused (:class:`~firmware_export.errors.PulseRangeError`),
never clamped.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import cast

import numpy as np
import numpy.typing as npt

from firmware_export.errors import PulseRangeError
from firmware_export.rounding.combination_search import COMBOS
from firmware_export.rounding.limit_rounding import (
    Prepared,
    least_worst,
    limit_rounding,
    prepare,
    rounded_steps,
)
from firmware_export.rounding.modes import SEQUENCE_ROUNDING, Rounding
from firmware_export.table import FrameLayout
from planner.model.kinematics import fk_leg
from planner.model.robot import Robot
from planner.model.servo import (
    angles_to_pulses,
    pulse_range_us,
    pulses_to_angles,
    pulses_to_steps,
    steps_to_pulses,
)

Array = npt.NDArray[np.float64]


@dataclass(frozen=True)
class LegQuantisation:
    """Quantisation error of one leg over all frames.

    Attributes:
        leg: leg name.
        joint_worst_deg, joint_mean_deg: |quantised - planned| joint angle [deg].
        foot_worst_mm, foot_mean_mm: |FK(quantised) - FK(planned)| [mm].
    """

    leg: str
    joint_worst_deg: float
    joint_mean_deg: float
    foot_worst_mm: float
    foot_mean_mm: float


@dataclass(frozen=True)
class Quantised:
    """Frames as integer servo steps.

    Attributes:
        steps: (n, 18) step indices, robot-file joint order.
        pulses_us: (n, 18) the pulses those steps give [µs].
        angles_rad: (n, 18) the joint angles those pulses give [rad].
        rounding: the rounding mode.
        errors: per-leg quantisation errors, robot-file order.
    """

    steps: npt.NDArray[np.int64]
    pulses_us: Array
    angles_rad: Array
    rounding: Rounding
    errors: tuple[LegQuantisation, ...]


def _check_range(pulses: Array, robot: Robot) -> None:
    lo, hi = pulse_range_us(robot.joints)
    bad = (pulses < lo - 1e-9) | (pulses > hi + 1e-9)
    if bad.any():
        k, j = (int(v) for v in np.argwhere(bad)[0])
        joint = robot.joints[j]
        raise PulseRangeError(joint.label, joint.channel, k, float(pulses[k, j]),
                              (float(lo[j]), float(hi[j])))


def quantise(angles_rad: npt.ArrayLike, robot: Robot, rounding: str = "nearest",
             layout: FrameLayout | None = None,
             context: tuple[npt.ArrayLike, npt.ArrayLike] | None = None) -> Quantised:
    """Quantise (n, 18) planned joint angles [rad] to servo steps.

    ``layout`` tells ``limits`` rounding how the frames loop (None: a linear sequence).
    ``context``: (k, 18) and (m, 18) steps already fixed just before and just after the
    frames (a segment's neighbours); ``limits`` rounding keeps the limits across them too.

    Raises:
        PulseRangeError: a planned pulse, or its rounded step, lies outside the range.
        RoundingInfeasibleError: ``limits``: no rounding keeps the servo limits.
        ValueError: unknown rounding mode.
    """
    if rounding not in SEQUENCE_ROUNDING:
        raise ValueError(f"rounding {rounding!r}; expected one of {SEQUENCE_ROUNDING}")
    if rounding == "limits" and context is None:
        return limits_feasible(angles_rad, robot, layout).quantised()
    q, exact = _exact(angles_rad, robot)
    if rounding == "foot":
        top = np.array([j.servo.steps - 1 for j in robot.joints])
        steps = _foot_rounding(exact, q, robot, top)
    elif rounding == "limits" and context is not None:
        steps = _limits_between(exact, q, robot, context)
    else:
        steps = round_steps(exact, rounding)
    return _quantised(q, steps, robot, cast(Rounding, rounding))


@dataclass(frozen=True)
class Feasible:
    """Frames that ``limits`` rounding can round: its first pass done, the second to do.

    Attributes:
        angles_rad: (n, 18) the planned angles [rad].
        robot: the robot (and its servos' grid) they are rounded for.
        prepared: the candidates and limits of every leg.
        worst: (legs,) each leg's least worst foot error within the limits [mm].
    """

    angles_rad: Array
    robot: Robot
    prepared: Prepared
    worst: Array

    def quantised(self) -> Quantised:
        """The frames rounded: the least total foot error within :attr:`worst`."""
        steps = rounded_steps(self.prepared, self.worst)
        return _quantised(self.angles_rad, steps, self.robot, "limits")


def limits_feasible(angles_rad: npt.ArrayLike, robot: Robot,
                    layout: FrameLayout | None = None, first: str | None = None) -> Feasible:
    """Whether ``limits`` rounding can round (n, 18) angles [rad]: its first pass alone.

    What an export asks of a re-timing it may not keep (the second pass, the choice
    itself, waits for :meth:`Feasible.quantised`). ``first``: the leg tried first (the
    one that failed last; see :func:`~firmware_export.rounding.limit_rounding.least_worst`).

    Raises:
        PulseRangeError: a planned pulse lies outside the range.
        RoundingInfeasibleError: no rounding keeps the servo limits.
    """
    q, exact = _exact(angles_rad, robot)
    prep = prepare(exact, q, robot, layout)
    return Feasible(q, robot, prep, least_worst(prep, first))


def _exact(angles_rad: npt.ArrayLike, robot: Robot) -> tuple[Array, Array]:
    """(n, 18) angles [rad] and their (n, 18) real-valued steps, every pulse in range."""
    q = np.asarray(angles_rad, dtype=float)
    pulses = angles_to_pulses(q, robot.joints)
    _check_range(pulses, robot)
    return q, pulses_to_steps(pulses, robot.joints)


def _quantised(q: Array, steps: npt.NDArray[np.int64], robot: Robot, rounding: Rounding
               ) -> Quantised:
    """The (n, 18) ``steps`` rounded from angles ``q`` [rad], checked against the range."""
    joints = robot.joints
    top = np.array([j.servo.steps - 1 for j in joints])
    out_pulses = steps_to_pulses(steps, joints)
    over = steps > top
    if over.any():
        k, j = (int(v) for v in np.argwhere(over)[0])
        lo, hi = pulse_range_us(joints)
        raise PulseRangeError(joints[j].label, joints[j].channel, k, float(out_pulses[k, j]),
                              (float(lo[j]), float(hi[j])))
    out_angles = pulses_to_angles(out_pulses, joints)
    errors = leg_errors(q, out_angles, robot)
    for a in (steps, out_pulses, out_angles):
        a.setflags(write=False)
    return Quantised(steps, out_pulses, out_angles, rounding, errors)


def _limits_between(exact: Array, q: Array, robot: Robot,
                    context: tuple[npt.ArrayLike, npt.ArrayLike]) -> npt.NDArray[np.int64]:
    """``limits`` rounding of a run of frames between fixed neighbouring steps.

    The neighbours join the sequence as frames whose only candidate is their own step
    (an integer's floor is itself) at zero foot error, so the search keeps every limit
    across both junctions and minimises the error of the run alone.
    """
    joints = robot.joints
    before = np.asarray(context[0], dtype=np.int64).reshape(-1, 18)
    after = np.asarray(context[1], dtype=np.int64).reshape(-1, 18)

    def angles(st: npt.NDArray[np.int64]) -> Array:
        return pulses_to_angles(steps_to_pulses(st, joints), joints)

    ext = np.vstack([before.astype(float), exact, after.astype(float)])
    q_ext = np.vstack([angles(before), q, angles(after)])
    steps = limit_rounding(ext, q_ext, robot)
    return steps[before.shape[0]:before.shape[0] + exact.shape[0]]


def round_steps(exact: npt.ArrayLike, rounding: str) -> npt.NDArray[np.int64]:
    """Real-valued steps to integers: ``nearest`` (the paper's PC) or ``truncate`` (its MCU).

    A tolerance of 1e-9 step keeps exact integers from flipping on floating-point noise.
    """
    e = np.asarray(exact, dtype=float)
    if rounding == "nearest":
        return np.floor(e + 0.5 + 1e-9).astype(np.int64)
    if rounding == "truncate":
        return np.floor(e + 1e-9).astype(np.int64)
    raise ValueError(f"rounding {rounding!r}; expected nearest or truncate")


def _foot_rounding(exact: Array, q: Array, robot: Robot, top: npt.NDArray[np.int64]
                   ) -> npt.NDArray[np.int64]:
    floor = round_steps(exact, "truncate")
    steps = np.empty_like(floor)
    for i, leg in enumerate(robot.legs):
        cols = slice(3 * i, 3 * i + 3)
        target = fk_leg(q[:, cols], leg.links_mm)                        # (n, 3)
        cand = floor[:, None, cols] + COMBOS[None, :, :]                # (n, 8, 3)
        joints = leg.joints
        ang = pulses_to_angles(steps_to_pulses(cand.reshape(-1, 3), joints), joints)
        feet = fk_leg(ang, leg.links_mm).reshape(-1, 8, 3)
        dist = np.linalg.norm(feet - target[:, None, :], axis=-1)        # (n, 8)
        dist[np.any(cand > top[cols], axis=-1)] = np.inf
        best = np.argmin(dist, axis=1)
        steps[:, cols] = cand[np.arange(cand.shape[0]), best]
    return steps


def leg_errors(planned_rad: Array, quantised_rad: Array,
               robot: Robot) -> tuple[LegQuantisation, ...]:
    """Per-leg joint and foot errors of quantised (n, 18) angles against planned ones."""
    out = []
    for i, leg in enumerate(robot.legs):
        cols = slice(3 * i, 3 * i + 3)
        dj = np.degrees(np.abs(quantised_rad[:, cols] - planned_rad[:, cols]))
        df = np.linalg.norm(fk_leg(quantised_rad[:, cols], leg.links_mm)
                            - fk_leg(planned_rad[:, cols], leg.links_mm), axis=1)
        out.append(LegQuantisation(leg.name, float(dj.max()), float(dj.mean()),
                            float(df.max()), float(df.mean())))
    return tuple(out)
