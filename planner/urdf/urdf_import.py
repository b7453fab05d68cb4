"""``hexaplan import-urdf``: a robot file from a URDF, saying where each value came from.

The legs are found (:mod:`planner.urdf.leg_chains`) and fitted to hexaplan's leg
(:mod:`planner.urdf.leg_fit`); they are named by position (left: y > 0; front to rear by
x) or by the ``feet`` map. What a URDF does not hold comes from a named servo preset
(:data:`planner.model.presets.PRESETS`) and is said so, in the file and in the notes: the
pulse model, the acceleration limit, a velocity or effort limit a joint lacks, masses,
each servo's direction. A joint's URDF limits beyond its servo's reach are narrowed to
that reach, and listed. The file it writes validates and plans as it is; each joint keeps
its URDF name and angle map (``urdf:``), which the ROS 2 export uses.
"""

from __future__ import annotations

import json
import math
import re
from collections.abc import Mapping
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from gaits.infra.errors import SpecError, option
from gaits.infra.vocabulary import JOINT_NAMES, LEG_NAMES
from gaits.infra.yaml_source import parse_yaml
from planner.model.kinematics import fk_leg, rot_z
from planner.model.presets import PRESETS, Preset
from planner.model.robot import Robot, build_robot
from planner.model.robot_file import ServoModelSpec
from planner.urdf.leg_chains import LegChain, leg_chains, path_to
from planner.urdf.leg_fit import FittedLeg, fit_leg
from planner.urdf.urdf_source import UrdfModel, read_urdf

__all__ = ["ImportedRobot", "import_urdf"]

_SPEED_DEG_S = (1.0, 10000.0)
_TORQUE_NM = (0.001, 100.0)


@dataclass(frozen=True)
class ImportedRobot:
    """A robot file from a URDF: its text, the robot it makes and what was assumed.

    Attributes:
        text: the robot file (YAML, commented).
        robot: that file resolved.
        legs: leg name -> the fitted URDF leg.
        notes: one line each: a value the URDF lacked (and where it came from instead), a
            limit narrowed to the servo's reach.
    """

    text: str
    robot: Robot
    legs: dict[str, FittedLeg]
    notes: tuple[str, ...]


def _num(value: float) -> str:
    text = f"{value:.9f}".rstrip("0")
    text = text + "0" if text.endswith(".") else text
    return "0.0" if text in ("-0.0", "0.0") else text


def _q(text: str) -> str:
    """A YAML-safe (JSON) quoted string, also safe in a comment."""
    return json.dumps(text, ensure_ascii=True)


def _names(model: UrdfModel, fitted: dict[str, FittedLeg],
           feet: Mapping[str, str] | None) -> dict[str, FittedLeg]:
    """Leg name -> leg: by ``feet`` (leg -> foot link), or by the mounts' positions."""
    if feet is not None:
        return {leg: fitted[feet[leg]] for leg in LEG_NAMES}
    sides = {"L": [f for f in fitted.values() if f.mount_mm[1] > 1e-6],
             "R": [f for f in fitted.values() if f.mount_mm[1] < -1e-6]}
    xs = [[float(f.mount_mm[0]) for f in side] for side in sides.values()]
    if any(len(side) != 3 for side in sides.values()) or any(
            len({round(x, 6) for x in x_side}) != 3 for x_side in xs):
        where = ", ".join(f"{f.chain.foot} at ({_num(f.mount_mm[0])}, {_num(f.mount_mm[1])})"
                          for f in fitted.values())
        raise model.error(None, "", None, "three legs each side (y > 0 left), one ahead of "
                          f"another (with {option('forward')} the root link's axis that is "
                          f"the front), or the legs named with {option('feet')} "
                          "LF=link,LM=link,...",
                          problem=f"the legs cannot be named by position (hips: {where} mm)")
    out = {}
    for side, legs in sides.items():
        for pos, leg in zip("FMR", sorted(legs, key=lambda f: -float(f.mount_mm[0])),
                            strict=True):
            out[side + pos] = leg
    return {leg: out[leg] for leg in LEG_NAMES}


def _link_names(model: UrdfModel, chain: LegChain) -> set[str]:
    """The links a leg moves: every link at or below its coxa joint."""
    top = chain.moving[0].child
    out = set()
    for link in model.links:
        if any(j.child == top for j in path_to(model, link)) or link == top:
            out.add(link)
    return out


