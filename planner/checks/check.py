"""The one interface of the checks that guard what reaches a robot.

A :class:`Check` reads a :class:`Motion` (the frames a robot would play, with what is
known about them) and returns a :class:`CheckResult`: its figures and its findings. A
finding is a :class:`CheckError`, named by the check that raised it, so a caller (the
planner, a library, a sequence, a tuning candidate, ``play``) treats every check alike:
it raises the first finding, or lists them when a plan is lenient. :data:`SAFETY_CHECKS`
is the list every path runs (:func:`run_checks`); a new check is one module with one
:class:`Check` subclass, added to that list.

Every path that reaches a robot builds its :class:`Motion` here:

- a walk: from its gait geometry (:func:`planner.plan.plan_safety`);
- a library segment or a sequence: from its planned feet (:meth:`Motion.from_planned`),
  the ground being the plane through each frame's planned ground feet;
- an export folder (``check``, ``play``): from its decoded steps alone, without contacts
  (:meth:`Motion.from_angles`); checks that need contacts say so and are skipped.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any, ClassVar

import numpy as np
import numpy.typing as npt

from gaits.infra.errors import HexaplanError
from planner.model.kinematics import link_points
from planner.model.robot import Robot

__all__ = ["Motion", "Check", "CheckError", "CheckResult", "run_checks", "ground_planes"]

Array = npt.NDArray[np.float64]
Bools = npt.NDArray[np.bool_]
#: A frame's ground feet must span a triangle this wide [mm] to define the ground plane.
_MIN_SPREAD_MM = 1.0


class CheckError(HexaplanError):
    """A finding of a :class:`Check`: the frames break what the check guards.

    Attributes (besides the subclass's own): ``check``, the check's name;
    ``constraint``, what broke in a few words (the tuner reports it).
    """

    check: str = ""
    constraint: str = ""


@dataclass(frozen=True)
class Motion:
    """Frames that would reach a robot, as the checks read them.

    Attributes:
        robot: the robot model.
        angles_rad: (n, 18) joint angles [rad], robot-file order.
        labels: (n,) the segment each frame belongs to (for messages).
        contact: (n, 6) planned foot contact, or None where it is not known.
        foot_height_mm: (n, 6) each foot's height above the ground [mm], or None.
        up_body: (n, 3) "up" in the body frame at each frame (unit vectors).
        loop: (first, last) frame of a loop that plays again from ``first``, or None.
        index_name: what one step of the motion is, for messages: ``frame`` (a servo
            frame) or ``IK sample`` (the planned path before timing).
        period_s: the time from one step to the next [s], or None where the steps are
            not yet timed (IK samples): a check of a duration needs it.
    """

    robot: Robot
    angles_rad: Array
    labels: tuple[str, ...]
    contact: Bools | None = None
    foot_height_mm: Array | None = None
    up_body: Array = field(default_factory=lambda: np.zeros((0, 3)))
    loop: tuple[int, int] | None = None
    index_name: str = "frame"
    period_s: float | None = None

    def __post_init__(self) -> None:
        n = self.angles_rad.shape[0]
        if self.up_body.shape[0] == 0:
            up = np.tile([0.0, 0.0, 1.0], (n, 1))
            up.setflags(write=False)
            object.__setattr__(self, "up_body", up)
        if len(self.labels) != n or self.up_body.shape != (n, 3):
            raise ValueError(f"a motion of {n} frames needs {n} labels and (n, 3) up vectors")

    @property
    def frames(self) -> int:
        """Number of frames."""
        return int(self.angles_rad.shape[0])

    def has(self, name: str) -> bool:
        """Whether the attribute ``name`` is known (not None)."""
        return getattr(self, name) is not None

    def known(self, name: str) -> Any:
        """The attribute ``name``; a check that needs it and runs without it is a bug.

        Raises:
            CheckError: ``name`` is not known (a check called outside :func:`run_checks`).
        """
        value = getattr(self, name)
        if value is None:
            raise CheckError(f"a check needs the motion's {name}, which is not known")
        return value

    def segment_at(self, frame: float) -> str:
        """The segment of frame ``frame`` (a fraction between frames: the earlier one)."""
        return self.labels[min(max(int(frame), 0), self.frames - 1)]

    @staticmethod
    def from_angles(robot: Robot, angles_rad: Array, label: str,
                    loop: tuple[int, int] | None = None) -> Motion:
        """Frames known only by their angles (an export folder): no contacts, body upright."""
        q = np.asarray(angles_rad, dtype=float)
        return Motion(robot, q, (label,) * q.shape[0], loop=loop,
                      period_s=robot.frame_period_s)

    @staticmethod
    def from_planned(robot: Robot, angles_rad: Array, feet_mm: Array, contact: Bools,
                     labels: Sequence[str], loop: tuple[int, int] | None = None,
                     index_name: str = "frame", timed: bool = True) -> Motion:
        """Frames with their planned feet (n, 6, 3) [mm, body frame] and contacts (n, 6).

        ``timed``: the steps are servo frames, one frame period apart (False: IK samples).

        The ground at each frame is the plane through its planned ground feet
        (:func:`ground_planes`); each foot's height is its FK position's distance above
        that plane, so what is checked is where the joint angles put the feet.
        """
        q = np.asarray(angles_rad, dtype=float)
        up, offset = ground_planes(np.asarray(feet_mm, dtype=float), np.asarray(contact))
        feet = link_points(q, robot)[:, :, 3]
        height = np.einsum("nlk,nk->nl", feet, up) + offset[:, None]
        for a in (up, height):
            a.setflags(write=False)
        return Motion(robot, q, tuple(labels), np.asarray(contact, dtype=bool), height, up,
                      loop, index_name, robot.frame_period_s if timed else None)


def ground_planes(feet_mm: Array, contact: Bools) -> tuple[Array, Array]:
    """The ground at each frame from its planned ground feet: up (n, 3), offset (n,) [mm].

    A point p (body frame) is ``p @ up + offset`` above the ground. Each frame with three
    or more ground feet that span a triangle (not on one line) gets the least-squares
    plane through them, its normal pointing to the body's side; a frame with fewer takes
    the plane of its nearest frame that has one.

    Raises:
        HexaplanError: no frame has three ground feet off one line (no ground to check
            against).
    """
    n = feet_mm.shape[0]
    up = np.full((n, 3), np.nan)
    offset = np.full(n, np.nan)
    for mask in np.unique(contact, axis=0):
        idx = np.flatnonzero(mask)
        if idx.size < 3:
            continue
        rows = np.flatnonzero(np.all(contact == mask, axis=1))
        pts = feet_mm[rows][:, idx]                                   # (k, m, 3)
        mean = pts.mean(axis=1)
        _, s, vt = np.linalg.svd(pts - mean[:, None], full_matrices=False)
        normal = vt[:, -1]
        d = -np.einsum("kj,kj->k", normal, mean)
        flip = np.where(d < 0, -1.0, 1.0)
        ok = s[:, 1] > _MIN_SPREAD_MM
        up[rows[ok]] = normal[ok] * flip[ok, None]
        offset[rows[ok]] = (d * flip)[ok]
    have = np.flatnonzero(~np.isnan(offset))
    if have.size == 0:
        raise HexaplanError("safety: no frame has three feet on the ground off one line; "
                            "expected a ground to check the swinging feet against")
    if have.size < n:
        nearest = have[np.argmin(np.abs(np.arange(n)[:, None] - have[None, :]), axis=1)]
        up, offset = up[nearest], offset[nearest]
    return up, offset


@dataclass(frozen=True)
class CheckResult:
    """What one check found.

    Attributes:
        name: the check's name.
        figures: the check's figures (e.g. least clearance per pair [mm]).
        findings: what broke its limit, each a :class:`CheckError`; empty when it passed.
        data: arrays it computed, by name (e.g. ``torque_nm`` (n, 18) [N m]).
    """

    name: str
    figures: Mapping[str, Any]
    findings: tuple[CheckError, ...] = ()
    data: Mapping[str, Array] = field(default_factory=dict)

    @property
    def ok(self) -> bool:
        """No finding."""
        return not self.findings


class Check(ABC):
    """One check of a :class:`Motion`.

    Class attributes: ``name`` (how reports, the tuner and messages name it) and
    ``needs``, the :class:`Motion` attributes it reads beyond the angles (a motion
    without one of them skips the check, and :func:`run_checks` says so).
    """

    name: ClassVar[str]
    needs: ClassVar[frozenset[str]] = frozenset()

    @abstractmethod
    def run(self, motion: Motion) -> CheckResult:
        """The check's figures and findings on ``motion``."""


def run_checks(motion: Motion, checks: Sequence[Check], lenient: bool = False
               ) -> tuple[dict[str, CheckResult], tuple[str, ...]]:
    """Run every check that ``motion`` has what it needs for, in order.

    Returns the results by check name and the names of the checks skipped. A finding is
    raised at once (the first of the first check that has one) unless ``lenient``, where
    the results list them.
    """
    results: dict[str, CheckResult] = {}
    skipped = []
    for check in checks:
        if not all(motion.has(need) for need in check.needs):
            skipped.append(check.name)
            continue
        result = check.run(motion)
        if result.findings and not lenient:
            raise result.findings[0]
        results[check.name] = result
    return results, tuple(skipped)
