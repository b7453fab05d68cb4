"""MuJoCo model (MJCF text) of a robot file, following the documented joint conventions.

Metres and kilograms, as MuJoCo expects; angles in radians. Each leg is a chain of three
hinge joints at its mount: coxa about z, femur and tibia about the leg's -y axis (so a
positive femur angle lifts the femur and a positive tibia angle swings the foot outward);
the tibia hangs along -z of its body at zero, perpendicular to the femur. Feet are
spheres with friction; each joint has a position actuator whose force is limited to the
servo's stall torque.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from planner.robot import Robot

MM = 1e-3


@dataclass(frozen=True)
class SimSettings:
    """Physics settings (the stable set measured for such a model).

    Attributes:
        timestep_s: integration step [s].
        armature: joint armature [kg m²] (light links with stiff servos need it).
        kp: position actuator gain [N m/rad].
        foot_radius_mm: foot sphere radius [mm].
        friction: sliding friction coefficient of feet and floor.
    """

    timestep_s: float = 0.002
    armature: float = 0.002
    kp: float = 20.0
    foot_radius_mm: float = 8.0
    friction: float = 1.0


def _f(value: float) -> str:
    return f"{value:.9g}"


def mjcf(robot: Robot, settings: SimSettings | None = None, start_height_mm: float = 0.0
         ) -> str:
    """The MJCF text of ``robot`` with its body ``start_height_mm`` above the floor."""
    s = settings or SimSettings()
    xs = [abs(float(leg.mount_mm[0])) for leg in robot.legs]
    ys = [abs(float(leg.mount_mm[1])) for leg in robot.legs]
    half = (max(xs) * MM, max(min(ys) * MM, 0.02), 0.02)
    body_mass = robot.body_mass_kg
    leg_mass = robot.leg_mass_kg
    out = [
        f'<mujoco model="{robot.name}">',
        '  <compiler angle="radian" autolimits="true"/>',
        f'  <option timestep="{_f(s.timestep_s)}" integrator="implicitfast" cone="elliptic" '
        'impratio="10"/>',
        "  <default>",
        f'    <joint armature="{_f(s.armature)}" damping="0.01"/>',
        f'    <geom friction="{_f(s.friction)} 0.005 0.0001" condim="3"/>',
        "  </default>",
        '  <visual><headlight ambient="0.4 0.4 0.4" diffuse="0.6 0.6 0.6"/></visual>',
        "  <worldbody>",
        '    <light pos="0 0 3" dir="0 0 -1" directional="true"/>',
        '    <geom name="floor" type="plane" size="5 5 0.1" rgba="0.75 0.78 0.8 1"/>',
        f'    <body name="body" pos="0 0 {_f(start_height_mm * MM)}">',
        '      <freejoint name="root"/>',
        f'      <geom name="body" type="box" size="{_f(half[0])} {_f(half[1])} {_f(half[2])}" '
        f'mass="{_f(body_mass)}" rgba="0.2 0.35 0.6 1"/>',
    ]
    for leg in robot.legs:
        x, y, z = (float(v) * MM for v in leg.mount_mm)
        yaw = leg.mount_yaw_rad
        quat = f"{_f(math.cos(yaw / 2))} 0 0 {_f(math.sin(yaw / 2))}"
        l1, l2, l3 = (v * MM for v in leg.links_mm)
        j = leg.joints
        n = leg.name
        r = 0.006
        out += [
            f'      <body name="{n}_coxa" pos="{_f(x)} {_f(y)} {_f(z)}" quat="{quat}">',
            f'        <joint name="{n}_coxa" axis="0 0 1" '
            f'range="{_f(j[0].lower_rad)} {_f(j[0].upper_rad)}"/>',
            f'        <geom type="capsule" fromto="0 0 0 {_f(max(l1, 1e-4))} 0 0" size="{r}" '
            f'mass="{_f(0.2 * leg_mass)}" contype="0" conaffinity="0"/>',
            f'        <body name="{n}_femur" pos="{_f(l1)} 0 0">',
            f'          <joint name="{n}_femur" axis="0 -1 0" '
            f'range="{_f(j[1].lower_rad)} {_f(j[1].upper_rad)}"/>',
            f'          <geom type="capsule" fromto="0 0 0 {_f(l2)} 0 0" size="{r}" '
            f'mass="{_f(0.4 * leg_mass)}" contype="0" conaffinity="0"/>',
            f'          <body name="{n}_tibia" pos="{_f(l2)} 0 0">',
            f'            <joint name="{n}_tibia" axis="0 -1 0" '
            f'range="{_f(j[2].lower_rad)} {_f(j[2].upper_rad)}"/>',
            f'            <geom type="capsule" fromto="0 0 0 0 0 {_f(-l3)}" size="{r}" '
            f'mass="{_f(0.4 * leg_mass)}" contype="0" conaffinity="0"/>',
            f'            <geom name="{n}_foot" type="sphere" pos="0 0 {_f(-l3)}" '
            f'size="{_f(s.foot_radius_mm * MM)}" mass="0.005" rgba="0.8 0.3 0.2 1"/>',
            f'            <site name="{n}_foot" pos="0 0 {_f(-l3)}" size="0.002"/>',
            "          </body>",
            "        </body>",
            "      </body>",
        ]
    out += ["    </body>", "  </worldbody>", "  <actuator>"]
    for joint in robot.joints:
        tau = joint.servo.stall_torque_nm
        out.append(
            f'    <position name="{joint.label}" joint="{joint.label}" kp="{_f(s.kp)}" '
            f'dampratio="1" ctrlrange="{_f(joint.lower_rad)} {_f(joint.upper_rad)}" '
            f'forcerange="{_f(-tau)} {_f(tau)}"/>')
    out += ["  </actuator>", "</mujoco>"]
    return "\n".join(out) + "\n"
