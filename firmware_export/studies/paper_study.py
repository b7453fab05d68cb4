"""The paper's rounding study: eqs. (9)-(11), its four test points and Fig. 6's classes.

The paper's PC kept the fraction of each computed servo position and rounded it; its MCU
kept only the integer part. Each test point's foot lands where each set of steps puts it;
a coordinate *mismatches* when the two foot positions differ in it by more than the
threshold (0.1 mm by default). Classes as in Fig. 6: I match, II mismatch in z only,
III mismatch in y only, IV mismatch in both. In the paper's frame y is the horizontal reach
from the femur joint and z the depth below the hip; in the leg frame a point is
``(L1 + y, x, -z)``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from firmware_export.rounding.modes import ROUNDING
from firmware_export.rounding.quantise import quantise, round_steps
from gaits.infra.output_folder import json_file
from planner.ik import geometric_ik
from planner.model.kinematics import fk_leg
from planner.model.robot import Leg, Robot
from planner.model.servo import angles_to_pulses, pulses_to_angles, pulses_to_steps, steps_to_pulses

Array = npt.NDArray[np.float64]
PAPER_Y_MM = (50.0, 70.0, 89.0, 113.0)
PAPER_DEPTH_MM = 75.0
CLASSES = ("I", "II", "III", "IV")


@dataclass(frozen=True)
class PointResult:
    """One test point under the PC's and the MCU's rule.

    Attributes:
        y_mm, z_mm: the point in the paper's frame (reach from the femur joint, depth).
        steps_exact: (3,) real-valued steps (coxa, femur, tibia).
        steps_pc: (3,) rounded (PC); steps_mcu: (3,) integer part (MCU).
        foot_pc_mm, foot_mcu_mm: (3,) feet in the paper's frame (x, y, z).
        dy_mm, dz_mm: |PC - MCU| in y and z.
        cls: I, II, III or IV.
    """

    y_mm: float
    z_mm: float
    steps_exact: Array
    steps_pc: npt.NDArray[np.int64]
    steps_mcu: npt.NDArray[np.int64]
    foot_pc_mm: Array
    foot_mcu_mm: Array
    dy_mm: float
    dz_mm: float
    cls: str


def equations(leg: Leg, ys_mm: tuple[float, ...] = PAPER_Y_MM) -> dict[str, object]:
    """Eqs. (9)-(11): foot displacement of one servo step [mm]."""
    step = leg.joints[0].servo.rad_per_step
    return {
        "step_deg": math.degrees(step),
        "eq9_dy_tibia_mm": leg.tibia_mm * math.tan(step),
        "eq10_dz_femur_mm": leg.femur_mm * math.tan(step),
        "eq11_dx_coxa_mm": {f"{y:g}": y * math.tan(step) for y in ys_mm},
    }


def to_paper(points_leg: Array, leg: Leg) -> Array:
    """(n, 3) leg-frame points -> the paper's (x, y, z) (y from the femur joint, z down)."""
    p = np.atleast_2d(points_leg)
    return np.column_stack([p[:, 1], p[:, 0] - leg.coxa_mm, -p[:, 2]])


def classify(dy: Array, dz: Array, threshold_mm: float) -> list[str]:
    """Fig. 6 classes from |dy|, |dz| [mm]."""
    out = []
    for a, b in zip(np.atleast_1d(dy), np.atleast_1d(dz), strict=True):
        my, mz = a > threshold_mm, b > threshold_mm
        out.append("IV" if my and mz else "III" if my else "II" if mz else "I")
    return out


