"""Starting robots for ``hexaplan init``: a commented robot file and a tripod spec each.

A preset is the figures of one kind of build (its servo's datasheet, its legs, where the
hips sit); :func:`robot_file_text` writes them as a robot file whose comments say what
each key means and how to measure it, and :func:`tripod_spec_text` a tripod walk for it.
Both validate, plan and export as written (``tests/test_init.py``).
"""

from __future__ import annotations

from dataclasses import dataclass

__all__ = ["Preset", "PRESETS", "robot_file_text", "tripod_spec_text"]


@dataclass(frozen=True)
class Preset:
    """One build's figures (units in the names; the robot file's keys).

    Attributes:
        summary: one line on the build.
        servo: the ``servo`` section's values, by key.
        servo_notes: where the servo figures come from.
        links_mm: coxa, femur, tibia [mm].
        front_mm, middle_mm: (x, y) of the left front and left middle hips [mm]; the
            rear is the front mirrored, the right side the left mirrored.
        limits_deg: (coxa, femur, tibia) symmetric joint limits [deg].
        standing_mm: (reach, height) of the standing foot [mm].
        masses_kg: (body, each leg) [kg].
        link_radius_mm: the links' capsule radius of the clearance checks [mm].
        controllers: the ``controllers`` section as YAML lines.
        stride_mm, step_height_mm: the tripod spec's stride per cycle and foot lift [mm].
    """

    summary: str
    servo: tuple[tuple[str, str], ...]
    servo_notes: str
    links_mm: tuple[float, float, float]
    front_mm: tuple[float, float]
    middle_mm: tuple[float, float]
    limits_deg: tuple[float, float, float]
    standing_mm: tuple[float, float]
    masses_kg: tuple[float, float]
    link_radius_mm: float
    controllers: tuple[str, ...]
    stride_mm: float
    step_height_mm: float


PRESETS: dict[str, Preset] = {
    "paper": Preset(
        summary="the source paper's hexapod: 18 HS-645MG servos on a PIC18F46K22",
        servo=(("model", "HS-645MG"), ("pulse_min_us", "900.0"), ("pulse_max_us", "2100.0"),
               ("period_ms", "20.0"), ("center_us", "1500.0"), ("deg_per_us", "0.1"),
               ("max_speed_deg_s", "250.0"), ("max_accel_deg_s2", "2500.0"),
               ("stall_torque_nm", "0.94")),
        servo_notes="HS-645MG datasheet at 4.8 V: 0.24 s/60 deg (250 deg/s), 7.7 kg.cm "
                    "(0.76 Nm; 0.94 Nm at 6 V); acceleration is not rated: 2500 deg/s^2 "
                    "(full speed in 0.1 s) assumed",
        links_mm=(30.0, 84.88, 122.78), front_mm=(70.0, 45.0), middle_mm=(0.0, 60.0),
        limits_deg=(45.0, 55.0, 55.0), standing_mm=(115.0, 90.0), masses_kg=(1.2, 0.15),
        link_radius_mm=6.0,
        controllers=("pca9685: {addresses: [0x40, 0x41], oscillator_hz: 25000000.0, "
                     "mcu: atmega328p}", "arduino: {mcu: atmega2560}",
                     "ssc32: {model: ssc32u}", "maestro: {model: mini24}"),
        stride_mm=60.0, step_height_mm=30.0),
    "mg996r": Preset(
        summary="a 2 kg hexapod on 18 MG996R servos and an SSC-32U",
        servo=(("model", "MG996R"), ("pulse_min_us", "500.0"), ("pulse_max_us", "2500.0"),
               ("period_ms", "20.0"), ("center_us", "1500.0"), ("deg_per_us", "0.09"),
               ("max_speed_deg_s", "300.0"), ("max_accel_deg_s2", "3000.0"),
               ("stall_torque_nm", "0.92")),
        servo_notes="MG996R datasheet at 4.8 V: 0.17 s/60 deg (353 deg/s; 300 used, for "
                    "margin), 9.4 kg.cm (0.92 Nm), 180 deg over 500-2500 us (0.09 deg/us); "
                    "acceleration is not rated: 3000 deg/s^2 assumed",
        links_mm=(45.0, 75.0, 135.0), front_mm=(90.0, 60.0), middle_mm=(0.0, 80.0),
        limits_deg=(45.0, 60.0, 60.0), standing_mm=(130.0, 100.0), masses_kg=(1.2, 0.12),
        link_radius_mm=8.0,
        controllers=("ssc32: {model: ssc32u}",),
        stride_mm=70.0, step_height_mm=35.0),
    "sg90": Preset(
        summary="a 0.5 kg mini hexapod on 18 SG90 micro servos, two PCA9685 on an Uno",
        servo=(("model", "SG90"), ("pulse_min_us", "500.0"), ("pulse_max_us", "2400.0"),
               ("period_ms", "20.0"), ("center_us", "1450.0"), ("deg_per_us", "0.095"),
               ("max_speed_deg_s", "500.0"), ("max_accel_deg_s2", "5000.0"),
               ("stall_torque_nm", "0.18")),
        servo_notes="SG90 datasheet at 4.8 V: 0.1 s/60 deg (600 deg/s; 500 used), 1.8 "
                    "kg.cm (0.18 Nm), about 180 deg over 500-2400 us (0.095 deg/us, centre "
                    "1450 us); acceleration is not rated: 5000 deg/s^2 assumed",
        links_mm=(25.0, 45.0, 65.0), front_mm=(55.0, 35.0), middle_mm=(0.0, 45.0),
        limits_deg=(45.0, 60.0, 60.0), standing_mm=(60.0, 45.0), masses_kg=(0.35, 0.03),
        link_radius_mm=4.0,
        controllers=("pca9685: {addresses: [0x40, 0x41], oscillator_hz: 25000000.0, "
                     "mcu: atmega328p}",),
        stride_mm=30.0, step_height_mm=15.0),
}

