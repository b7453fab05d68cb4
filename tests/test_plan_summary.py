"""The plan's travel and stance counts, against the frames themselves through FK.

The FK here is the README's formula written out again, so the figures are checked from
the written joint angles alone, not from the gait module's body pose or contact schedule.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from conftest import EXAMPLES

from firmware_export.cli.main import main
from planner.model.robot import load_robot


def _readme_fk_body(q: np.ndarray, leg) -> np.ndarray:
    """(n, 3) body-frame feet from (n, 3) leg angles, as the README states it."""
    l1, l2, l3 = leg.coxa_mm, leg.femur_mm, leg.tibia_mm
    r = l1 + l2 * np.cos(q[:, 1]) + l3 * np.sin(q[:, 1] + q[:, 2])
    z = l2 * np.sin(q[:, 1]) - l3 * np.cos(q[:, 1] + q[:, 2])
    psi = leg.mount_yaw_rad
    xl, yl = r * np.cos(q[:, 0]), r * np.sin(q[:, 0])
    return np.column_stack([leg.mount_mm[0] + math.cos(psi) * xl - math.sin(psi) * yl,
                            leg.mount_mm[1] + math.sin(psi) * xl + math.cos(psi) * yl,
                            leg.mount_mm[2] + z])


def _planned(tmp_path, name):
    out = tmp_path / name
    assert main(["plan", str(EXAMPLES / "gaits" / f"{name}.yaml"), "-o", str(out)]) == 0
    data = np.loadtxt(out / "trajectory.csv", delimiter=",", skiprows=1)
    summary = json.loads((out / "summary.json").read_text())
    robot = load_robot(EXAMPLES / "robots" / "paper-hexapod.yaml")
    feet = np.stack([_readme_fk_body(np.radians(data[:, 1 + 3 * i:4 + 3 * i]), leg)
                     for i, leg in enumerate(robot.legs)], axis=1)  # (n, 6, 3)
    return summary, feet


@pytest.mark.parametrize("name, axis", [("tripod", 0), ("crab", 1)])
def test_planned_travel_equals_what_the_stance_feet_push(tmp_path, name, axis):
    summary, feet = _planned(tmp_path, name)
    ground = feet[:, :, 2].min()
    # On the ground by FK: within 0.1 mm (a smooth swing leaves and lands flat).
    down = np.abs(feet[:, :, 2] - ground) < 0.1
    both = down[1:] & down[:-1]
    step = feet[1:, :, axis] - feet[:-1, :, axis]  # body-frame foot motion per frame
    pushed = np.where(both, step, 0.0).sum(axis=1) / np.maximum(both.sum(axis=1), 1)
    travel = -pushed.sum()  # a straight walk: the body moves opposite to its stance feet
    key = ("x_mm", "y_mm")[axis]
    assert summary["planned_travel"][key] == pytest.approx(travel, abs=0.5)
    assert abs(summary["planned_travel"][("y_mm", "x_mm")[axis]]) < 1e-6
    assert travel > 100


def test_stances_per_leg_match_the_feet_on_the_ground(tmp_path):
    from planner.plan import plan_walk
    from planner.walk import load_walk

    _, feet = _planned(tmp_path, "tripod")
    ground = feet[:, :, 2].min()
    down = np.abs(feet[:, :, 2] - ground) < 0.1
    by_fk = down[0].astype(int) + np.sum(down[1:] & ~down[:-1], axis=0)
    plan = plan_walk(load_walk(EXAMPLES / "gaits" / "tripod.yaml"))
    np.testing.assert_array_equal(plan.stances_per_leg(), by_fk)
    # Six stances a leg: standing, then one after each of its five swings (4 cycles +
    # the transitions' swings).
    assert by_fk.min() >= 5
