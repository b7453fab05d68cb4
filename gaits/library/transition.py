"""Foot trajectories from one walking move's loop into another's, without stopping.

The transition runs on its own phase ``u`` in ``[0, L]`` (cycles). ``u = 0`` is move A's
loop seam (A's phase 0 = 1) and ``u = L`` is B's seam, so the transition starts exactly in
A's state and ends exactly in B's (positions and their first two derivatives along the
path). Between them, inside a blend window ``[u0, u1]``, a quintic smoothstep ``b(u)``
(0 to 1, zero slope and curvature at both ends) blends

- the body twist per cycle ``xi(u) = (1 - b) xi_A + b xi_B`` (body frame); the body pose is
  its integral (RK4 on a fine grid), so the body's velocity changes continuously and passes
  through zero only where ``xi_A`` and ``xi_B`` point opposite ways, at one instant;
- each leg's step phase, ``theta_i(u) = u - phi_A,i + b(u) Delta_i`` with ``Delta_i`` the
  phase shift (at most half a cycle) that puts the leg on B's schedule: the legs re-phase
  progressively, with no pause; the duty factor of each step blends the same way;
- height, body pose, neutral stance and step height.

``u0`` is the last touch-down of the swings A has in progress at its seam and
``u1 = L - lead_B`` the first lift-off of the swings B has in progress at its seam, so
those swings are exactly A's and B's. Stances fixed before ``u0`` take A's anchors, those
ending after ``u1`` B's, the others the blended neutral point at their mid-stance; stance
feet are fixed in the world throughout, and swings leave and land with the stance foot's
position, velocity and acceleration (:mod:`gaits.swing`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from gaits.body_motion import exp_se2
from gaits.infra.errors import HexaplanError
from gaits.library.body_blend import BodyBlend, smoothstep
from gaits.stability import support_margins
from gaits.swing import SwingEnds, swing_lift, swing_xy
from gaits.trajectory import FootPath, GaitGeometry, seam_swings

__all__ = ["TransitionError", "TransitionPath", "sample_phases"]

Array = npt.NDArray[np.float64]
_EPS = 1e-9


def _same_pattern(a: GaitGeometry, b: GaitGeometry) -> bool:
    """Whether two moves step on one schedule: the same duty factor and leg phases."""
    pa, pb = a.pattern, b.pattern
    return abs(pa.duty_factor - pb.duty_factor) < _EPS and all(
        abs((pa.phases[leg] - pb.phases[leg] + 0.5) % 1.0 - 0.5) < _EPS for leg in a.legs)


class TransitionError(HexaplanError):
    """A transition cannot be laid out (its moves, and why)."""


@dataclass(frozen=True)
class _Leg:
    """One leg's steps: touch-downs (k,) and lift-offs (k,) in u; stance k is td[k]..lo[k]."""

    td: Array
    lo: Array
    anchors: Array  # (k, 2) world anchors of each stance [mm]


def sample_phases(length: float, per_cycle_a: int, per_cycle_b: int) -> Array:
    """Sample phases on [0, length]: A's spacing from 0, B's spacing back from the end.

    So the samples next to each end are spaced exactly as the neighbouring loop's.
    """
    ha, hb = 1.0 / per_cycle_a, 1.0 / per_cycle_b
    head = np.arange(0.0, length / 2 + 1e-12, ha)
    tail = length - np.arange(0.0, length / 2 + 1e-12, hb)
    u = np.unique(np.round(np.concatenate([head, tail]), 12))
    keep = np.concatenate([[True], np.diff(u) > 0.25 * min(ha, hb)])
    u = u[keep]
    u[-1] = length
    return u


