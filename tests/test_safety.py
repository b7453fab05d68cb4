"""Safety checks: capsule clearance and quasi-static torques, against hand derivations."""

from __future__ import annotations

import json
import math
import re

import numpy as np
import pytest
from conftest import (
    EXAMPLES,
    PAPER_ROBOT,
    brute_segment_distance,
    paper_robot_data,
    readme_points,
    robot_from_data,
)

from firmware_export.cli.main import main
from planner.checks.safety import segment_distance
from planner.checks.torques import joint_torques
from planner.ik.joint_path import standing_angles
from planner.model.robot import load_robot

ROBOT = load_robot(PAPER_ROBOT)
GAITS = ["tripod", "ripple", "wave", "crab", "turn-on-the-spot", "tetrapod-arc"]


def test_segment_distance_hand_cases():
    p = np.array
    # parallel, 30 mm apart, overlapping: 30
    assert segment_distance(p([0, 0, 0.]), p([0, 0, 100.]), p([30, 0, 10.]),
                            p([30, 0, 50.])) == pytest.approx(30)
    # skew lines crossing at right angles, 7 mm apart at their middles: 7
    assert segment_distance(p([-50, 0, 0.]), p([50, 0, 0.]), p([0, -50, 7.]),
                            p([0, 50, 7.])) == pytest.approx(7)
    # collinear, end to end with a 12 mm gap: 12
    assert segment_distance(p([0, 0, 0.]), p([10, 0, 0.]), p([22, 0, 0.]),
                            p([40, 0, 0.])) == pytest.approx(12)
    # closest at an end point: (3, 4) -> 5
    assert segment_distance(p([0, 0, 0.]), p([0, 0, 1e-9]), p([3, 4, 0.]),
                            p([3, 40, 0.])) == pytest.approx(5)




@pytest.mark.slow
def test_crossing_stance_is_rejected_and_its_distance_is_the_capsules(tmp_path):
    """Front legs reaching back into the middle legs: LF's foot left of its mount and LM's
    foot forward of its own, 22 mm apart."""
    spec = tmp_path / "crossing.yaml"
    stance = ("stance:\n  LF: {x_mm: 70.0, y_mm: 160.0}\n  LM: {x_mm: 81.3, y_mm: 141.3}\n"
              "  LR: {x_mm: -151.3, y_mm: 126.3}\n  RF: {x_mm: 70.0, y_mm: -160.0}\n"
              "  RM: {x_mm: 81.3, y_mm: -141.3}\n  RR: {x_mm: -151.3, y_mm: -126.3}\n")
    spec.write_text((EXAMPLES / "gaits" / "tripod.yaml").read_text()
                    .replace("../robots/", str(EXAMPLES / "robots") + "/")
                    .replace("stride: {x_mm: 60.0}", "stride: {x_mm: 10.0}")
                    .replace("count: 4", "count: 1") + stance)
    out = tmp_path / "out"
    assert main(["plan", str(spec), "-o", str(out)]) == 2
    assert not out.exists()
    # Leniently planned, the clearance is listed; check it against brute force.
    assert main(["plan", str(spec), "-o", str(out), "--nearest-reachable"]) == 0
    summary = json.loads((out / "summary.json").read_text())
    assert any(d.startswith("clearance: LF") for d in summary["safety_deviations"])
    reported = summary["min_clearance_mm"]["LF-LM"]
    assert reported < 5.0
    line = next(d for d in summary["safety_deviations"] if d.startswith("clearance: LF"))
    frame = float(re.search(r"at frame ([0-9.]+)", line).group(1))
    q = np.radians(np.loadtxt(out / "trajectory.csv", delimiter=",", skiprows=1)[:, 1:])
    k, u = int(frame), frame - int(frame)
    row = q[k] if u == 0 else q[k] + (q[k + 1] - q[k]) * u
    lf, lm = ROBOT.leg("LF"), ROBOT.leg("LM")
    pts = [readme_points(row[0:3], lf), readme_points(row[3:6], lm)]
    best = min(brute_segment_distance(pts[0][a], pts[0][a + 1], pts[1][b], pts[1][b + 1], 2000)
               for a in range(3) for b in range(3))
    assert reported == pytest.approx(best - 2 * 6.0, abs=0.05)  # capsules of radius 6 mm




def test_standing_torques_match_the_hand_derivation():
    """Six feet, symmetric about the centre of mass: each carries a sixth of the weight,
    straight up. Femur: -F x 85 mm (reach 115 - coxa 30) plus its links' weight; tibia:
    -F x the knee-to-foot horizontal offset plus the tibia's weight; coxa: 0."""
    q = standing_angles(ROBOT).reshape(1, 18)
    tau = joint_torques(q, np.ones((1, 6), dtype=bool), ROBOT, np.array([0.0, 0.0, 1.0]))[0]
    g, m_leg = 9.81, ROBOT.leg_mass_kg
    force = (ROBOT.body_mass_kg + 6 * m_leg) * g / 6
    for i, leg in enumerate(ROBOT.legs):
        _, q1, q2 = q[0, 3 * i:3 * i + 3]
        l1, l2, l3 = (v / 1000 for v in leg.links_mm)
        s12 = math.sin(q1 + q2)
        femur = (-force * (0.115 - l1) + 0.4 * m_leg * g * 0.5 * l2 * math.cos(q1)
                 + 0.4 * m_leg * g * (l2 * math.cos(q1) + 0.5 * l3 * s12))
        tibia = -force * l3 * s12 + 0.4 * m_leg * g * 0.5 * l3 * s12
        assert tau[3 * i] == pytest.approx(0.0, abs=1e-9)
        assert tau[3 * i + 1] == pytest.approx(femur, abs=1e-6)
        assert tau[3 * i + 2] == pytest.approx(tibia, abs=1e-6)


