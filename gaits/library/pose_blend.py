"""Foot trajectories from one held pose to another: sit down, stand up, lean, re-stance.

The body's height, orientation and offset blend with a quintic smoothstep over the phase
``u`` in ``[0, 1]``; feet stay fixed in the world (the walking frame does not move). A leg
whose neutral foot differs between the poses steps to its new place: the tripod
{LF, RM, LR} over ``u`` in [0.1, 0.45], then {RF, LM, RR} over [0.55, 0.9], so three feet are
always down. Both ends are at rest.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
from scipy.spatial.transform import Rotation

from gaits.library.body_blend import smoothstep
from gaits.stability import support_margins
from gaits.swing import swing_lift
from gaits.trajectory import FootPath, GaitGeometry

__all__ = ["Pose", "PoseBlendPath", "pose_of", "pose_blend"]

Array = npt.NDArray[np.float64]
_FIRST = ("LF", "RM", "LR")
_WINDOWS = ((0.1, 0.45), (0.55, 0.9))


@dataclass(frozen=True)
class Pose:
    """A held pose, resolved (mm).

    Attributes:
        name: its name.
        legs: leg names in robot-file order.
        stance_xy_mm: (6, 2) neutral feet in the walking frame [mm].
        height_mm: body height above the ground [mm].
        rotation: (3, 3) body orientation in the walking frame.
        offset_mm: (3,) body origin in the walking frame [mm].
        com_body_mm: (3,) centre of mass in the body frame [mm].
    """

    name: str
    legs: tuple[str, ...]
    stance_xy_mm: Array
    height_mm: float
    rotation: Array
    offset_mm: Array
    com_body_mm: Array

    def same_as(self, other: Pose, tol_mm: float = 1e-6) -> bool:
        """Whether two poses put the body and feet in the same place."""
        return bool(np.allclose(self.stance_xy_mm, other.stance_xy_mm, atol=tol_mm)
                    and abs(self.height_mm - other.height_mm) <= tol_mm
                    and np.allclose(self.rotation, other.rotation, atol=1e-9)
                    and np.allclose(self.offset_mm, other.offset_mm, atol=tol_mm))


def pose_of(geom: GaitGeometry, name: str) -> Pose:
    """The pose a walking move stands in before its start and after its stop."""
    return Pose(name, geom.legs, geom.stance_xy_mm, geom.height_mm, geom.pose_rotation,
                geom.pose_offset_mm, geom.com_body_mm)


class PoseBlendPath:
    """A sampled blend from pose ``a`` to pose ``b`` (see the module).

    Attributes:
        name: ``<a>-><b>``.
        length: 1 (cycles of phase).
        path: the samples (a :class:`~gaits.trajectory.FootPath`, segment ``pose``).
    """

    def __init__(self, a: Pose, b: Pose, name: str, step_height_mm: float,
                 samples: int) -> None:
        self.a, self.b, self.name, self.length = a, b, name, 1.0
        self.step_height_mm = step_height_mm
        rel = Rotation.from_matrix(np.asarray(a.rotation).T @ np.asarray(b.rotation))
        self._rotvec = rel.as_rotvec()
        moves = np.linalg.norm(np.asarray(b.stance_xy_mm) - np.asarray(a.stance_xy_mm),
                               axis=1) > 1e-6
        self.stepping = tuple(leg for leg, m in zip(a.legs, moves, strict=True) if m)
        self._window = [(_WINDOWS[0] if leg in _FIRST else _WINDOWS[1]) if m else None
                        for leg, m in zip(a.legs, moves, strict=True)]
        u = np.linspace(0.0, 1.0, max(2, samples) + 1)
        feet_w, contact = self.walking_feet(u)
        com = self._com(u)
        margin = support_margins(feet_w[:, :, :2], contact, com[:, :2])
        feet_b = self._to_body(u, feet_w)
        body = np.zeros((u.shape[0], 3))
        for arr in (u, feet_b, contact, margin, body):
            arr.setflags(write=False)
        self.path = FootPath("pose", u, feet_b, contact, margin, body)

    def _frac(self, u: Array) -> Array:
        return smoothstep(u)[0]

    def _rotation(self, u: Array) -> Array:
        rel = Rotation.from_rotvec(self._frac(u)[:, None] * self._rotvec).as_matrix()
        return np.einsum("ij,njk->nik", np.asarray(self.a.rotation), rel)

    def _offset(self, u: Array) -> Array:
        a, b = np.asarray(self.a.offset_mm), np.asarray(self.b.offset_mm)
        return a + self._frac(u)[:, None] * (b - a)

    def _height(self, u: Array) -> Array:
        return self.a.height_mm + self._frac(u) * (self.b.height_mm - self.a.height_mm)

    def _com(self, u: Array) -> Array:
        return np.einsum("nij,j->ni", self._rotation(u),
                         np.asarray(self.a.com_body_mm)) + self._offset(u)

    def _to_body(self, u: Array, feet_w: Array) -> Array:
        rel = feet_w - self._offset(u)[:, None, :]
        return np.einsum("nlj,njk->nlk", rel, self._rotation(u))

    def walking_feet(self, u: npt.ArrayLike) -> tuple[Array, npt.NDArray[np.bool_]]:
        """Feet (n, 6, 3) in the walking frame [mm] and contact (n, 6) at phases ``u``."""
        s = np.clip(np.atleast_1d(np.asarray(u, dtype=float)), 0.0, 1.0)
        n = s.shape[0]
        a, b = np.asarray(self.a.stance_xy_mm), np.asarray(self.b.stance_xy_mm)
        feet = np.empty((n, len(self.a.legs), 3))
        contact = np.ones((n, len(self.a.legs)), dtype=bool)
        ground = -self._height(s)
        for i, window in enumerate(self._window):
            feet[:, i, :2] = a[i]
            feet[:, i, 2] = ground
            if window is None:
                continue
            t0, t1 = window
            tau = np.clip((s - t0) / (t1 - t0), 0.0, 1.0)
            move = smoothstep(tau)[0]
            feet[:, i, :2] = a[i] + move[:, None] * (b[i] - a[i])
            up = (s > t0) & (s < t1)
            feet[:, i, 2] = ground + swing_lift("smooth", tau, self.step_height_mm) * up
            contact[up, i] = False
        return feet, contact

    def evaluate(self, u: npt.ArrayLike) -> tuple[Array, npt.NDArray[np.bool_]]:
        """Body-frame feet (n, 6, 3) [mm] and contact (n, 6) at phases ``u``."""
        s = np.atleast_1d(np.asarray(u, dtype=float))
        feet_w, contact = self.walking_feet(s)
        return self._to_body(np.clip(s, 0.0, 1.0), feet_w), contact


def pose_blend(a: Pose, b: Pose, name: str, step_height_mm: float = 30.0,
               samples: int = 240) -> PoseBlendPath:
    """Sample the blend from pose ``a`` to pose ``b`` (``samples`` over the blend)."""
    if not math.isfinite(step_height_mm) or step_height_mm < 0:
        raise ValueError(f"step height {step_height_mm!r}; expected >= 0 mm")
    return PoseBlendPath(a, b, name, step_height_mm, samples)