def _masses(model: UrdfModel, legs: dict[str, FittedLeg], preset: Preset,
            notes: list[str]) -> tuple[float, float, list[float]]:
    """(body kg, leg kg, centre of mass mm): the URDF's inertials, else the preset's."""
    moved = {n for f in legs.values() for n in _link_names(model, f.chain)}
    body = [n for n in model.links if n not in moved]
    body_kg = sum(model.masses_kg.get(n, 0.0) for n in body)
    leg_kg = [sum(model.masses_kg.get(n, 0.0) for n in _link_names(model, f.chain))
              for f in legs.values()]
    com = [0.0, 0.0, 0.0]
    if model.root in model.masses_kg:
        com = [float(v) * 1000.0 for v in model.coms_m[model.root]]
    mean_leg = sum(leg_kg) / len(leg_kg)
    out = []
    for key, kg, (lo, hi), fallback, what in (
            ("body_mass_kg", body_kg, (0.01, 200.0), preset.masses_kg[0], "body"),
            ("leg_mass_kg", mean_leg, (0.001, 50.0), preset.masses_kg[1], "leg")):
        if kg == 0.0:
            notes.append(f"{key}: the URDF gives no mass for the {what}'s links; the "
                         f"preset's {fallback} kg is used (weigh the {what})")
            kg = fallback
        elif not lo <= kg <= hi:
            raise model.error(None, f"link masses ({what})", round(kg, 6),
                              f"a {what} of {lo:g} to {hi:g} kg (a hexapod's)")
        out.append(kg)
    return out[0], out[1], com


def _servo_reach_deg(preset: Preset) -> tuple[float, float]:
    spec = ServoModelSpec.model_validate({k: float(v) if k != "model" else v
                                          for k, v in preset.servo})
    step_us, steps = spec.grid()
    top = spec.pulse_min_us + (steps - 1) * step_us
    return ((spec.pulse_min_us - spec.center_us) * spec.deg_per_us,
            (top - spec.center_us) * spec.deg_per_us)


def _joint_lines(model: UrdfModel, leg: str, fitted: FittedLeg, k: int, preset: Preset,
                 reach_deg: tuple[float, float], notes: list[str]) -> list[str]:
    j = fitted.chain.moving[k]
    name = JOINT_NAMES[k]
    lo, hi = (math.degrees(v) for v in fitted.limits_rad[k])
    keep_lo, keep_hi = max(lo, reach_deg[0]), min(hi, reach_deg[1])
    if keep_lo >= keep_hi:
        raise model.error(j.line, f"joint {j.name}.limit", [round(lo, 3), round(hi, 3)],
                          f"limits the servo reaches ({reach_deg[0]:.4g} to {reach_deg[1]:.4g} "
                          f"deg of preset {preset.servo[0][1]}, in hexaplan's angles)")
    if (keep_lo, keep_hi) != (lo, hi):
        notes.append(f"{leg}_{name}: URDF limits {lo:.4g} to {hi:.4g} deg (hexaplan's "
                     f"angles) narrowed to the servo's reach, {keep_lo:.4g} to {keep_hi:.4g}")
    lo_txt = _num(math.ceil(keep_lo * 1e9) / 1e9)
    hi_txt = _num(math.floor(keep_hi * 1e9) / 1e9)
    sign = fitted.signs[k]
    offset_urdf = -sign * math.degrees(fitted.offsets_rad[k])
    servo: list[str] = []
    said = []
    if j.velocity is not None and j.velocity > 0:
        deg_s = math.degrees(j.velocity)
        if not _SPEED_DEG_S[0] <= deg_s <= _SPEED_DEG_S[1]:
            raise model.error(j.line, f"joint {j.name}.limit.velocity", j.velocity,
                              f"{math.radians(_SPEED_DEG_S[0]):.3g} to "
                              f"{math.radians(_SPEED_DEG_S[1]):.4g} rad/s")
        servo.append(f"max_speed_deg_s: {_num(deg_s)}")
        said.append("velocity")
    if j.effort is not None and j.effort > 0:
        if not _TORQUE_NM[0] <= j.effort <= _TORQUE_NM[1]:
            raise model.error(j.line, f"joint {j.name}.limit.effort", j.effort,
                              f"{_TORQUE_NM[0]:g} to {_TORQUE_NM[1]:g} N·m")
        servo.append(f"stall_torque_nm: {_num(j.effort)}")
        said.append("effort")
    lacking = [w for w in ("velocity", "effort") if w not in said]
    if lacking:
        notes.append(f"{leg}_{name}: the URDF gives no {' or '.join(lacking)} limit for joint "
                     f"{j.name}; the preset's servo figure is used")
    out = [f"      {name}:   # URDF joint {_q(j.name)} (line {j.line}): "
           f"{j.lower:.6g} to {j.upper:.6g} rad",
           f"        min_deg: {lo_txt}",
           f"        max_deg: {hi_txt}",
           f"        channel: {3 * LEG_NAMES.index(leg) + k}",
           "        direction: 1   # the servo's mounting is not in a URDF: hexaplan "
           "calibrate finds it",
           f"        urdf: {{joint: {_q(j.name)}, sign: {sign}, "
           f"offset_deg: {_num(offset_urdf)}}}"]
    if servo:
        out.append(f"        servo: {{{', '.join(servo)}}}   # the URDF's {' and '.join(said)}")
    return out


