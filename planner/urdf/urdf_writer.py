"""``hexaplan export-urdf``: a robot file as a URDF, for RViz, MuJoCo and ROS 2.

The body is ``base_link`` (a box: the safety section's ``body_half_mm``, else the one the
physics check builds from the mounts). Each leg is ``<leg>_coxa``, ``<leg>_femur`` and
``<leg>_tibia`` revolute joints with hexaplan's own angles (docs/conventions.md: the
coxa about z, the femur and tibia about the leg frame's -y, so a positive femur angle
lifts the femur and a positive tibia angle swings the foot out), then a fixed
``<leg>_foot`` joint at the foot. Links are capsules of the safety section's
``link_radius_mm`` (a cylinder each); the limits are the robot file's, with each servo's
speed and stall torque as velocity and effort. Masses: the body's, and each leg's split
evenly over its three links (their inertia as solid cylinders). Metres and radians, as a
URDF has them.
"""

from __future__ import annotations

import math
from xml.sax.saxutils import quoteattr

from gaits.infra.version import hexaplan_version
from planner.model.robot import Joint, Leg, Robot

__all__ = ["urdf_text", "body_half_mm"]


def _n(value: float) -> str:
    """A number as the URDF writes it (metres, radians): the shortest text of the same float."""
    text = repr(float(value))
    return "0" if text in ("0.0", "-0.0") else text


def body_half_mm(robot: Robot) -> tuple[float, float, float]:
    """The body box's half-extents [mm]: the safety section's, else the mounts' span."""
    if robot.safety.body_half_mm is not None:
        x, y, z = robot.safety.body_half_mm
        return (float(x), float(y), float(z))
    xs = [abs(float(leg.mount_mm[0])) for leg in robot.legs]
    ys = [abs(float(leg.mount_mm[1])) for leg in robot.legs]
    return (max(xs) + 10.0, max(ys), 15.0)


def _inertial(mass: float, length_m: float, radius_m: float, along: str,
              centre: tuple[float, float, float]) -> list[str]:
    """A solid cylinder's inertial, its axis along ``along`` (x or z)."""
    axial = mass * radius_m ** 2 / 2
    across = mass * (3 * radius_m ** 2 + length_m ** 2) / 12
    ixx, iyy, izz = (axial, across, across) if along == "x" else (across, across, axial)
    return ["    <inertial>",
            f'      <origin xyz="{" ".join(_n(v) for v in centre)}" rpy="0 0 0"/>',
            f'      <mass value="{_n(mass)}"/>',
            f'      <inertia ixx="{_n(ixx)}" ixy="0" ixz="0" iyy="{_n(iyy)}" iyz="0" '
            f'izz="{_n(izz)}"/>',
            "    </inertial>"]


def _link(name: str, length_m: float, radius_m: float, along: str, mass: float) -> list[str]:
    """A link: a cylinder from its frame's origin along +x, or along -z (``along``)."""
    centre = (length_m / 2, 0.0, 0.0) if along == "x" else (0.0, 0.0, -length_m / 2)
    rpy = f"0 {_n(math.pi / 2)} 0" if along == "x" else "0 0 0"
    shape = [f'      <origin xyz="{" ".join(_n(v) for v in centre)}" rpy="{rpy}"/>',
             f'      <geometry><cylinder radius="{_n(radius_m)}" length="{_n(length_m)}"/>'
             "</geometry>"]
    return [f"  <link name={quoteattr(name)}>",
            "    <visual>", *shape, '      <material name="leg"/>', "    </visual>",
            "    <collision>", *shape, "    </collision>",
            *_inertial(mass, length_m, radius_m, along, centre),
            "  </link>"]


def _joint(joint: Joint, parent: str, child: str, xyz_m: tuple[float, float, float],
           yaw_rad: float, axis: str) -> list[str]:
    servo = joint.servo
    return [f"  <joint name={quoteattr(joint.label)} type=\"revolute\">",
            f"    <parent link={quoteattr(parent)}/>",
            f"    <child link={quoteattr(child)}/>",
            f'    <origin xyz="{" ".join(_n(v) for v in xyz_m)}" rpy="0 0 {_n(yaw_rad)}"/>',
            f'    <axis xyz="{axis}"/>',
            f'    <limit lower="{_n(joint.lower_rad)}" upper="{_n(joint.upper_rad)}" '
            f'effort="{_n(servo.stall_torque_nm)}" velocity="{_n(servo.max_speed_rad_s)}"/>',
            "  </joint>"]


