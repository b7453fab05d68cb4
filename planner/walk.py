"""Load a gait spec with its robot and sample the walk's foot trajectories."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import numpy.typing as npt

from gaits.spec import GaitSpec, load_gait_spec
from gaits.trajectory import FootTrajectory, GaitGeometry, foot_trajectory
from planner.model.kinematics import leg_to_body, rotation_rpy
from planner.model.robot import Robot, build_robot, load_robot


@dataclass(frozen=True)
class Walk:
    """A gait spec, its robot and the sampled foot trajectories."""

    spec: GaitSpec
    robot: Robot
    feet: FootTrajectory


def default_stance_xy(robot: Robot) -> npt.NDArray[np.float64]:
    """(6, 2) neutral feet [mm]: each leg's standing foot, legs in robot-file order."""
    return np.array([leg_to_body(robot.standing_foot_leg_mm(), leg)[:2] for leg in robot.legs])


def geometry(spec: GaitSpec, robot: Robot) -> GaitGeometry:
    """Resolve a spec against its robot into the foot-trajectory inputs."""
    if spec.stance_xy_mm is None:
        stance = default_stance_xy(robot)
    else:
        stance = np.array([spec.stance_xy_mm[name] for name in robot.leg_names])
    height = spec.height_mm if spec.height_mm is not None else robot.standing_height_mm
    arrays = [stance, np.asarray(spec.twist_per_cycle, dtype=float).copy(),
              rotation_rpy(spec.pose_rpy_rad), np.array(spec.pose_offset_mm, dtype=float),
              np.array(robot.center_of_mass_mm, dtype=float)]
    for a in arrays:
        a.setflags(write=False)
    return GaitGeometry(
        legs=robot.leg_names, pattern=spec.pattern, twist_per_cycle=arrays[1],
        stance_xy_mm=arrays[0], height_mm=height, step_height_mm=spec.step_height_mm,
        profile=spec.swing_profile, pose_rotation=arrays[2], pose_offset_mm=arrays[3],
        com_body_mm=arrays[4], cycles=spec.cycles,
        start_from_standing=spec.start_from_standing, end_standing=spec.end_standing)


def spec_robot(spec: GaitSpec) -> Robot:
    """The robot a spec names: its robot file, or its inline robot section."""
    if spec.robot_path is not None:
        return load_robot(spec.robot_path)
    if spec.robot_doc is not None:
        return build_robot(spec.robot_doc)
    raise ValueError("spec without robot")  # pragma: no cover - the spec always has one


def load_walk(spec_path: str | Path, samples_per_cycle: int | None = None) -> Walk:
    """Read a gait spec and its robot, and sample the foot trajectories."""
    spec = load_gait_spec(spec_path)
    robot = spec_robot(spec)
    feet = foot_trajectory(geometry(spec, robot), samples_per_cycle or spec.samples_per_cycle,
                           spec.require_static_stability, str(spec.source or spec.name))
    return Walk(spec, robot, feet)