def _mid_range_foot(leg: FittedLeg) -> tuple[float, float]:
    """(reach, depth) [mm] of the foot at coxa 0 and femur and tibia mid-range."""
    mid = np.mean(leg.limits_rad, axis=1)
    r, _, z = fk_leg(np.array([[0.0, mid[1], mid[2]]]), leg.links_mm)[0]
    return float(r), float(-z)


def _robot_name(raw: str, notes: list[str]) -> str:
    name = re.sub(r"[^A-Za-z0-9_.-]+", "-", raw).lstrip("-_.")[:64] or "robot"
    if name != raw:
        notes.append(f"name: the URDF's robot name {raw!r} written as {name!r} (letters, "
                     "digits, '-', '_', '.')")
    return name


#: The root link's axis that is the robot's front -> the turn about z that makes it +x.
FORWARD_TURN_DEG = {"+x": 0.0, "+y": -90.0, "-x": 180.0, "-y": 90.0}


def _body_frame(fitted: dict[str, FittedLeg], forward: str
                ) -> tuple[dict[str, FittedLeg], float]:
    """The legs in the body frame, and its height above the root link's origin [mm].

    The body frame is the root link's turned about z to make ``forward`` +x, its origin
    raised to the hips' plane (the mounts' mean height), as docs/conventions.md has it.
    """
    turn = math.radians(FORWARD_TURN_DEG[forward])
    lift = float(np.mean([f.mount_mm[2] for f in fitted.values()]))
    out = {}
    for foot, f in fitted.items():
        mount = (np.array(f.mount_mm) - [0.0, 0.0, lift]) @ rot_z(turn).T
        mount.setflags(write=False)
        yaw = math.remainder(f.yaw_rad + turn, 2 * math.pi)
        out[foot] = replace(f, mount_mm=mount, yaw_rad=yaw)
    return out, lift