def points(leg: Leg, ys_mm: npt.ArrayLike = PAPER_Y_MM, depth_mm: float = PAPER_DEPTH_MM,
           threshold_mm: float = 0.1) -> list[PointResult]:
    """The PC's and the MCU's steps and feet for points (0, y, depth) of the paper's frame."""
    ys = np.asarray(ys_mm, dtype=float)
    targets = np.column_stack([leg.coxa_mm + ys, np.zeros_like(ys), np.full_like(ys, -depth_mm)])
    sol = geometric_ik.solve(targets, leg, chain=False)
    exact = pulses_to_steps(angles_to_pulses(sol.angles_rad, leg.joints), leg.joints)
    pc, mcu = round_steps(exact, "nearest"), round_steps(exact, "truncate")
    feet = {}
    for name, steps in (("pc", pc), ("mcu", mcu)):
        ang = pulses_to_angles(steps_to_pulses(steps, leg.joints), leg.joints)
        feet[name] = to_paper(fk_leg(ang, leg.links_mm), leg)
    dy = np.abs(feet["pc"][:, 1] - feet["mcu"][:, 1])
    dz = np.abs(feet["pc"][:, 2] - feet["mcu"][:, 2])
    classes = classify(dy, dz, threshold_mm)
    return [PointResult(float(ys[k]), depth_mm, exact[k], pc[k], mcu[k], feet["pc"][k],
                        feet["mcu"][k], float(dy[k]), float(dz[k]), classes[k])
            for k in range(ys.shape[0])]


def sweep(leg: Leg, y_from: float = 50.0, y_to: float = 113.0, step_mm: float = 0.1,
          depth_mm: float = PAPER_DEPTH_MM, threshold_mm: float = 0.1) -> dict[str, int]:
    """How often each class occurs over a fine sweep of y [mm] at the paper's depth."""
    n = round((y_to - y_from) / step_mm) + 1
    ys = np.linspace(y_from, y_to, n)
    counts = dict.fromkeys(CLASSES, 0)
    for r in points(leg, ys, depth_mm, threshold_mm):
        counts[r.cls] += 1
    return counts


def workspace_errors(robot: Robot, leg_name: str = "LF", height_mm: float | None = None,
                     spacing_mm: float = 2.0) -> tuple[Array, Array, dict[str, Array]]:
    """Foot error [mm] of each rounding mode over the leg's reachable region at a height.

    Returns the grid's x (nx,) and y (ny,) in the leg frame [mm] and, per mode, an
    (ny, nx) error map (NaN outside the reachable region inside the limits).
    """
    leg = robot.leg(leg_name)
    z = -(height_mm if height_mm is not None else robot.standing_height_mm)
    reach = leg.coxa_mm + leg.femur_mm + leg.tibia_mm
    x = np.arange(0.0, reach + spacing_mm, spacing_mm)
    y = np.arange(-reach, reach + spacing_mm, spacing_mm)
    gx, gy = np.meshgrid(x, y)
    targets = np.column_stack([gx.ravel(), gy.ravel(), np.full(gx.size, z)])
    sol = geometric_ik.solve(targets, leg, chain=False, strict=False)
    ok = sol.ok
    full = np.zeros((ok.sum(), 18))
    index = robot.legs.index(leg)
    full[:, 3 * index:3 * index + 3] = sol.angles_rad[ok]
    # Other legs at their zero pose (inside every limit) so the quantiser sees 18 joints.
    out: dict[str, Array] = {}
    for mode in ROUNDING:
        q = quantise(full, robot, mode)
        ang = q.angles_rad[:, 3 * index:3 * index + 3]
        err = np.full(targets.shape[0], np.nan)
        err[ok] = np.linalg.norm(fk_leg(ang, leg.links_mm) - targets[ok], axis=1)
        out[mode] = err.reshape(gx.shape)
    return x, y, out


