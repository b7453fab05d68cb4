"""Stances and swings of every leg on a phase range, for one speed profile.

A leg alternates stances (the foot fixed in the world, at its anchor) and swings (from
lift-off to the next touch-down with the chosen profile); :meth:`Schedule.walking_feet`
evaluates every foot at any phase of the range.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
import numpy.typing as npt

from gaits.body_motion import SpeedProfile, exp_se2, twist_field
from gaits.infra.errors import HexaplanError
from gaits.swing import SwingEnds, swing_lift, swing_xy

if TYPE_CHECKING:
    from gaits.trajectory import GaitGeometry

__all__ = ["Schedule"]

Array = npt.NDArray[np.float64]
_EPS = 1e-9


@dataclass(frozen=True)
class _Stance:
    lo: float
    hi: float
    anchor: float  # Sigma_w


@dataclass(frozen=True)
class _Swing:
    lo: float
    hi: float
    ends: SwingEnds


class Schedule:
    """Stances and swings of every leg on a phase range, for one speed profile."""

    def __init__(self, geom: GaitGeometry, speed: SpeedProfile, lo: float, hi: float) -> None:
        self.geom, self.speed, self.lo, self.hi = geom, speed, lo, hi
        self.pieces: list[list[_Stance | _Swing]] = [
            self._leg_pieces(i, geom.pattern.phases[leg]) for i, leg in enumerate(geom.legs)]

    def _swings(self, phi: float) -> list[tuple[float, float]]:
        """(lift-off, touch-down) phases of every whole swing of a leg inside [lo, hi]."""
        beta = self.geom.pattern.duty_factor
        out = []
        for k in range(int(np.floor(self.lo)) - 2, int(np.ceil(self.hi)) + 2):
            s0, s1 = phi + beta + k, phi + 1 + k
            if s0 >= self.lo - 1e-12 and s1 <= self.hi + 1e-12:
                out.append((s0, s1))
        return out

    def _anchor(self, j: int, stances: list[tuple[float, float]]) -> float:
        """Walked distance (cycles) at which stance ``j``'s foot is at its neutral point.

        The first and last stances of a walk with transitions stay where the walk starts
        and ends; stances overlapping the steady part take the periodic anchors, so the
        transitions end exactly in the periodic cycle's state.
        """
        speed = self.speed
        a, b = stances[j]
        steady = (speed.up[1] if speed.up else -np.inf, speed.down[0] if speed.down else np.inf)
        if j == 0 and speed.up is not None:
            return float(speed.walked(np.array([self.lo]))[0])
        if j == len(stances) - 1 and speed.down is not None:
            return float(speed.walked(np.array([self.hi]))[0])
        if b >= steady[0] and a <= steady[1]:
            return float(speed.walked_steady(np.array([(a + b) / 2]))[0])
        return float(speed.walked(np.array([(a + b) / 2]))[0])

    def _leg_pieces(self, i: int, phi: float) -> list[_Stance | _Swing]:
        """Leg ``i``'s alternating stances and swings.

        Each swing leaves and lands with its neighbouring stances' position, velocity and
        acceleration.
        """
        swings = self._swings(phi)
        bounds = [self.lo] + [b for sw in swings for b in sw] + [self.hi]
        stances = [(bounds[2 * j], bounds[2 * j + 1]) for j in range(len(swings) + 1)]
        anchors = [self._anchor(j, stances) for j in range(len(stances))]
        # Lift-off states (stance j at swing j's start) and touch-down states (stance j + 1
        # at its end), each batch in one call.
        lift = self._stance_states(i, np.array(anchors[:-1]),
                                   np.array([sw[0] for sw in swings]))
        land = self._stance_states(i, np.array(anchors[1:]),
                                   np.array([sw[1] for sw in swings]))
        pieces: list[_Stance | _Swing] = []
        for j, (a, b) in enumerate(stances):
            pieces.append(_Stance(a, b, anchors[j]))
            if j < len(swings):
                pieces.append(_Swing(swings[j][0], swings[j][1], SwingEnds(
                    lift[0][j], lift[1][j], lift[2][j], land[0][j], land[1][j], land[2][j])))
        return pieces

    def _stance_states(self, i: int, anchors: Array, s: Array) -> tuple[Array, Array, Array]:
        """Position, d/ds and d2/ds2 (each (m, 2)) of leg i's stance foot.

        For stances with anchors (m,), at phases s (m,).
        """
        xi = self.geom.twist_per_cycle
        if s.shape[0] == 0:
            empty = np.zeros((0, 2))
            return empty, empty, empty
        sigma, dsigma, walked = self.speed.parts(s)
        p = exp_se2(anchors - walked, xi, self.geom.stance_xy_mm[i])
        f = twist_field(xi, p)
        wf = xi[2] * np.column_stack([-f[:, 1], f[:, 0]])
        return p, -sigma[:, None] * f, -dsigma[:, None] * f + (sigma**2)[:, None] * wf

    def walking_feet(self, s: Array) -> tuple[Array, npt.NDArray[np.bool_]]:
        """Feet (n, 6, 3) in the walking frame [mm] and contact (n, 6) at phases s (n,)."""
        g = self.geom
        n = s.shape[0]
        feet = np.empty((n, len(g.legs), 3))
        contact = np.zeros((n, len(g.legs)), dtype=bool)
        walked = self.speed.walked(s)
        for i, pieces in enumerate(self.pieces):
            done = np.zeros(n, dtype=bool)
            for k, piece in enumerate(pieces):
                last = k == len(pieces) - 1
                # Boundaries within _EPS count for the later piece (rounding of phases).
                m = (s >= piece.lo - _EPS) & (
                    (s <= piece.hi + _EPS) if last else (s < piece.hi - _EPS)) & ~done
                if not m.any():
                    continue
                done |= m
                if isinstance(piece, _Stance):
                    xy = exp_se2(piece.anchor - walked[m], g.twist_per_cycle,
                                 g.stance_xy_mm[i])
                    z = np.full(int(m.sum()), -g.height_mm)
                    contact[m, i] = True
                else:
                    dur = piece.hi - piece.lo
                    tau = (s[m] - piece.lo) / dur
                    xy = swing_xy(g.profile, tau, dur, piece.ends)
                    z = -g.height_mm + swing_lift(g.profile, tau, g.step_height_mm)
                    # a walk from standing starts on six feet (and one to standing ends
                    # on them): a swing that begins with the walk is on the ground then
                    contact[m, i] = ((tau <= _EPS) & (piece.lo <= self.lo + _EPS)) | (
                        (tau >= 1.0 - _EPS) & (piece.hi >= self.hi - _EPS))
                feet[m, i, :2] = xy
                feet[m, i, 2] = z
            if not done.all():
                raise HexaplanError(f"phase {s[~done][0]} outside the walk [{self.lo}, {self.hi}]")
        return feet, contact