def _leg(robot: Robot, leg: Leg) -> list[str]:
    l1, l2, l3 = (v / 1000.0 for v in leg.links_mm)
    radius = robot.safety.link_radius_mm / 1000.0
    mass = robot.leg_mass_kg / 3
    coxa, femur, tibia = leg.joints
    names = [f"{leg.name}_{part}_link" for part in ("coxa", "femur", "tibia", "foot")]
    mount = (float(leg.mount_mm[0]) / 1000.0, float(leg.mount_mm[1]) / 1000.0,
             float(leg.mount_mm[2]) / 1000.0)
    out = [f"  <!-- leg {leg.name}: coxa {leg.coxa_mm:g} mm, femur {leg.femur_mm:g} mm, "
           f"tibia {leg.tibia_mm:g} mm -->"]
    out += _joint(coxa, "base_link", names[0], mount, leg.mount_yaw_rad, "0 0 1")
    out += _link(names[0], max(l1, 1e-3), radius, "x", mass)
    out += _joint(femur, names[0], names[1], (l1, 0.0, 0.0), 0.0, "0 -1 0")
    out += _link(names[1], l2, radius, "x", mass)
    out += _joint(tibia, names[1], names[2], (l2, 0.0, 0.0), 0.0, "0 -1 0")
    out += _link(names[2], l3, radius, "z", mass)
    out += [f"  <joint name={quoteattr(leg.name + '_foot')} type=\"fixed\">",
            f"    <parent link={quoteattr(names[2])}/>",
            f"    <child link={quoteattr(names[3])}/>",
            f'    <origin xyz="0 0 {_n(-l3)}" rpy="0 0 0"/>',
            "  </joint>",
            f"  <link name={quoteattr(names[3])}/>"]
    return out


def urdf_text(robot: Robot) -> str:
    """The URDF of ``robot`` (see the module's text), as UTF-8 XML text."""
    hx, hy, hz = (v / 1000.0 for v in body_half_mm(robot))
    com = " ".join(_n(float(v) / 1000.0) for v in robot.center_of_mass_mm)
    m = robot.body_mass_kg
    lines = ['<?xml version="1.0" encoding="utf-8"?>',
             f"<!-- {robot.name}: written by hexaplan {hexaplan_version()} export-urdf. "
             "Joint angles are hexaplan's (docs/conventions.md); metres and radians. -->",
             f"<robot name={quoteattr(robot.name)}>",
             '  <material name="body"><color rgba="0.3 0.3 0.35 1"/></material>',
             '  <material name="leg"><color rgba="0.85 0.55 0.1 1"/></material>',
             '  <link name="base_link">',
             "    <visual>", '      <origin xyz="0 0 0" rpy="0 0 0"/>',
             f'      <geometry><box size="{_n(2 * hx)} {_n(2 * hy)} {_n(2 * hz)}"/></geometry>',
             '      <material name="body"/>', "    </visual>",
             "    <collision>", '      <origin xyz="0 0 0" rpy="0 0 0"/>',
             f'      <geometry><box size="{_n(2 * hx)} {_n(2 * hy)} {_n(2 * hz)}"/></geometry>',
             "    </collision>",
             "    <inertial>", f'      <origin xyz="{com}" rpy="0 0 0"/>',
             f'      <mass value="{_n(m)}"/>',
             f'      <inertia ixx="{_n(m * (hy * hy + hz * hz) / 3)}" ixy="0" ixz="0" '
             f'iyy="{_n(m * (hx * hx + hz * hz) / 3)}" iyz="0" '
             f'izz="{_n(m * (hx * hx + hy * hy) / 3)}"/>',
             "    </inertial>", "  </link>"]
    for leg in robot.legs:
        lines += _leg(robot, leg)
    lines.append("</robot>")
    return "\n".join(lines) + "\n"
