"""The studies' plots: CasADi against the geometric IK, and the paper's workspace error maps.

Each returns a PNG as bytes, drawn with the plan plots' size and style
(:mod:`planner.visual.plots`).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
import numpy.typing as npt

from planner.model.robot import JOINT_NAMES, Robot
from planner.visual.plots import SIZE_IN, figure_png, plt

if TYPE_CHECKING:
    from firmware_export.studies.compare import Comparison

Array = npt.NDArray[np.float64]


def compare_png(cmp: Comparison, robot: Robot, title: str) -> bytes:
    """Both methods' angles over the cycle, and their difference, per joint type."""
    fig, axes = plt.subplots(2, 3, figsize=SIZE_IN, layout="constrained")
    fig.suptitle(f"{title}: CasADi plan vs geometric IK over one cycle")
    phase = cmp.phase["cycle"]
    for k, name in enumerate(JOINT_NAMES):
        for i, leg in enumerate(robot.legs):
            j = 3 * i + k
            line, = axes[0, k].plot(phase, np.degrees(cmp.angles_casadi["cycle"][:, j]),
                                    label=f"{leg.name} casadi")
            axes[0, k].plot(phase, np.degrees(cmp.angles_geometric["cycle"][:, j]), "--",
                            color=line.get_color(), lw=0.8)
            diff = np.abs(cmp.angles_casadi["cycle"][:, j] - cmp.angles_geometric["cycle"][:, j])
            axes[1, k].semilogy(phase, np.maximum(diff, 1e-18), color=line.get_color(),
                                label=leg.name)
        axes[0, k].set(title=f"{name} (solid casadi, dashed geometric)",
                       xlabel="gait phase [cycles]", ylabel="angle [deg]")
        axes[1, k].set(title=f"{name}: |casadi - geometric|", xlabel="gait phase [cycles]",
                       ylabel="difference [rad]")
    axes[1, 0].legend(fontsize=8)
    return figure_png(fig)


def workspace_png(title: str, x: Array, y: Array, errors: dict[str, Array]) -> bytes:
    """Heat maps of foot error [mm] over a grid (x, y) [mm], one panel per rounding mode."""
    fig, axes = plt.subplots(1, len(errors), figsize=(15.0, 5.5), layout="constrained")
    top = max(float(np.nanmax(e)) for e in errors.values())
    images = []
    for ax, (mode, err) in zip(np.atleast_1d(axes), errors.items(), strict=True):
        images.append(ax.pcolormesh(x, y, err, vmin=0.0, vmax=top, shading="auto",
                                    cmap="viridis"))
        ax.set(title=f"{mode}: worst {np.nanmax(err):.2f} mm, mean {np.nanmean(err):.2f} mm",
               xlabel="x, outward [mm]", ylabel="y, sideways [mm]", aspect="equal")
    fig.colorbar(images[0], ax=axes, label="foot error [mm]")
    fig.suptitle(title)
    return figure_png(fig)
