"""Static stability: the support polygon and the margin of the centre of mass inside it."""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

Array = npt.NDArray[np.float64]


def convex_hull(points_xy: npt.ArrayLike) -> Array:
    """Counter-clockwise convex hull (k, 2) of 2-D points (monotone chain)."""
    pts = np.unique(np.asarray(points_xy, dtype=float).reshape(-1, 2), axis=0)
    if len(pts) <= 2:
        return pts

    def cross(o: Array, a: Array, b: Array) -> float:
        return float((a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0]))

    lower: list[Array] = []
    for p in pts:
        while len(lower) >= 2 and cross(lower[-2], lower[-1], p) <= 1e-12:
            lower.pop()
        lower.append(p)
    upper: list[Array] = []
    for p in pts[::-1]:
        while len(upper) >= 2 and cross(upper[-2], upper[-1], p) <= 1e-12:
            upper.pop()
        upper.append(p)
    return np.array(lower[:-1] + upper[:-1])


def _segment_distance(p: Array, a: Array, b: Array) -> float:
    ab = b - a
    denom = float(ab @ ab)
    t = 0.0 if denom == 0 else float(np.clip((p - a) @ ab / denom, 0.0, 1.0))
    return float(np.linalg.norm(p - (a + t * ab)))


def support_margin(feet_xy: npt.ArrayLike, com_xy: npt.ArrayLike) -> float:
    """Signed distance [mm] of ``com_xy`` from the support polygon's boundary.

    Positive inside (the distance to the nearest edge), negative outside (minus the
    distance to the polygon). With fewer than three feet, or collinear feet, the polygon
    has no area and the margin is minus the distance to the segment or point (0 on it);
    with no feet it is ``-inf``.
    """
    c = np.asarray(com_xy, dtype=float).reshape(2)
    pts = np.asarray(feet_xy, dtype=float).reshape(-1, 2)
    if len(pts) == 0:
        return float("-inf")
    hull = convex_hull(pts)
    if len(hull) == 1:
        return -float(np.linalg.norm(c - hull[0]))
    if len(hull) == 2:
        return -_segment_distance(c, hull[0], hull[1])
    edges = np.roll(hull, -1, axis=0) - hull
    rel = c - hull
    cross = edges[:, 0] * rel[:, 1] - edges[:, 1] * rel[:, 0]
    signed = cross / np.linalg.norm(edges, axis=1)
    if np.all(signed >= 0):
        return float(np.min(signed))
    return -min(_segment_distance(c, hull[i], hull[(i + 1) % len(hull)])
                for i in range(len(hull)))