class TransitionPath:
    """A sampled transition from move A's loop seam to move B's.

    Attributes:
        name: ``<A>-><B>``.
        length: ``L`` [cycles of phase].
        window: ``(u0, u1)``, the blend window.
        path: the samples (a :class:`~gaits.trajectory.FootPath`, segment ``transition``):
            ``phase`` (n,) u; ``feet_mm`` (n, 6, 3) body frame; ``contact`` (n, 6);
            ``margin_mm`` (n,); ``body_pose`` (n, 3) x_mm, y_mm, yaw_rad in A's seam frame.
        twist: (n, 3) body twist per cycle ``xi(u)`` at the samples (mm, mm, rad).
        phase_shift: per leg, the re-phasing ``Delta_i`` [cycles].
    """

    def __init__(self, a: GaitGeometry, b: GaitGeometry, name: str, blend_cycles: float,
                 samples_per_cycle: int, like: TransitionPath | None = None) -> None:
        """Lay out the blend of ``blend_cycles`` and sample it ``samples_per_cycle`` a cycle.

        ``like``: the same transition sampled otherwise, whose layout (the body's blend and
        every leg's steps, which do not depend on the samples) is taken as it is.
        """
        self.a, self.b, self.name = a, b, name
        beta_a, beta_b = a.pattern.duty_factor, b.pattern.duty_factor
        legs = a.legs
        phi_a = np.array([a.pattern.phases[leg] for leg in legs])
        phi_b = np.array([b.pattern.phases[leg] for leg in legs])
        # A's swings in progress at its seam land by u0; B's in progress at its seam lift
        # off lead_b before it. Between moves of one pattern (the legs keep their
        # schedule), only a swing strictly inside a seam is in progress there: one that
        # lifts off or lands at the seam starts (or ends) the transition's own steps with
        # the stance state there (position and its first two derivatives), the loop's, so
        # the transition still leaves A's seam and reaches B's on their paths. Between
        # patterns (the legs re-phase), a swing that starts exactly at A's seam, or lands
        # exactly at B's, is kept as the loop's too: the re-phasing and the change of pace
        # get that room (without it the example library's wave-tripod pairs fail: a foot
        # 4.8 mm above the ground, a pace toppra cannot reach).
        if _same_pattern(a, b):
            u0, lead_b = seam_swings(a.pattern)[1], seam_swings(b.pattern)[0]
        else:
            loc_a = np.mod(-phi_a, 1.0)          # local phase at u = 0
            u0 = float(np.max(np.where(loc_a > beta_a - _EPS, 1.0 - loc_a, 0.0)))
            loc_b = np.mod(-phi_b, 1.0)
            loc_b = np.where((loc_b < _EPS) | (loc_b > 1.0 - _EPS), 1.0, loc_b)  # landing
            lead_b = float(np.max(np.where(loc_b > beta_b + _EPS, loc_b - beta_b, 0.0)))
        self.length = u0 + blend_cycles + lead_b
        self.window = (u0, u0 + blend_cycles)
        delta = np.mod(phi_a - phi_b - self.length + 0.5, 1.0) - 0.5
        self.phase_shift = delta
        self._phi_a, self._delta = phi_a, delta
        self._beta = (beta_a, beta_b)
        self._pose: BodyBlend
        self._legs: list[_Leg]
        if like is not None and like.window == self.window and like.a is a and like.b is b:
            self._pose, self._legs = like.pose_blend, like._legs
        else:
            self._pose = BodyBlend(a, b, self.window)
            self._legs = self._steps()
        u = sample_phases(self.length, samples_per_cycle, samples_per_cycle)
        self.path = self._sample(u)
        self.twist = self._pose.twist(u)[0]
        self.twist.setflags(write=False)

    def blend(self, u: npt.ArrayLike) -> tuple[Array, Array, Array]:
        """``b(u)`` and its first two derivatives over the blend window, each (n,)."""
        u0, u1 = self.window
        x = (np.asarray(u, dtype=float) - u0) / (u1 - u0)
        b, db, ddb = smoothstep(x)
        return b, db / (u1 - u0), ddb / (u1 - u0) ** 2

    def _theta(self, i: int | npt.NDArray[np.int64], u: Array) -> Array:
        """Leg ``i``'s step phase at ``u`` (``i`` an index array: one leg per element)."""
        return u - self._phi_a[i] + self._delta[i] * self.blend(u)[0]

    def _steps(self) -> list[_Leg]:
        """Every leg's touch-downs and lift-offs over [-2, L + 2], and its stance anchors."""
        lo_u, hi_u = -2.0, self.length + 2.0
        grid = np.linspace(lo_u, hi_u, int((hi_u - lo_u) * 2000) + 1)
        beta_a, beta_b = self._beta
        duty = beta_a + (beta_b - beta_a) * self.blend(grid)[0]
        thetas, ks, legs = [], [], []
        for i in range(len(self.a.legs)):
            theta = self._theta(i, grid)
            if np.any(np.diff(theta) <= 0):
                raise TransitionError(f"{self.name}: leg {self.a.legs[i]} would step "
                                      "backwards in phase; expected a longer blend")
            k = np.arange(math.ceil(theta[0]), math.floor(theta[-1]) + 1).astype(float)
            thetas.append(theta)
            ks.append(k)
            legs.append(np.full(k.shape, i))
        k_all, leg_all = np.concatenate(ks), np.concatenate(legs)
        td = self._roots(leg_all, grid, thetas, k_all)
        # Lift-off: the first u after touch-down where theta - k reaches the duty factor
        # blended at that u (so lift-offs after the window are exactly B's).
        lo = self._roots(leg_all, grid, [t - duty for t in thetas], k_all, after=td)
        out = []
        for i in range(len(self.a.legs)):
            mine = leg_all == i
            keep = lo[mine] < hi_u - 1e-6
            td_i, lo_i = td[mine][keep], lo[mine][keep]
            out.append(_Leg(td_i, lo_i, self._anchors(i, td_i, lo_i)))
        return out

    def _roots(self, legs: npt.NDArray[np.int64], grid: Array, values: list[Array], ks: Array,
               after: Array | None = None) -> Array:
        """For each ``ks[n]``: where leg ``legs[n]``'s ``values`` first reach it, refined.

        The first u (after ``after[n]``, when given). ``values[i]`` is leg i's ``theta_i``
        (``after`` None) or ``theta_i - duty`` (lift-offs after their touch-downs) sampled
        on ``grid``; each crossing's grid interval is refined by 24 bisections of the same
        function, all crossings at once.
        inf: never reached.
        """
        beta_a, beta_b = self._beta
        out = np.full(ks.shape, math.inf)
        lo, hi = np.zeros(ks.shape), np.zeros(ks.shape)
        refine = np.zeros(ks.shape, dtype=bool)
        for n, k in enumerate(ks):
            start = 0 if after is None else int(np.searchsorted(grid, after[n], side="right"))
            above = np.nonzero(values[legs[n]][start:] >= k)[0]
            if above.size == 0:
                continue
            j = start + int(above[0])
            if j == 0:
                out[n] = grid[0]
                continue
            lo[n], hi[n], refine[n] = grid[j - 1], grid[j], True
            if after is not None:
                lo[n] = max(lo[n], after[n])
        lo, hi, k, leg = lo[refine], hi[refine], ks[refine], legs[refine]
        for _ in range(24):
            mid = 0.5 * (lo + hi)
            f = self._theta(leg, mid)
            if after is not None:
                f = f - (beta_a + (beta_b - beta_a) * self.blend(mid)[0])
            below = f - k < 0
            lo, hi = np.where(below, mid, lo), np.where(below, hi, mid)
        out[refine] = 0.5 * (lo + hi)
        return out

    def _anchors(self, i: int, td: Array, lo: Array) -> Array:
        """(k, 2) world anchors of leg i's stances [td, lo] (see the module docstring)."""
        u0, u1 = self.window
        beta_a, beta_b = self._beta
        early, late = td <= u0 + _EPS, lo >= u1 - _EPS
        both = np.nonzero(early & late)[0]
        if both.size:
            k = int(both[0])
            raise TransitionError(
                f"{self.name}: leg {self.a.legs[i]} stays down through the whole blend "
                f"(u {td[k]:.3f} to {lo[k]:.3f}); expected a longer blend")
        pose = self._pose
        out = np.empty((td.shape[0], 2))
        if early.any():   # A's periodic anchor: mid-stance under A's schedule
            out[early] = exp_se2(td[early] + beta_a / 2, self.a.twist_per_cycle,
                                 self.a.stance_xy_mm[i])
        if late.any():    # B's periodic anchor, from the pose at u1 onward
            rel = exp_se2(lo[late] - beta_b / 2 - u1, self.b.twist_per_cycle,
                          self.b.stance_xy_mm[i])
            out[late] = pose.to_world(np.full(rel.shape[0], u1), rel)
        mid = ~early & ~late
        if mid.any():
            m = 0.5 * (td[mid] + lo[mid])
            out[mid] = pose.to_world(m, pose.stance(m)[:, i])
        return out

    def _states(self, anchors: Array, u: Array) -> tuple[Array, Array, Array]:
        """Stance foot position, d/du and d2/du2 (each (m, 2)) in the walking frame."""
        pose = self.pose_blend
        p = pose.to_body(u, anchors)
        xi, dxi = pose.twist(u)
        w = xi[:, 2:3]
        jp = np.column_stack([-p[:, 1], p[:, 0]])
        dp = -(xi[:, :2] + w * jp)
        jdp = np.column_stack([-dp[:, 1], dp[:, 0]])
        ddp = -(dxi[:, :2] + dxi[:, 2:3] * jp + w * jdp)
        return p, dp, ddp

    @property
    def pose_blend(self) -> BodyBlend:
        """The blended body motion, pose and stance."""
        return self._pose

    def walking_feet(self, u: npt.ArrayLike) -> tuple[Array, npt.NDArray[np.bool_]]:
        """Feet (n, 6, 3) in the walking frame [mm] and contact (n, 6) at phases ``u``."""
        s = np.atleast_1d(np.asarray(u, dtype=float))
        n = s.shape[0]
        nlegs = len(self._legs)
        feet = np.empty((n, nlegs, 3))
        contact = np.zeros((n, nlegs), dtype=bool)
        ground = -self._pose.height(s)
        b_frac = self.blend
        for i, leg in enumerate(self._legs):
            # stance k: [td[k], lo[k]); swing k: [lo[k], td[k + 1])
            k_st = np.searchsorted(leg.td, s + _EPS, side="right") - 1
            in_stance = (k_st >= 0) & (s < leg.lo[np.clip(k_st, 0, None)] - _EPS)
            if np.any(k_st < 0) or np.any(~in_stance & (k_st + 1 >= len(leg.td))):
                raise HexaplanError(f"{self.name}: phase outside the transition's steps")
            st = np.nonzero(in_stance)[0]
            if st.size:
                p = self._pose.to_body(s[st], leg.anchors[k_st[st]])
                feet[st, i, :2] = p
                feet[st, i, 2] = ground[st]
                contact[st, i] = True
            sw = np.nonzero(~in_stance)[0]
            swings = np.unique(k_st[sw])
            lift = self._states(leg.anchors[swings], leg.lo[swings])
            land = self._states(leg.anchors[swings + 1], leg.td[swings + 1])
            for n, k in enumerate(swings):
                m = sw[k_st[sw] == k]
                t0, t1 = float(leg.lo[k]), float(leg.td[k + 1])
                ends = SwingEnds(lift[0][n], lift[1][n], lift[2][n],
                                 land[0][n], land[1][n], land[2][n])
                mid = float(b_frac(np.array([0.5 * (t0 + t1)]))[0][0])
                profile = self.a.profile if mid < 0.5 else self.b.profile
                height = self.a.step_height_mm + mid * (self.b.step_height_mm
                                                        - self.a.step_height_mm)
                tau = (s[m] - t0) / (t1 - t0)
                feet[m, i, :2] = swing_xy(profile, tau, t1 - t0, ends)
                feet[m, i, 2] = ground[m] + swing_lift(profile, tau, height)
        return feet, contact

    def evaluate(self, u: npt.ArrayLike) -> tuple[Array, npt.NDArray[np.bool_]]:
        """Body-frame feet (n, 6, 3) [mm] and contact (n, 6) at phases ``u``."""
        s = np.atleast_1d(np.asarray(u, dtype=float))
        feet_w, contact = self.walking_feet(s)
        return self._pose.walking_to_body(s, feet_w), contact

    def _sample(self, u: Array) -> FootPath:
        feet_w, contact = self.walking_feet(u)
        com = self._pose.com_walking(u)
        margin = support_margins(feet_w[:, :, :2], contact, com[:, :2])
        body = self._pose.body_pose(u)
        feet_b = self._pose.walking_to_body(u, feet_w)
        for arr in (u, feet_b, contact, margin, body):
            arr.setflags(write=False)
        return FootPath("transition", u, feet_b, contact, margin, body)
