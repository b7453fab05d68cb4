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


def support_margins(feet_xy: npt.ArrayLike, contact: npt.ArrayLike,
                    com_xy: npt.ArrayLike) -> Array:
    """:func:`support_margin` for many samples at once.

    Args:
        feet_xy: (n, m, 2) foot positions [mm].
        contact: (n, m) which feet are on the ground.
        com_xy: (2,) or (n, 2) centre of mass projection [mm].

    Returns:
        (n,) signed margins [mm].

    A hull edge is an ordered pair of ground feet with every other ground foot on its
    left; samples whose support has no area fall back to :func:`support_margin`.
    """
    p = np.asarray(feet_xy, dtype=float)
    on = np.asarray(contact, dtype=bool)
    n, m, _ = p.shape
    c = np.broadcast_to(np.asarray(com_xy, dtype=float), (n, 2))
    a = p[:, :, None, :]                       # (n, m, 1, 2) edge start i
    b = p[:, None, :, :]                       # (n, 1, m, 2) edge end j
    e = b - a                                  # (n, m, m, 2)
    length = np.linalg.norm(e, axis=-1)        # (n, m, m)
    rel = p[:, None, None, :, :] - a[:, :, :, None, :]          # (n, m, m, m, 2) point k
    cross = e[..., None, 0] * rel[..., 1] - e[..., None, 1] * rel[..., 0]
    others_left = np.all((cross >= -1e-9 * np.maximum(length[..., None], 1.0))
                         | ~on[:, None, None, :], axis=-1)
    pair = on[:, :, None] & on[:, None, :] & (length > 1e-9)
    edge = pair & others_left                  # (n, m, m)
    rc = c[:, None, None, :] - a               # (n, m, m, 2)
    with np.errstate(invalid="ignore", divide="ignore"):
        signed = (e[..., 0] * rc[..., 1] - e[..., 1] * rc[..., 0]) / length
        t = np.clip(np.sum(rc * e, axis=-1) / length**2, 0.0, 1.0)
    seg = np.linalg.norm(rc - t[..., None] * e, axis=-1)
    inside_margin = np.where(edge, signed, np.inf).min(axis=(1, 2))
    outside_dist = np.where(edge, seg, np.inf).min(axis=(1, 2))
    out = np.where(inside_margin >= 0, inside_margin, -outside_dist)
    area = on.sum(axis=1) >= 3
    n_edges = edge.sum(axis=(1, 2))
    flat = ~area | (n_edges < 3)
    for k in np.flatnonzero(flat):
        out[k] = support_margin(p[k, on[k]], c[k])
    return out