def test_heavier_body_fails_the_torque_check_naming_the_joint(tmp_path, capsys):
    data = paper_robot_data()
    data["body_mass_kg"] = 3.0
    robot = tmp_path / "heavy.yaml"
    import yaml

    robot.write_text(yaml.safe_dump(data, sort_keys=False))
    robot_from_data(data)  # valid
    spec = tmp_path / "heavy-tripod.yaml"
    spec.write_text((EXAMPLES / "gaits" / "tripod.yaml").read_text()
                    .replace("../robots/paper-hexapod.yaml", str(robot)))
    assert main(["plan", str(spec), "-o", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert "torque: " in err and "_femur needs" in err and "safety.torque_safety_factor" in err


@pytest.mark.parametrize("name", GAITS)
def test_bundled_examples_pass_with_their_clearances_listed(tmp_path, name):
    out = tmp_path / name
    assert main(["plan", str(EXAMPLES / "gaits" / f"{name}.yaml"), "-o", str(out)]) == 0
    s = json.loads((out / "summary.json").read_text())
    clearance = s["min_clearance_mm"]
    pairs = {"LF-LM", "LM-LR", "RF-RM", "RM-RR", "LF-RF", "LR-RR"}
    assert pairs <= set(clearance)
    assert {f"{leg}-body" for leg in ROBOT.leg_names} <= set(clearance)
    assert {f"{leg}-ground" for leg in ROBOT.leg_names} <= set(clearance)
    assert min(v for v in clearance.values() if v is not None) >= 5.0
    assert max(p["fraction_of_allowed"] for p in s["peak_torque"].values()) <= 1.0
    assert not s["safety_deviations"]


def _tripod_with_safety(tmp_path, **safety):
    import yaml

    data = paper_robot_data()
    data.setdefault("safety", {}).update(safety)
    tmp_path.mkdir(parents=True, exist_ok=True)
    robot = tmp_path / "robot.yaml"
    robot.write_text(yaml.safe_dump(data, sort_keys=False))
    spec = tmp_path / "tripod.yaml"
    spec.write_text((EXAMPLES / "gaits" / "tripod.yaml").read_text()
                    .replace("../robots/paper-hexapod.yaml", str(robot)))
    return spec


def test_the_torque_limit_holds_from_both_sides(tmp_path, capsys):
    """The tripod's largest quasi-static torque over the stall torque is the factor at which
    the check turns: 0.5 % above it plans, 0.5 % below it is refused."""
    out = tmp_path / "base"
    assert main(["plan", str(EXAMPLES / "gaits" / "tripod.yaml"), "-o", str(out)]) == 0
    peaks = json.loads((out / "summary.json").read_text())["peak_torque"]
    need = max(p["torque_nm"] for p in peaks.values()) / 0.94          # share of stall
    inside = _tripod_with_safety(tmp_path / "a", torque_safety_factor=round(need * 1.005, 4))
    assert main(["plan", str(inside), "-o", str(tmp_path / "a" / "out")]) == 0
    outside = _tripod_with_safety(tmp_path / "b", torque_safety_factor=round(need * 0.995, 4))
    capsys.readouterr()
    assert main(["plan", str(outside), "-o", str(tmp_path / "b" / "out")]) == 2
    assert "torque: " in capsys.readouterr().err


def test_the_clearance_minimum_holds_from_both_sides(tmp_path, capsys):
    """The tripod's smallest clearance is where the check turns: 0.2 mm under it plans,
    0.2 mm over it is refused naming the pair."""
    out = tmp_path / "base"
    assert main(["plan", str(EXAMPLES / "gaits" / "tripod.yaml"), "-o", str(out)]) == 0
    clearance = json.loads((out / "summary.json").read_text())["min_clearance_mm"]
    pair, least = min(((k, v) for k, v in clearance.items() if v is not None),
                      key=lambda kv: kv[1])
    inside = _tripod_with_safety(tmp_path / "a", min_clearance_mm=round(least - 0.2, 3))
    assert main(["plan", str(inside), "-o", str(tmp_path / "a" / "out")]) == 0
    outside = _tripod_with_safety(tmp_path / "b", min_clearance_mm=round(least + 0.2, 3))
    capsys.readouterr()
    assert main(["plan", str(outside), "-o", str(tmp_path / "b" / "out")]) == 2
    err = capsys.readouterr().err
    assert "clearance: " in err, err
