"""The body's velocity from what an SSC-32 received: the test's own FK, not the planner's.

Each command's pulses become joint angles by the robot file's calibration (centre, degrees
a microsecond, direction, trim, zero) and feet by the conventions' kinematics
(docs/conventions.md), written here from the docs; the stance feet (in both frames within
1 mm of that frame's lowest) move backwards under the body, and a least-squares fit of
their motion is the body's.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

__all__ = ["body_velocity", "pulses_to_angles"]


def _legs(robot_file: Path) -> tuple[dict, list]:
    import yaml

    data = yaml.safe_load(robot_file.read_text())
    legs = []
    for leg in data["legs"].values():
        joints = [leg["joints"][j] for j in ("coxa", "femur", "tibia")]
        legs.append((leg["mount"], leg["links_mm"], joints))
    return data["servo"], legs


def pulses_to_angles(commands: list, robot_file: Path) -> np.ndarray:
    """(n, 18) joint angles [rad] in robot-file order from the SSC-32's commands
    ((time, {channel: us}) each), by the robot file's calibration."""
    servo, legs = _legs(robot_file)
    pulses = np.array([[c[1][j["channel"]] for _, _, js in legs for j in js]
                       for c in commands], dtype=float)
    q = np.zeros_like(pulses)
    for i, (_m, _links, joints) in enumerate(legs):
        for k, j in enumerate(joints):
            p = pulses[:, 3 * i + k]
            q[:, 3 * i + k] = np.radians(j.get("zero_deg", 0.0) + j["direction"] * (
                p - servo["center_us"] - j.get("trim_us", 0.0)) * servo["deg_per_us"])
    return q


def body_velocity(commands: list, robot_file: Path) -> np.ndarray:
    """(frames - 1, 3) the body's velocity [mm/s, mm/s, deg/s] between frames (NaN where
    fewer than three feet are down), from the SSC-32's pulses alone (see the module)."""
    _servo, legs = _legs(robot_file)
    angles = pulses_to_angles(commands, robot_file)
    feet = np.zeros((len(commands), 6, 3))
    for i, (m, links, _joints) in enumerate(legs):
        q0, q1, q2 = (angles[:, 3 * i + k] for k in range(3))
        r = links["coxa"] + links["femur"] * np.cos(q1) + links["tibia"] * np.sin(q1 + q2)
        z = links["femur"] * np.sin(q1) - links["tibia"] * np.cos(q1 + q2)
        yaw = np.radians(m["yaw_deg"])
        x_leg, y_leg = r * np.cos(q0), r * np.sin(q0)
        feet[:, i, 0] = m["x_mm"] + np.cos(yaw) * x_leg - np.sin(yaw) * y_leg
        feet[:, i, 1] = m["y_mm"] + np.sin(yaw) * x_leg + np.cos(yaw) * y_leg
        feet[:, i, 2] = m["z_mm"] + z
    out = np.zeros((len(commands) - 1, 3))
    for k in range(len(commands) - 1):
        a, b = feet[k], feet[k + 1]
        # each frame's own lowest: the body may rise or sink between frames
        down = (a[:, 2] < a[:, 2].min() + 1.0) & (b[:, 2] < b[:, 2].min() + 1.0)
        if down.sum() < 3:
            out[k] = np.nan
            continue
        d = (b - a)[down] / 0.02
        p = a[down]
        w = -np.mean((p[:, 0] * d[:, 1] - p[:, 1] * d[:, 0]) / (p[:, 0] ** 2 + p[:, 1] ** 2))
        # a foot's velocity under the body: -(v + w x p)
        vx = -np.mean(d[:, 0] - w * p[:, 1])
        vy = -np.mean(d[:, 1] + w * p[:, 0])
        out[k] = (vx, vy, np.degrees(w))
    return out