_LEGS = (("LF", 1, 1, 45.0), ("LM", 0, 1, 90.0), ("LR", -1, 1, 135.0),
         ("RF", 1, -1, -45.0), ("RM", 0, -1, -90.0), ("RR", -1, -1, -135.0))


def _legs(p: Preset) -> list[str]:
    coxa, femur, tibia = p.limits_deg
    out = []
    for k, (leg, fore, side, yaw) in enumerate(_LEGS):
        x, y = (p.front_mm[0] * fore, p.front_mm[1] * side) if fore else \
            (p.middle_mm[0], p.middle_mm[1] * side)
        mirror = -1 if side < 0 else 1
        c, f, t = p.links_mm
        links = f"&links {{coxa: {c}, femur: {f}, tibia: {t}}}" if k == 0 else "*links"
        out += [f"  {leg}:",
                f"    mount: {{x_mm: {x:.1f}, y_mm: {y:.1f}, z_mm: 0.0, yaw_deg: {yaw:.1f}}}",
                f"    links_mm: {links}",
                "    joints:",
                f"      coxa:  {{min_deg: {-coxa}, max_deg: {coxa}, channel: {3 * k}, "
                "direction: 1}",
                f"      femur: {{min_deg: {-femur}, max_deg: {femur}, channel: {3 * k + 1}, "
                f"direction: {mirror}}}",
                f"      tibia: {{min_deg: {-tibia}, max_deg: {tibia}, channel: {3 * k + 2}, "
                f"direction: {mirror}}}"]
    return out


def robot_file_text(name: str, preset: str) -> str:
    """A commented robot file named ``name`` with ``preset``'s figures (a key of PRESETS)."""
    p = PRESETS[preset]
    body, leg = p.masses_kg
    lines = [
        f"# {name}: {p.summary} (hexaplan init, preset {preset}).",
        "# Replace each figure with your robot's; `hexaplan validate` this file after each",
        "# change. Units are in the key names: mm, deg, us, ms, s, kg, Nm.",
        f"name: {name}",
        "",
        "# The servo every joint uses (a joint may override any key under its own servo:).",
        f"# {p.servo_notes}.",
        "# pulse_min_us/pulse_max_us: the pulse range the servo takes; the PIC18 player's grid",
        "# (256 steps, a whole number of 0.0625 us cycles each) is derived from it, ending at",
        "# or below pulse_max_us (or give step_us and steps instead of pulse_max_us).",
        "# center_us: the pulse at joint angle 0; deg_per_us: degrees per microsecond.",
        "servo:",
        *(f"  {k}: {v}" for k, v in p.servo),
        "",
        "# The standing pose: each foot reach_mm out from its coxa axis (horizontally) and",
        "# height_mm below the hip plane. Stand the robot and measure one leg.",
        "standing:",
        f"  reach_mm: {p.standing_mm[0]}",
        f"  height_mm: {p.standing_mm[1]}",
        "",
        "# Weigh the body (with battery and boards) and one leg: the torque check uses them.",
        "center_of_mass_mm: [0.0, 0.0, 0.0]",
        f"body_mass_kg: {body}",
        f"leg_mass_kg: {leg}",
        "",
        "# The clearance checks model each link as a capsule of link_radius_mm.",
        "safety:",
        f"  link_radius_mm: {p.link_radius_mm}",
        "",
        "# The controllers you export for besides the PIC18 (each rounds to its own grid).",
        "controllers:",
        *(f"  {c}" for c in p.controllers),
        "",
        "# Each leg: where its coxa (hip yaw) axis stands on the body, x forward and y to the",
        "# left of the body's centre [mm], and which way the leg points (yaw_deg, 0 = forward);",
        "# its links (coxa: hip axis to femur axis; femur: femur axis to knee; tibia: knee to",
        "# the foot's tip); each joint's limits, controller channel and direction (-1 for a",
        "# mirror-mounted servo: `hexaplan calibrate` finds out, and sets each trim_us).",
        "legs:",
        *_legs(p),
    ]
    return "\n".join(lines) + "\n"


def tripod_spec_text(name: str, preset: str, robot_file: str) -> str:
    """A tripod walk straight ahead for ``preset``'s robot, read from ``robot_file``."""
    p = PRESETS[preset]
    return "\n".join([
        f"# A tripod walk straight ahead for {name}: {{LF, RM, LR}} and {{RF, LM, RR}} swing",
        "# in turn. `hexaplan plan` it, then `hexaplan export` it for your controller.",
        "name: tripod",
        f"robot: {robot_file}",
        "pattern:",
        "  type: tripod",
        "body:",
        f"  stride: {{x_mm: {p.stride_mm}}}         # per cycle",
        f"  height_mm: {p.standing_mm[1]}",
        "cycle:",
        "  time_s: fastest             # the shortest cycle within every servo limit",
        "  count: 4",
        "  start_from_standing: true",
        "  end_standing: true",
        "swing:",
        f"  step_height_mm: {p.step_height_mm}",
        "  profile: smooth",
        "require_static_stability: true",
    ]) + "\n"
