"""The blend length of a transition: the shortest that lays out and keeps the margin.

:func:`transition_path` tries blend lengths from the asked one upward in steps of
:data:`BLEND_STEP` and takes the first whose steps lay out (:mod:`gaits.library.transition`)
and whose stability margin stays above the floor at every sample, screened first at a fifth
of the samples (a subset of the full samples, so the screen never changes the outcome).
"""

from __future__ import annotations

import numpy as np

from gaits.library.transition import TransitionError, TransitionPath
from gaits.trajectory import GaitGeometry

__all__ = ["transition_path", "BLEND_STEP", "MARGIN_FLOOR_MM"]


#: Blend lengths tried, in cycles: from the asked one up by a twelfth of a cycle.
BLEND_STEP = 1.0 / 12.0
#: The stability margin [mm] a searched blend keeps at every sample.
MARGIN_FLOOR_MM = 2.0


def transition_path(a: GaitGeometry, b: GaitGeometry, name: str, blend_cycles: float = 1.0,
                    samples_per_cycle: int = 240, max_blend_cycles: float = 3.0,
                    margin_floor_mm: float | None = MARGIN_FLOOR_MM) -> TransitionPath:
    """Lay out and sample the transition from A's loop seam to B's (see the module).

    Blend lengths from ``blend_cycles`` up to ``max_blend_cycles`` in steps of
    :data:`BLEND_STEP` are tried; the first that lays the steps out (no leg down through
    the whole window, no phase running backwards) and keeps the stability margin at or
    above ``margin_floor_mm`` at every sample is taken (first screened at a fifth of the
    samples). ``margin_floor_mm`` None takes the first that lays out.

    Raises:
        TransitionError: no blend length qualifies; the message gives the best margin
            found and where.
    """
    tried: list[tuple[float, float, float, tuple[str, ...]]] = []
    reasons: list[str] = []
    steps = int(round((max_blend_cycles - blend_cycles) / BLEND_STEP))
    for k in range(max(steps, 0) + 1):
        blend = blend_cycles + k * BLEND_STEP
        try:
            coarse = TransitionPath(a, b, name, blend, max(24, samples_per_cycle // 5))
        except TransitionError as err:
            reasons.append(str(err))
            continue
        if margin_floor_mm is not None and float(np.min(coarse.path.margin_mm)) < \
                margin_floor_mm:
            tried.append(_worst(coarse, blend))
            continue
        full = TransitionPath(a, b, name, blend, samples_per_cycle, like=coarse)
        if margin_floor_mm is None or float(np.min(full.path.margin_mm)) >= margin_floor_mm:
            return full
        tried.append(_worst(full, blend))
    if not tried:
        raise TransitionError(reasons[-1] if reasons else f"{name}: no blend laid out")
    blend, margin, u, down = max(tried, key=lambda t: t[1])
    raise TransitionError(
        f"{name}: no blend of {blend_cycles:g} to {max_blend_cycles:g} cycles keeps the "
        f"stability margin at {margin_floor_mm:g} mm or more; the best ({blend:.3f} cycles) "
        f"reaches {margin:.2f} mm at phase {u:.3f} with legs {', '.join(down)} down")


def _worst(tr: TransitionPath, blend: float) -> tuple[float, float, float, tuple[str, ...]]:
    k = int(np.argmin(tr.path.margin_mm))
    down = tuple(leg for leg, c in zip(tr.a.legs, tr.path.contact[k], strict=True) if c)
    return blend, float(tr.path.margin_mm[k]), float(tr.path.phase[k]), down
