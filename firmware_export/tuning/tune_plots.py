"""Plots of a tune (speed against each varied key) and of an envelope (polar)."""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

from planner.visual.plots import figure_png, plt

if TYPE_CHECKING:
    from firmware_export.tuning.envelope_search import Envelope
    from firmware_export.tuning.tuner import TuneResult

__all__ = ["tune_png", "envelope_png"]


def tune_png(result: TuneResult) -> bytes:
    """Speed against each varied key: passing and failed candidates, the feasible region.

    One panel per key. Passing candidates are dots at their speed; failed ones crosses at
    zero speed; the band is the span of the key's values among passing candidates (the
    feasible region seen along that key); the star is the tuned spec, the ring the start.
    """
    keys = result.space.keys
    cols = min(3, len(keys))
    rows = math.ceil(len(keys) / cols)
    fig, axes = plt.subplots(rows, cols, figsize=(4.5 * cols, 3.6 * rows), squeeze=False,
                             layout="constrained")
    fig.suptitle(f"{result.spec.name}: tuned {result.best.speed:.1f} {result.unit} "
                 f"(start {result.start.speed:.1f}), bound by {result.binding}")
    ok = [e for e in result.evaluations if e.feasible and e.speed is not None]
    bad = [e for e in result.evaluations if not e.feasible]
    for i, k in enumerate(keys):
        ax = axes[i // cols, i % cols]
        if ok:
            xs = np.array([e.values[i] for e in ok])
            ax.axvspan(float(xs.min()), float(xs.max()), color="tab:green", alpha=0.12,
                       label="feasible span")
            ax.scatter(xs, [e.speed for e in ok], s=10, color="tab:blue", label="passes")
        if bad:
            ax.scatter([e.values[i] for e in bad], [0.0] * len(bad), s=12, marker="x",
                       color="tab:red", alpha=0.6, label="fails")
        ax.scatter([result.start.values[i]], [result.start.speed], s=90, facecolors="none",
                   edgecolors="black", label="start")
        ax.scatter([result.best.values[i]], [result.best.speed], s=160, marker="*",
                   color="gold", edgecolors="black", zorder=5, label="tuned")
        ax.set_xlim(k.low, k.high)
        ax.set_xlabel(k.key)
        ax.set_ylabel(f"speed [{result.unit}]")
        ax.grid(True, alpha=0.3)
        if i == 0:
            ax.legend(fontsize=7, loc="lower right")
    for j in range(len(keys), rows * cols):
        axes[j // cols, j % cols].set_visible(False)
    return figure_png(fig)


def envelope_png(env: Envelope) -> bytes:
    """The highest sustained speed at each heading (polar, mm/s) and the turn (deg/s)."""
    fig = plt.figure(figsize=(7.0, 7.0), layout="constrained")
    ax = fig.add_subplot(projection="polar")
    rows = [(h.heading_deg or 0.0, h.speed) for h in env.headings if h.speed is not None]
    if rows:
        theta = np.radians([a for a, _ in rows] + [rows[0][0]])
        r = [v for _, v in rows] + [rows[0][1]]
        ax.plot(theta, r, color="tab:blue", marker="o", ms=4)
        ax.fill(theta, r, color="tab:blue", alpha=0.15)
    ax.set_theta_zero_location("N")  # type: ignore[attr-defined]
    ax.set_title(f"{env.robot} {env.pattern}: highest sustained speed [mm/s] by heading\n"
                 "(degrees counter-clockwise from forward: 90 = left)", fontsize=10)
    turn = env.turn
    if turn is not None and turn.speed is not None:
        fig.supxlabel(f"turn on the spot: {turn.speed:.1f} deg/s at {turn.stride:g} deg per "
                      f"cycle,\nbound by {turn.binding}", fontsize=9)
    return figure_png(fig)