def study_data(robot: Robot, leg_name: str = "LF", threshold_mm: float = 0.1) -> dict[str, object]:
    """Every figure of the study as plain data."""
    leg = robot.leg(leg_name)
    res = points(leg, threshold_mm=threshold_mm)
    x, y, errors = workspace_errors(robot, leg_name)
    return {
        "robot": robot.name, "leg": leg_name, "coxa_mm": leg.coxa_mm,
        "zero_offsets_deg": [round(math.degrees(j.zero_rad), 9) for j in leg.joints],
        "rule": f"a coordinate mismatches when the PC's and MCU's feet differ in it by more "
                f"than {threshold_mm:g} mm; I match, II z only, III y only, IV both",
        "equations": equations(leg),
        "points": [{"y_mm": r.y_mm, "z_mm": r.z_mm,
                    "steps_exact": [round(float(v), 6) for v in r.steps_exact],
                    "steps_pc": [int(v) for v in r.steps_pc],
                    "steps_mcu": [int(v) for v in r.steps_mcu],
                    "foot_pc_mm": [round(float(v), 6) for v in r.foot_pc_mm],
                    "foot_mcu_mm": [round(float(v), 6) for v in r.foot_mcu_mm],
                    "dy_mm": round(r.dy_mm, 6), "dz_mm": round(r.dz_mm, 6), "class": r.cls}
                   for r in res],
        "sweep_y_50_to_113_step_0.1mm": sweep(leg, threshold_mm=threshold_mm),
        "workspace_height_mm": robot.standing_height_mm,
        "workspace_foot_error_mm": {m: {"worst": round(float(np.nanmax(e)), 6),
                                        "mean": round(float(np.nanmean(e)), 6)}
                                    for m, e in errors.items()},
        "workspace_grid_mm": {"x": [float(x[0]), float(x[-1])], "y": [float(y[0]), float(y[-1])],
                              "spacing": float(x[1] - x[0])},
    }


def study_report(robot: Robot, leg_name: str = "LF", threshold_mm: float = 0.1) -> str:
    """The study as text."""
    leg = robot.leg(leg_name)
    step = leg.joints[0].servo.rad_per_step
    eq11 = ", ".join(f"{y * math.tan(step):.3f} (y={y:g})" for y in PAPER_Y_MM)
    zero = [round(math.degrees(j.zero_rad), 9) for j in leg.joints]
    lines = [
        f"The paper's rounding study on {robot.name}, leg {leg_name} (coxa {leg.coxa_mm} mm, "
        f"joint zero offsets {zero} deg)",
        f"one step = {math.degrees(step):.5f} deg: eq. (9) dy = l5 tan = "
        f"{leg.tibia_mm * math.tan(step):.3f} mm, eq. (10) dz = l4 tan = "
        f"{leg.femur_mm * math.tan(step):.3f} mm, eq. (11) dx = y tan = {eq11} mm",
        f"rule: a coordinate mismatches when the PC's and MCU's feet differ in it by more than "
        f"{threshold_mm:g} mm; I match, II z only, III y only, IV both",
        f"{'y':>5s} {'exact steps':>26s} {'PC (rounded)':>14s} {'MCU (integer)':>14s} "
        f"{'dy mm':>7s} {'dz mm':>7s} class",
    ]
    for r in points(leg, threshold_mm=threshold_mm):
        exact = "[" + ", ".join(f"{v:.3f}" for v in r.steps_exact) + "]"
        pc, mcu = str(r.steps_pc.tolist()), str(r.steps_mcu.tolist())
        lines.append(f"{r.y_mm:5.0f} {exact:>26s} {pc:>14s} "
                     f"{mcu:>14s} {r.dy_mm:7.3f} {r.dz_mm:7.3f} {r.cls}")
    lines.append(f"sweep y = 50..113 mm every 0.1 mm: {sweep(leg, threshold_mm=threshold_mm)}")
    _, _, errors = workspace_errors(robot, leg_name)
    lines.append(f"workspace at height {robot.standing_height_mm:g} mm, foot error worst / "
                 "mean: " + ", ".join(f"{m} {np.nanmax(e):.3f} / {np.nanmean(e):.3f} mm"
                                      for m, e in errors.items()))
    return "\n".join(lines)


def study_files(robot: Robot, leg_name: str = "LF", threshold_mm: float = 0.1) -> dict[str, bytes]:
    """``paper_study.json`` and ``workspace.png``."""
    from firmware_export.studies.study_plots import workspace_png

    data = study_data(robot, leg_name, threshold_mm)
    x, y, errors = workspace_errors(robot, leg_name)
    title = (f"{robot.name} leg {leg_name}: foot error after quantisation at height "
             f"{robot.standing_height_mm:g} mm")
    return {"paper_study.json": json_file(data),
            "workspace.png": workspace_png(title, x, y, errors)}
