"""MuJoCo, wrapped: importing it safely, and the model of a robot file built with MjSpec.

The only module that imports ``mujoco`` (the optional ``hexaplan[sim]`` extra). Metres and
kilograms, as MuJoCo expects; angles in radians. Each leg is a chain of three hinge joints
at its mount: coxa about z, femur and tibia about the leg's -y axis (so a positive femur
angle lifts the femur and a positive tibia angle swings the foot outward); the tibia hangs
along -z of its body at zero, perpendicular to the femur. Feet are spheres with friction;
each joint has a position actuator whose force is limited to the servo's stall torque.
"""

from __future__ import annotations

import math
import os
import sys
from dataclasses import dataclass
from typing import Any

from gaits.infra.errors import HexaplanError
from planner.model.robot import Robot

__all__ = ["SimSettings", "SimulationUnavailable", "load_mujoco", "gl_problem",
           "robot_spec", "robot_model"]

MM = 1e-3
#: Why MuJoCo's OpenGL back-end could not start, when it could not (physics still runs).
_GL_PROBLEM: list[str] = []


class SimulationUnavailable(HexaplanError):
    """MuJoCo is not installed or cannot start."""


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


def load_mujoco() -> Any:
    """Import MuJoCo; a back-end that cannot start leaves physics working, rendering off.

    MuJoCo loads its OpenGL back-end (``MUJOCO_GL``, offscreen EGL unless the user chose)
    while it is imported, and a back-end whose system libraries are missing fails inside
    that import (PyOpenGL raises ``AttributeError`` for a missing OSMesa, for instance).
    Physics needs no OpenGL, so MuJoCo is then imported again with rendering disabled
    and the reason is kept (:func:`gl_problem`). An unknown ``MUJOCO_GL`` value is the
    user's error and stays one.
    """
    if "mujoco" in sys.modules:
        return sys.modules["mujoco"]
    backend = os.environ.setdefault("MUJOCO_GL", "egl")
    os.environ.setdefault("PYOPENGL_PLATFORM", backend)
    try:
        import mujoco
    except ImportError as err:
        if err.name is not None and err.name.split(".")[0] != "mujoco":
            return _without_gl(backend, err)
        raise SimulationUnavailable(
            "the physics check needs MuJoCo: pip install 'hexaplan[sim]'") from err
    except RuntimeError as err:  # an unknown MUJOCO_GL value
        raise SimulationUnavailable(f"MuJoCo could not start: {err}") from err
    except Exception as err:  # noqa: BLE001 - any back-end failure while importing
        return _without_gl(backend, err)
    return mujoco


def _without_gl(backend: str, err: BaseException) -> Any:
    first = str(err).splitlines()[0] if str(err) else "failed"
    _GL_PROBLEM[:] = [f"MUJOCO_GL={backend} did not start ({type(err).__name__}: {first})"]
    for name in [m for m in sys.modules if m.split(".")[0] in ("mujoco", "OpenGL")]:
        del sys.modules[name]
    os.environ["MUJOCO_GL"] = "disable"
    try:
        import mujoco
    except Exception as again:  # noqa: BLE001
        raise SimulationUnavailable(
            f"MuJoCo could not start: {_GL_PROBLEM[0]}, and without OpenGL: "
            f"{type(again).__name__}: {again}") from again
    finally:
        os.environ["MUJOCO_GL"] = backend
    return mujoco


def gl_problem() -> str | None:
    """Why offscreen rendering is off (the OpenGL back-end failed), or None."""
    return _GL_PROBLEM[0] if _GL_PROBLEM else None


