"""IK of the standing pose and the paper's four test points on the bundled robot.

Run: ``python examples/paper_points.py``. Prints, for leg LF, the joint angles from the
paper's geometric method and from the CasADi per-step IK, their FK residuals and the
servo steps (nearest and truncated, as the paper's PC and MCU did).
"""

from pathlib import Path

import numpy as np

from planner.ik import casadi_ik, geometric_ik
from planner.model.robot import load_robot
from planner.model.servo import angles_to_pulses, pulses_to_steps

ROBOT = Path(__file__).resolve().parent / "robots" / "paper-hexapod.yaml"


def main() -> None:
    robot = load_robot(ROBOT)
    leg = robot.leg("LF")
    names = ["standing"] + [f"paper y={y:g}" for y in (50, 70, 89, 113)]
    targets = np.vstack([robot.standing_foot_leg_mm()]
                        + [[leg.coxa_mm + y, 0.0, -75.0] for y in (50, 70, 89, 113)])
    geo = geometric_ik.solve(targets, leg, chain=False)
    cas = casadi_ik.solve_independent(targets, leg)
    steps = pulses_to_steps(angles_to_pulses(cas.angles_rad, leg.joints), leg.joints)
    print(f"robot {robot.name}, leg LF (leg frame, mm; angles deg)")
    print(f"{'point':14s} {'x':>7s} {'y':>6s} {'z':>7s} | {'coxa':>8s} {'femur':>8s} "
          f"{'tibia':>8s} | {'|geo-casadi|':>12s} {'residual':>9s} | steps (exact)")
    for i, name in enumerate(names):
        q = np.degrees(cas.angles_rad[i])
        diff = np.max(np.abs(geo.angles_rad[i] - cas.angles_rad[i]))
        s = " ".join(f"{v:7.3f}" for v in steps[i])
        print(f"{name:14s} {targets[i, 0]:7.2f} {targets[i, 1]:6.2f} {targets[i, 2]:7.2f} | "
              f"{q[0]:8.3f} {q[1]:8.3f} {q[2]:8.3f} | {diff:12.1e} {cas.residual_mm[i]:9.1e}"
              f" | {s}")


if __name__ == "__main__":
    main()