def import_urdf(path: str | Path, preset_name: str, feet: Mapping[str, str] | None = None,
                standing_mm: tuple[float, float] | None = None,
                forward: str = "+x") -> ImportedRobot:
    """The robot file of the URDF at ``path``, with servo figures from ``preset_name``.

    ``feet``: leg name (LF...RR) -> its foot link; without it the legs are found and named
    by position. ``standing_mm``: (reach, height) of the standing foot; without it, the LF
    foot at coxa 0 with its femur and tibia at the middle of their limits. ``forward``: the
    root link's axis that is the robot's front (``+x`` in ROS's REP 103; ``+y``, ``-x``,
    ``-y``): the body frame is the root link's turned about z to make it hexaplan's +x.

    Raises:
        UrdfError: what the URDF cannot say as a hexaplan robot, at its line.
    """
    model = read_urdf(path)
    preset = PRESETS[preset_name]
    chains = leg_chains(model, feet)
    fitted, lift = _body_frame({foot: fit_leg(model, chain)
                                for foot, chain in chains.items()}, forward)
    legs = _names(model, fitted, feet)
    notes: list[str] = [f"servo: the URDF has no pulse model; preset {preset_name}'s "
                        f"{preset.servo[0][1]} figures are used: {preset.servo_notes}",
                        "direction: every servo's is 1 (the URDF does not say how a servo "
                        "is mounted; hexaplan calibrate finds it)"]
    name = _robot_name(model.name, notes)
    for leg, f in legs.items():
        if f.chain.tip_from != "the link's origin":
            notes.append(f"{leg} foot: {f.chain.tip_from} (link {f.chain.foot}); name a foot "
                         "link with the legs map to choose another")
    if forward != "+x" or abs(lift) > 1e-9:
        notes.append(f"body frame: the URDF root link's, turned {FORWARD_TURN_DEG[forward]:g} "
                     f"deg about z so that its {forward} axis is forward (x), its origin "
                     f"{_num(lift)} mm up in the hips' plane")
    body_kg, leg_kg, com = _masses(model, legs, preset, notes)
    com = list((np.array(com) - [0.0, 0.0, lift]) @ rot_z(
        math.radians(FORWARD_TURN_DEG[forward])).T)
    if standing_mm is None:
        standing_mm = _mid_range_foot(legs["LF"])
        standing_from = ("not in a URDF: the LF foot with its femur and tibia at the middle "
                         "of their limits (edit it, or give it to import-urdf)")
    else:
        standing_from = "given to import-urdf"
    reach_deg = _servo_reach_deg(preset)
    lines = [f"# {name}: imported by hexaplan import-urdf from {_q(Path(path).name)}.",
             "# Each value says where it came from. The URDF's metres and radians are mm and",
             "# deg here, in hexaplan's leg convention (docs/conventions.md): each joint's",
             "# URDF angle is sign * angle + offset_deg (its urdf: key, for the ROS 2 export).",
             *(f"# note: {n}" for n in notes),
             f"name: {name}", "",
             f"# preset {preset_name}: {preset.servo_notes}.",
             "servo:", *(f"  {k}: {v}" for k, v in preset.servo), "",
             f"# {standing_from}",
             "standing:", f"  reach_mm: {_num(round(standing_mm[0], 1))}",
             f"  height_mm: {_num(round(standing_mm[1], 1))}", "",
             "# the URDF's inertials (or the preset's where it has none: see the notes)",
             f"center_of_mass_mm: [{', '.join(_num(round(v, 6)) for v in com)}]",
             f"body_mass_kg: {_num(round(body_kg, 6))}",
             f"leg_mass_kg: {_num(round(leg_kg, 6))}", "",
             "# the body frame in the URDF: its root link's frame turned turn_deg about z and",
             "# raised lift_mm (docs/urdf-and-ros2.md)",
             f"urdf: {{root: {_q(model.root)}, turn_deg: {_num(FORWARD_TURN_DEG[forward])}, "
             f"lift_mm: {_num(lift)}}}", "",
             f"# the clearance checks' capsule radius: preset {preset_name}'s",
             "safety:", f"  link_radius_mm: {preset.link_radius_mm}", "",
             "legs:"]
    for leg, f in legs.items():
        chain = " -> ".join([model.root, *(j.child for j in f.chain.path)])
        tip = ", ".join(_num(v * 1000.0) for v in f.chain.tip_m)
        lines += [f"  {leg}:   # URDF chain {_q(chain)}; foot at ({tip}) mm in link "
                  f"{_q(f.chain.foot)}: {f.chain.tip_from}",
                  f"    mount: {{x_mm: {_num(f.mount_mm[0])}, y_mm: {_num(f.mount_mm[1])}, "
                  f"z_mm: {_num(f.mount_mm[2])}, yaw_deg: {_num(math.degrees(f.yaw_rad))}}}",
                  f"    links_mm: {{coxa: {_num(f.links_mm[0])}, femur: {_num(f.links_mm[1])},"
                  f" tibia: {_num(f.links_mm[2])}}}",
                  "    joints:"]
        for k in range(3):
            lines += _joint_lines(model, leg, f, k, preset, reach_deg, notes)
    # notes found while writing the joints go to the top too
    head = [f"# note: {n}" for n in notes]
    first = next(i for i, line in enumerate(lines) if line.startswith("name: "))
    lines = lines[:4] + head + lines[first:]
    text = "\n".join(lines) + "\n"
    robot = _resolved(model, text, path)
    _stands(model, robot)
    return ImportedRobot(text, robot, legs, tuple(notes))


def _resolved(model: UrdfModel, text: str, path: str | Path) -> Robot:
    try:
        return build_robot(parse_yaml(text, Path(path).with_suffix(".yaml")))
    except SpecError as err:
        raise model.error(None, err.key, err.value, err.expected,
                          problem=f"the robot file it makes is not valid "
                                  f"({err.problem or 'got ' + repr(err.value)})") from None


def _stands(model: UrdfModel, robot: Robot) -> None:
    from planner.ik.geometric_ik import solve

    foot = robot.standing_foot_leg_mm()[None]
    for leg in robot.legs:
        if not bool(solve(foot, leg, strict=False).ok[0]):
            raise model.error(None, option("standing_mm"), [robot.standing_reach_mm,
                                                      robot.standing_height_mm],
                              "a standing foot every leg reaches within its limits",
                              problem=f"leg {leg.name} cannot reach the standing foot "
                                      f"({robot.standing_reach_mm:g} mm out, "
                                      f"{robot.standing_height_mm:g} mm down)")
