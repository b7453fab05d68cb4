"""A robot model's symmetries (two mirrors, a half turn), and the headings they map.

A symmetry is kept when the moved robot is the robot: every leg's moved mount is
another leg's mount (position within 1e-6 mm, yaw within 1e-9 rad), with the same links,
the same femur and tibia limits, the same coxa limits or, for a mirror, the coxa limits
reflected (a reflection turns a coxa rotation the other way: ``[lo, hi]`` becomes
``[-hi, -lo]``), the same servo speed, acceleration and stall torque, and the centre of
mass where it was. Pulse grids,
trims and channels are not compared: they change where rounding falls, not what the
legs can do, and every use of a symmetry here still plans and checks each heading.

``left-right`` reflects y (a heading ``h`` deg becomes ``-h``), ``front-back`` reflects x
(``180 - h``); ``half-turn`` turns the robot about its vertical axis (``180 + h``), what
the two mirrors do together.

Given a gait's leg phases, a symmetry is kept only if each leg's image has its phase too:
then the mirrored walk is the walk at the mirrored heading, start and stop included (a
tripod keeps front-back, whose images stay in their group, but not left-right or the half
turn, which swap the groups: the mirrored walk would start with the other group; a
tetrapod keeps only the half turn).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping

import numpy as np

from planner.model.robot import Leg, Robot

__all__ = ["mirror_symmetries", "heading_orbit", "MIRRORS", "Mount"]

Mount = Callable[[float, float, float, float], tuple[float, float, float, float]]

#: Each symmetry: how it maps a mount (x, y, z mm, yaw rad) and a heading (deg), and
#: whether it is a reflection (it turns coxa rotations the other way).
MIRRORS: dict[str, tuple[Mount, Callable[[float], float], bool]] = {
    "left-right": (lambda x, y, z, yaw: (x, -y, z, -yaw), lambda h: -h, True),
    "front-back": (lambda x, y, z, yaw: (-x, y, z, math.pi - yaw), lambda h: 180.0 - h, True),
    "half-turn": (lambda x, y, z, yaw: (-x, -y, z, yaw + math.pi), lambda h: 180.0 + h, False),
}


def mirror_symmetries(robot: Robot, phases: Mapping[str, float] | None = None
                      ) -> tuple[str, ...]:
    """The names (of :data:`MIRRORS`) of every symmetry the robot's model keeps.

    ``phases``: {leg: gait phase}; if given, only those that also keep every phase.
    """
    out = []
    for name, (mount, _, reflects) in MIRRORS.items():
        images = _images(robot, mount, reflects)
        if images is None:
            continue
        if phases is not None and any(abs((phases[a] - phases[b] + 0.5) % 1.0 - 0.5) > 1e-9
                                      for a, b in images.items()):
            continue
        out.append(name)
    return tuple(out)


def heading_orbit(heading_deg: float, mirrors: tuple[str, ...]) -> tuple[float, ...]:
    """Every heading [deg, 0 to 360] ``mirrors`` (and their compositions) map it onto."""
    seen = {heading_deg % 360.0}
    grew = True
    while grew:
        grew = False
        for name in mirrors:
            for h in tuple(seen):
                m = round(MIRRORS[name][1](h) % 360.0, 9) % 360.0
                if m not in seen:
                    seen.add(m)
                    grew = True
    return tuple(sorted(seen))


def _images(robot: Robot, mount: Mount, reflects: bool) -> dict[str, str] | None:
    """{leg: its image} if the mirror keeps the robot, else None."""
    cx, cy, cz = (float(v) for v in robot.center_of_mass_mm)
    com = mount(cx, cy, cz, 0.0)[:3]
    if not np.allclose(com, robot.center_of_mass_mm, atol=1e-6):
        return None
    images = {}
    for leg in robot.legs:
        image = next((o for o in robot.legs if _mirrors(leg, o, mount, reflects)), None)
        if image is None:
            return None
        images[leg.name] = image.name
    return images


def _mirrors(leg: Leg, other: Leg, mount: Mount, reflects: bool) -> bool:
    mx, my, mz = (float(v) for v in leg.mount_mm)
    x, y, z, yaw = mount(mx, my, mz, leg.mount_yaw_rad)
    turn = (yaw - other.mount_yaw_rad + math.pi) % (2 * math.pi) - math.pi
    if not (np.allclose((x, y, z), other.mount_mm, atol=1e-6) and abs(turn) < 1e-9
            and np.allclose(leg.links_mm, other.links_mm, atol=1e-9)):
        return False
    for i, (a, b) in enumerate(zip(leg.joints, other.joints, strict=True)):
        limits = (-a.upper_rad, -a.lower_rad) if i == 0 and reflects else \
            (a.lower_rad, a.upper_rad)
        if not np.allclose(limits, (b.lower_rad, b.upper_rad), atol=1e-9):
            return False
        if not np.allclose((a.servo.max_speed_rad_s, a.servo.max_accel_rad_s2,
                            a.servo.stall_torque_nm),
                           (b.servo.max_speed_rad_s, b.servo.max_accel_rad_s2,
                            b.servo.stall_torque_nm), rtol=1e-9):
            return False
    return True