def robot_spec(robot: Robot, settings: SimSettings | None = None,
               start_height_mm: float = 0.0) -> Any:
    """The ``mujoco.MjSpec`` of ``robot`` with its body ``start_height_mm`` above the floor."""
    mj = load_mujoco()
    s = settings or SimSettings()
    spec = mj.MjSpec()
    spec.modelname = robot.name
    spec.compiler.degree = False
    spec.compiler.autolimits = True
    spec.option.timestep = s.timestep_s
    spec.option.integrator = mj.mjtIntegrator.mjINT_IMPLICITFAST
    spec.option.cone = mj.mjtCone.mjCONE_ELLIPTIC
    spec.option.impratio = 10.0
    spec.default.joint.armature = s.armature
    spec.default.joint.damping = [0.01, 0.0, 0.0]  # (linear, 2 more coefficients)
    spec.default.geom.friction = [s.friction, 0.005, 0.0001]
    spec.default.geom.condim = 3
    spec.visual.headlight.ambient = [0.4, 0.4, 0.4]
    spec.visual.headlight.diffuse = [0.6, 0.6, 0.6]
    world = spec.worldbody
    world.add_light(pos=[0, 0, 3], dir=[0, 0, -1], type=mj.mjtLightType.mjLIGHT_DIRECTIONAL)
    world.add_geom(name="floor", type=mj.mjtGeom.mjGEOM_PLANE, size=[5, 5, 0.1],
                   rgba=[0.75, 0.78, 0.8, 1])
    body = world.add_body(name="body", pos=[0, 0, start_height_mm * MM])
    body.add_freejoint(name="root")
    xs = [abs(float(leg.mount_mm[0])) for leg in robot.legs]
    ys = [abs(float(leg.mount_mm[1])) for leg in robot.legs]
    body.add_geom(name="body", type=mj.mjtGeom.mjGEOM_BOX,
                  size=[max(xs) * MM, max(min(ys) * MM, 0.02), 0.02],
                  mass=robot.body_mass_kg, rgba=[0.2, 0.35, 0.6, 1])
    for leg in robot.legs:
        _add_leg(mj, body, leg, robot.leg_mass_kg, s)
    for joint in robot.joints:
        act = spec.add_actuator(name=joint.label, target=joint.label,
                                trntype=mj.mjtTrn.mjTRN_JOINT,
                                ctrlrange=[joint.lower_rad, joint.upper_rad],
                                forcerange=[-joint.servo.stall_torque_nm,
                                            joint.servo.stall_torque_nm])
        act.set_to_position(kp=s.kp, dampratio=1.0)
    return spec


def _add_leg(mj: Any, body: Any, leg: Any, leg_mass: float, s: SimSettings) -> None:
    """Coxa, femur and tibia bodies with their hinges, capsules, foot sphere and site."""
    x, y, z = (float(v) * MM for v in leg.mount_mm)
    yaw = leg.mount_yaw_rad
    l1, l2, l3 = (v * MM for v in leg.links_mm)
    radius = 0.006
    capsule = {"type": mj.mjtGeom.mjGEOM_CAPSULE, "size": [radius, 0, 0], "contype": 0,
               "conaffinity": 0}
    parent = body.add_body(name=f"{leg.name}_coxa", pos=[x, y, z],
                           quat=[math.cos(yaw / 2), 0, 0, math.sin(yaw / 2)])
    links = (("coxa", [0, 0, 1], [0, 0, 0, max(l1, 1e-4), 0, 0], 0.2, [l1, 0, 0]),
             ("femur", [0, -1, 0], [0, 0, 0, l2, 0, 0], 0.4, [l2, 0, 0]),
             ("tibia", [0, -1, 0], [0, 0, 0, 0, 0, -l3], 0.4, None))
    for k, (name, axis, fromto, share, child_pos) in enumerate(links):
        joint = leg.joints[k]
        parent.add_joint(name=f"{leg.name}_{name}", axis=axis,
                         range=[joint.lower_rad, joint.upper_rad])
        parent.add_geom(fromto=fromto, mass=share * leg_mass, **capsule)
        if child_pos is not None:
            parent = parent.add_body(name=f"{leg.name}_{links[k + 1][0]}", pos=child_pos)
    parent.add_geom(name=f"{leg.name}_foot", type=mj.mjtGeom.mjGEOM_SPHERE,
                    pos=[0, 0, -l3], size=[s.foot_radius_mm * MM, 0, 0], mass=0.005,
                    rgba=[0.8, 0.3, 0.2, 1])
    parent.add_site(name=f"{leg.name}_foot", pos=[0, 0, -l3], size=[0.002, 0, 0])


def robot_model(robot: Robot, settings: SimSettings | None = None,
                start_height_mm: float = 0.0) -> Any:
    """The compiled ``mujoco.MjModel`` of ``robot`` (see :func:`robot_spec`)."""
    return robot_spec(robot, settings, start_height_mm).compile()
