"""URDF in and out: import-urdf against yourdfpy's own FK, export-urdf round trips and in
MuJoCo, and each refusal at its element's line."""

from __future__ import annotations

import math
import re
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml
from conftest import EXAMPLES, PAPER_ROBOT, cli

from planner.model.kinematics import fk_body
from planner.model.robot import load_robot

pytest.importorskip("yourdfpy")
pytestmark = pytest.mark.slow

# A test robot written here, in a URDF's own terms (metres, radians): right legs rolled
# by pi (their coxa axes point down in the body), every mount yawed by rpy, an extra yaw
# on the coxa joint's origin, femur and tibia frames rolled so their axes are z, a
# negative femur axis, a tibia zero that is not hexaplan's, fixed joints between the
# revolute ones, a sensor leaf on each femur and a mimic joint at each foot.
MOUNTS = {"lf": (0.08, 0.05, 0.01, 0.7), "lm": (0.0, 0.065, 0.01, 1.5708),
          "lr": (-0.08, 0.05, 0.01, 2.4), "rf": (0.08, -0.05, 0.01, -0.7),
          "rm": (0.0, -0.065, 0.01, -1.5708), "rr": (-0.08, -0.05, 0.01, -2.4)}
L1, L2, L3 = 0.035, 0.08, 0.12
LIMITS = {"coxa": (-0.6, 0.6), "femur": (-0.8, 0.9), "tibia": (-0.7, 0.6)}


FOOTLESS_TIBIA = """<collision><origin xyz="0.01 -0.06 0.005" rpy="1.5707963267948966 0 0"/>
    <geometry><cylinder radius="0.01" length="0.12"/></geometry></collision>"""


def _leg(name: str, mount: tuple[float, float, float, float], foot: bool = True) -> str:
    x, y, z, yaw = mount
    right = name.startswith("r")
    roll = math.pi if right else 0.0
    tilt = -math.pi / 2 if right else math.pi / 2   # the femur frame's y axis up
    return f"""
  <joint name="{name}_mount" type="fixed">
    <parent link="base_link"/><child link="{name}_hip"/>
    <origin xyz="{x} {y} {z}" rpy="{roll} 0 {yaw}"/>
  </joint>
  <link name="{name}_hip"/>
  <joint name="{name}_coxa_joint" type="revolute">
    <parent link="{name}_hip"/><child link="{name}_coxa"/>
    <origin xyz="0 0 0.004" rpy="0 0 0.3"/>
    <axis xyz="0 0 1"/>
    <limit lower="{LIMITS['coxa'][0]}" upper="{LIMITS['coxa'][1]}" effort="1.1" velocity="5.0"/>
  </joint>
  <link name="{name}_coxa"><inertial><mass value="0.02"/>
    <inertia ixx="1e-6" ixy="0" ixz="0" iyy="1e-6" iyz="0" izz="1e-6"/></inertial></link>
  <joint name="{name}_coxa_end" type="fixed">
    <parent link="{name}_coxa"/><child link="{name}_coxa_tip"/>
    <origin xyz="{L1} 0 0" rpy="0 0 0"/>
  </joint>
  <link name="{name}_coxa_tip"/>
  <joint name="{name}_femur_joint" type="revolute">
    <parent link="{name}_coxa_tip"/><child link="{name}_femur"/>
    <origin xyz="0 0 0" rpy="{tilt} 0 0"/>
    <axis xyz="0 0 -1"/>
    <limit lower="{LIMITS['femur'][0]}" upper="{LIMITS['femur'][1]}" effort="1.2" velocity="4.0"/>
  </joint>
  <link name="{name}_femur"><inertial><mass value="0.03"/>
    <inertia ixx="1e-6" ixy="0" ixz="0" iyy="1e-6" iyz="0" izz="1e-6"/></inertial></link>
  <joint name="{name}_femur_sensor_mount" type="fixed">
    <parent link="{name}_femur"/><child link="{name}_femur_sensor"/>
    <origin xyz="0.02 0.01 0" rpy="0 0 0"/>
  </joint>
  <link name="{name}_femur_sensor"/>
  <joint name="{name}_tibia_joint" type="revolute">
    <parent link="{name}_femur"/><child link="{name}_tibia"/>
    <origin xyz="{L2} 0 0.0" rpy="0 0 0.4"/>
    <axis xyz="0 0 1"/>
    <limit lower="{LIMITS['tibia'][0]}" upper="{LIMITS['tibia'][1]}" effort="1.3" velocity="3.0"/>
  </joint>
  <link name="{name}_tibia"><inertial><mass value="0.04"/>
    <inertia ixx="1e-6" ixy="0" ixz="0" iyy="1e-6" iyz="0" izz="1e-6"/></inertial>
    {"" if foot else FOOTLESS_TIBIA}</link>""" + ("" if not foot else f"""
  <joint name="{name}_ankle" type="fixed">
    <parent link="{name}_tibia"/><child link="{name}_ankle_link"/>
    <origin xyz="0.01 -{L3} 0" rpy="0 0 0"/>
  </joint>
  <link name="{name}_ankle_link"/>
  <joint name="{name}_foot_tilt" type="revolute">
    <parent link="{name}_ankle_link"/><child link="{name}_foot"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3" upper="3" effort="1" velocity="1"/>
    <mimic joint="{name}_tibia_joint" multiplier="-1" offset="0.1"/>
  </joint>
  <link name="{name}_foot"/>""")


def test_urdf(legs: str | None = None, extra: str = "") -> str:
    body = """  <link name="base_link"><inertial><origin xyz="0.001 0 0"/><mass value="0.8"/>
    <inertia ixx="1e-3" ixy="0" ixz="0" iyy="1e-3" iyz="0" izz="1e-3"/></inertial></link>"""
    text = legs if legs is not None else "".join(_leg(n, m) for n, m in MOUNTS.items())
    return f'<?xml version="1.0"?>\n<robot name="test bot">\n{body}{text}{extra}\n</robot>\n'


test_urdf.__test__ = False  # type: ignore[attr-defined]  # a helper, not a test


def _import(tmp_path: Path, text: str, *extra: str, servo: str = "mg996r"):
    src = tmp_path / "bot.urdf"
    src.write_text(text)
    out = tmp_path / "bot.yaml"
    return cli("import-urdf", src, "-o", out, "--servo", servo, *extra), src, out


def _urdf_fk(src: Path, cfg: dict[str, float], foot: str):
    import yourdfpy

    model = yourdfpy.URDF.load(str(src), build_scene_graph=True, load_meshes=False)
    model.update_cfg(cfg)
    return model.get_transform(foot, "base_link")[:3, 3] * 1000.0


def _hexaplan_angles(robot_data: dict, leg: str, urdf_q: np.ndarray) -> np.ndarray:
    """hexaplan's angles of URDF ones, from the robot file's urdf: keys (read as YAML)."""
    out = []
    for k, joint in enumerate(("coxa", "femur", "tibia")):
        m = robot_data["legs"][leg]["joints"][joint]["urdf"]
        out.append(m["sign"] * (urdf_q[:, k] - math.radians(m["offset_deg"])))
    return np.stack(out, axis=1)


def _in_root(data: dict, body_mm: np.ndarray) -> np.ndarray:
    """Body-frame points in the URDF root link's frame, by the robot file's urdf section."""
    turn = math.radians(data["urdf"]["turn_deg"])
    c, s = math.cos(turn), math.sin(turn)
    back = np.array([[c, s, 0.0], [-s, c, 0.0], [0.0, 0.0, 1.0]])     # Rz(-turn)
    return body_mm @ back.T + [0.0, 0.0, data["urdf"]["lift_mm"]]


def test_import_matches_the_parsers_fk_at_1000_joint_vectors(tmp_path):
    import yourdfpy

    done, src, out = _import(tmp_path, test_urdf())
    assert done.returncode == 0, done.stderr
    data = yaml.safe_load(out.read_text())
    robot = load_robot(out)
    urdf = yourdfpy.URDF.load(str(src), build_scene_graph=True, load_meshes=False)
    rng = np.random.default_rng(7)
    legs = {"LF": "lf", "LM": "lm", "LR": "lr", "RF": "rf", "RM": "rm", "RR": "rr"}
    worst = 0.0
    for leg, prefix in legs.items():
        names = [f"{prefix}_{j}_joint" for j in ("coxa", "femur", "tibia")]
        assert [data["legs"][leg]["joints"][j]["urdf"]["joint"]
                for j in ("coxa", "femur", "tibia")] == names
        lo = np.array([LIMITS[j][0] for j in ("coxa", "femur", "tibia")])
        hi = np.array([LIMITS[j][1] for j in ("coxa", "femur", "tibia")])
        q = rng.uniform(lo, hi, size=(1000, 3))
        ours = _in_root(data, fk_body(_hexaplan_angles(data, leg, q), robot.leg(leg)))
        for k in range(0, 1000):
            urdf.update_cfg(dict(zip(names, q[k], strict=True)))
            theirs = urdf.get_transform(f"{prefix}_foot", "base_link")[:3, 3] * 1000.0
            worst = max(worst, float(np.linalg.norm(ours[k] - theirs)))
    assert worst < 0.01
    # limits kept (in hexaplan's angles, each the URDF's through its sign and offset) and
    # the axes' signs, worked out by hand: a right coxa's axis points down (its mount is
    # rolled by pi); every femur's, written as -z in a frame rolled to put y up, is the leg
    # frame's +y (hexaplan's femur turns about -y); every tibia's is the femur's reversed
    for leg in legs:
        for j in ("coxa", "femur", "tibia"):
            spec = data["legs"][leg]["joints"][j]
            m = spec["urdf"]
            ends = sorted(m["sign"] * (math.degrees(v) - m["offset_deg"]) for v in LIMITS[j])
            assert spec["min_deg"] == pytest.approx(ends[0], abs=1e-6)
            assert spec["max_deg"] == pytest.approx(ends[1], abs=1e-6)
        signs = [data["legs"][leg]["joints"][j]["urdf"]["sign"] for j in ("coxa", "femur",
                                                                              "tibia")]
        assert signs == ([1, -1, 1] if leg[0] == "L" else [-1, -1, 1])
    assert data["name"] == "test-bot"
    # the body frame in the hips' plane: a left femur axis is 10 + 4 mm above the root link,
    # a right one 10 - 4 (its frame is rolled by pi, the coxa joint's 4 mm point down)
    assert data["urdf"] == {"root": "base_link", "turn_deg": 0.0,
                            "lift_mm": pytest.approx(10.0, abs=1e-9)}
    for leg, spec in data["legs"].items():
        assert spec["mount"]["z_mm"] == pytest.approx(4.0 if leg[0] == "L" else -4.0, abs=1e-9)
    assert data["body_mass_kg"] == pytest.approx(0.8)
    assert data["leg_mass_kg"] == pytest.approx(0.09)
    assert data["legs"]["LF"]["joints"]["femur"]["servo"]["max_speed_deg_s"] == \
        pytest.approx(math.degrees(4.0))
    assert data["legs"]["LF"]["joints"]["tibia"]["servo"]["stall_torque_nm"] == 1.3
    assert "pulse model" in done.stdout and "mg996r" in done.stdout


def test_a_tripod_plans_on_the_imported_robot(tmp_path):
    done, _, out = _import(tmp_path, test_urdf())
    assert done.returncode == 0, done.stderr
    spec = tmp_path / "tripod.yaml"
    spec.write_text(f"name: tripod\nrobot: {out}\npattern: {{type: tripod}}\n"
                    "body: {stride: {x_mm: 30.0}}\ncycle: {time_s: 1.5, count: 2}\n"
                    "swing: {step_height_mm: 20.0}\n")
    planned = cli("plan", spec, "-o", tmp_path / "plan")
    assert planned.returncode == 0, planned.stderr
    assert (tmp_path / "plan" / "trajectory.csv").is_file()


def test_round_trip_of_the_paper_robot_within_1e_6_mm(tmp_path):
    urdf = tmp_path / "paper.urdf"
    back = tmp_path / "back.yaml"
    assert cli("export-urdf", PAPER_ROBOT, "-o", urdf).returncode == 0
    done = cli("import-urdf", urdf, "-o", back, "--servo", "paper")
    assert done.returncode == 0, done.stderr
    first, second = load_robot(PAPER_ROBOT), load_robot(back)
    rng = np.random.default_rng(3)
    for a, b in zip(first.legs, second.legs, strict=True):
        assert a.name == b.name
        q = rng.uniform(a.lower_rad, a.upper_rad, size=(1000, 3))
        assert np.max(np.abs(fk_body(q, a) - fk_body(q, b))) < 1e-6
        np.testing.assert_allclose(b.lower_rad, a.lower_rad, atol=1e-9)
        np.testing.assert_allclose(b.upper_rad, a.upper_rad, atol=1e-9)
    assert [j.urdf_joint.name for j in second.joints] == [j.label for j in first.joints]


def test_export_urdf_loads_in_mujoco_with_hexaplans_fk(tmp_path):
    mujoco = pytest.importorskip("mujoco")
    urdf = tmp_path / "paper.urdf"
    assert cli("export-urdf", PAPER_ROBOT, "-o", urdf).returncode == 0
    text = urdf.read_text().replace(
        "<robot name=\"paper-hexapod\">",
        "<robot name=\"paper-hexapod\"><mujoco><compiler fusestatic=\"false\"/></mujoco>")
    model = mujoco.MjModel.from_xml_string(text)
    data = mujoco.MjData(model)
    robot = load_robot(PAPER_ROBOT)
    rng = np.random.default_rng(5)
    for _ in range(50):
        q = rng.uniform(robot.lower_rad, robot.upper_rad)
        for k, joint in enumerate(robot.joints):
            data.qpos[model.joint(joint.label).qposadr[0]] = q[k]
        mujoco.mj_kinematics(model, data)
        for i, leg in enumerate(robot.legs):
            foot = data.body(f"{leg.name}_foot_link").xpos * 1000.0
            ours = fk_body(q[None, 3 * i:3 * i + 3], leg)[0]
            assert np.linalg.norm(foot - ours) < 1e-6


def test_import_refuses_an_existing_output_and_writes_nothing_else(tmp_path):
    out = tmp_path / "bot.yaml"
    out.write_text("mine\n")
    src = tmp_path / "bot.urdf"
    src.write_text(test_urdf())
    done = cli("import-urdf", src, "-o", out, "--servo", "mg996r")
    assert done.returncode == 2 and "already exists" in done.stderr
    assert out.read_text() == "mine\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["bot.urdf", "bot.yaml"]


def _line_of(text: str, needle: str) -> int:
    return text[:text.index(needle)].count("\n") + 1


def _refused(tmp_path: Path, text: str, needle: str, *words: str, extra: tuple = ()) -> None:
    done, src, out = _import(tmp_path, text, *extra)
    assert done.returncode == 2, done.stdout
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in done.stderr
    assert f"{src}:{_line_of(text, needle)}" in lines[0], lines[0]
    for word in words:
        assert word in lines[0], lines[0]
    assert not out.exists()


def _swap(text: str, old: str, new: str, count: int = 1) -> str:
    assert old in text
    return text.replace(old, new, count)


def test_refuses_a_prismatic_joint(tmp_path):
    text = _swap(test_urdf(), '<joint name="lm_femur_joint" type="revolute">',
                 '<joint name="lm_femur_joint" type="prismatic">')
    _refused(tmp_path, text, '<joint name="lm_femur_joint"', "lm_femur_joint", "prismatic")


def test_refuses_a_continuous_joint(tmp_path):
    text = _swap(test_urdf(), '<joint name="rr_coxa_joint" type="revolute">',
                 '<joint name="rr_coxa_joint" type="continuous">')
    _refused(tmp_path, text, '<joint name="rr_coxa_joint"', "rr_coxa_joint", "continuous")


def test_refuses_a_leg_with_four_joints(tmp_path):
    text = _swap(test_urdf(), '<joint name="lr_ankle" type="fixed">',
                 '<joint name="lr_ankle" type="revolute"><axis xyz="0 0 1"/>'
                 '<limit lower="-1" upper="1" effort="1" velocity="1"/>')
    _refused(tmp_path, text, '<joint name="lr_ankle"', "lr_ankle", "4 moving joints")


def test_refuses_a_leg_with_two_joints(tmp_path):
    text = _swap(test_urdf(), '<joint name="rf_tibia_joint" type="revolute">',
                 '<joint name="rf_tibia_joint" type="fixed">')
    _refused(tmp_path, text, '<joint name="rf_femur_joint"', "rf_femur_joint",
             "2 moving joints")


def test_refuses_a_tilted_coxa_axis(tmp_path):
    text = _swap(test_urdf(), '<axis xyz="0 0 1"/>', '<axis xyz="0 0.2 1"/>')
    _refused(tmp_path, text, '<joint name="lf_coxa_joint"', "lf_coxa_joint", "vertical")


def test_refuses_axes_that_are_no_coxa_femur_tibia_chain(tmp_path):
    # the tibia about an axis across the femur's: not a planar femur-tibia pair
    text = test_urdf()
    start = text.index('<joint name="lm_tibia_joint"')
    at = text.index('<axis xyz="0 0 1"/>', start)
    text = text[:at] + '<axis xyz="1 0 0"/>' + text[at + len('<axis xyz="0 0 1"/>'):]
    _refused(tmp_path, text, '<joint name="lm_tibia_joint"', "lm_tibia_joint", "parallel")


def test_refuses_a_foot_out_of_the_legs_plane(tmp_path):
    text = _swap(test_urdf(), f'<origin xyz="0.01 -{L3} 0" rpy="0 0 0"/>',
                 f'<origin xyz="0.01 -{L3} 0.02" rpy="0 0 0"/>')
    _refused(tmp_path, text, '<joint name="lf_tibia_joint"', "lf_tibia_joint", "beside")


def test_refuses_a_missing_link(tmp_path):
    text = _swap(test_urdf(), '<parent link="rm_coxa"/><child link="rm_coxa_tip"/>',
                 '<parent link="rm_coxa"/><child link="rm_no_such_link"/>')
    _refused(tmp_path, text, '<parent link="rm_coxa"/><child link="rm_no_such_link"/>',
             "rm_coxa_end", "rm_no_such_link")


def test_refuses_a_mimic_joint_that_moves_the_foot(tmp_path):
    # a mimic knee between tibia and foot that moves the foot: no three-joint leg does that
    text = _swap(test_urdf(), '<joint name="lm_ankle" type="fixed">',
                 '<joint name="lm_ankle" type="revolute"><axis xyz="0 0 1"/>'
                 '<limit lower="-1" upper="1" effort="1" velocity="1"/>'
                 '<mimic joint="lm_femur_joint" multiplier="0.5"/>')
    text = _swap(text, '<parent link="lm_tibia"/><child link="lm_ankle_link"/>\n'
                 f'    <origin xyz="0.01 -{L3} 0" rpy="0 0 0"/>',
                 '<parent link="lm_tibia"/><child link="lm_ankle_link"/>\n'
                 '    <origin xyz="0.01 -0.06 0" rpy="0 0 0"/>')
    text = _swap(text, '<parent link="lm_ankle_link"/><child link="lm_foot"/>\n'
                 '    <origin xyz="0 0 0" rpy="0 0 0"/>',
                 '<parent link="lm_ankle_link"/><child link="lm_foot"/>\n'
                 '    <origin xyz="0 -0.06 0" rpy="0 0 0"/>')
    _refused(tmp_path, text, '<joint name="lm_foot_tilt"', "lm_foot", "no coxa-femur-tibia")


def test_refuses_malformed_xml_at_its_line(tmp_path):
    text = _swap(test_urdf(), '<link name="lf_hip"/>', '<link name="lf_hip">')
    done, src, out = _import(tmp_path, text)
    assert done.returncode == 2 and len(done.stderr.strip().splitlines()) == 1
    assert re.search(rf"{re.escape(str(src))}:\d+:\d+: not XML", done.stderr), done.stderr
    assert not out.exists()


def test_refuses_five_legs_and_names_them(tmp_path):
    legs = "".join(_leg(n, m) for n, m in list(MOUNTS.items())[:5])
    done, _, out = _import(tmp_path, test_urdf(legs))
    assert done.returncode == 2 and "5 legs found" in done.stderr
    assert not out.exists()


def test_the_feet_named_with_legs(tmp_path):
    swapped = ("LF=rf_foot,LM=rm_foot,LR=rr_foot,RF=lf_foot,RM=lm_foot,RR=lr_foot")
    done, _, out = _import(tmp_path, test_urdf(), "--legs", swapped)
    assert done.returncode == 0, done.stderr
    data = yaml.safe_load(out.read_text())
    assert data["legs"]["LF"]["joints"]["coxa"]["urdf"]["joint"] == "rf_coxa_joint"
    bad = cli("import-urdf", tmp_path / "bot.urdf", "-o", tmp_path / "x.yaml", "--servo",
              "mg996r", "--legs", "LF=lf_foot,LM=lm_foot")
    assert bad.returncode == 2 and "missing: LR" in bad.stderr
    nolink = cli("import-urdf", tmp_path / "bot.urdf", "-o", tmp_path / "x.yaml", "--servo",
                 "mg996r", "--legs", swapped.replace("rf_foot", "rf_toe"))
    assert nolink.returncode == 2 and "rf_toe" in nolink.stderr
    assert not (tmp_path / "x.yaml").exists()


def test_limits_beyond_the_servo_are_narrowed_and_said(tmp_path):
    wide = test_urdf().replace(f'lower="{LIMITS["coxa"][0]}" upper="{LIMITS["coxa"][1]}"',
                               'lower="-2.0" upper="2.0"')
    done, _, out = _import(tmp_path, wide)
    assert done.returncode == 0, done.stderr
    data = yaml.safe_load(out.read_text())
    # mg996r: 500-2500 us at 0.09 deg/us about 1500 us reach -90 to +90 degrees (the
    # derived 256-step grid ends at 2490.6 us: +89.16)
    top = (500 + 255 * math.floor(2000 / (255 * 0.0625)) * 0.0625 - 1500) * 0.09
    assert data["legs"]["LF"]["joints"]["coxa"]["min_deg"] == pytest.approx(-90.0)
    assert data["legs"]["LF"]["joints"]["coxa"]["max_deg"] == pytest.approx(top, abs=1e-6)
    assert "narrowed to the servo's reach" in done.stdout


def test_export_urdf_refuses_an_existing_file(tmp_path):
    out = tmp_path / "robot.urdf"
    out.write_text("keep")
    done = cli("export-urdf", PAPER_ROBOT, "-o", out)
    assert done.returncode == 2 and out.read_text() == "keep"


def test_hostile_urdfs_are_one_line_refusals(tmp_path):
    import os

    fifo = tmp_path / "fifo.urdf"
    os.mkfifo(fifo)
    bomb = ('<?xml version="1.0"?>\n<!DOCTYPE robot [<!ENTITY a "aaaaaaaaaa">'
            '<!ENTITY b "&a;&a;&a;&a;&a;&a;&a;&a;&a;&a;">]>\n<robot name="&b;"></robot>\n')
    xxe = ('<?xml version="1.0"?>\n<!DOCTYPE robot [<!ENTITY x SYSTEM "file:///etc/passwd">]>'
           '\n<robot name="&x;"></robot>\n')
    cases = {
        "fifo": (fifo, "is a FIFO"),
        "bomb": (bomb, "DOCTYPE"),
        "xxe": (xxe, "entity"),
        "huge": ("<robot>" + " " * (8 << 20) + "</robot>", "too large"),
        "axis": (test_urdf().replace('<axis xyz="0 0 1"/>', '<axis xyz="0 0 0"/>', 1),
                 "not zero"),
        "xyz": (test_urdf().replace('rpy="0 0 0.3"', 'rpy="0 0"', 1), "3 finite numbers"),
        "nan": (test_urdf().replace('effort="1.1"', 'effort="nan"', 1), "finite number"),
        "twice": (test_urdf().replace('<link name="lf_hip"/>',
                                      '<link name="lf_hip"/><link name="lf_hip"/>'),
                  "named once"),
        "not a urdf": ("<sdf></sdf>\n", "a <robot> element"),
        "loop": (test_urdf().replace('<parent link="lf_hip"/><child link="lf_coxa"/>',
                                     '<parent link="lf_foot"/><child link="lf_coxa"/>'),
                 "loop of joints"),
    }
    for name, (text, words) in cases.items():
        src = fifo if name == "fifo" else tmp_path / f"{name.replace(' ', '_')}.urdf"
        if name != "fifo":
            src.write_text(text)
        out = tmp_path / "out" / "bot.yaml"
        done = cli("import-urdf", src, "-o", out, "--servo", "paper")
        assert done.returncode == 2, (name, done.stdout)
        assert len(done.stderr.strip().splitlines()) == 1, (name, done.stderr)
        assert str(src) in done.stderr and words in done.stderr, (name, done.stderr)
        assert "Traceback" not in done.stderr
        assert not (tmp_path / "out").exists(), name


def test_import_is_byte_identical_and_a_foot_may_be_any_link(tmp_path):
    src = tmp_path / "bot.urdf"
    src.write_text(test_urdf())
    feet = "LF=lf_ankle_link,LM=lm_foot,LR=lr_foot,RF=rf_foot,RM=rm_foot,RR=rr_foot"
    texts = []
    for k in range(2):
        out = tmp_path / f"bot{k}.yaml"
        done = cli("import-urdf", src, "-o", out, "--servo", "mg996r", "--legs", feet)
        assert done.returncode == 0, done.stderr
        texts.append(out.read_bytes())
    assert texts[0] == texts[1]
    assert b'URDF chain "base_link -> lf_hip -> lf_coxa -> lf_coxa_tip -> lf_femur -> ' \
        b'lf_tibia -> lf_ankle_link"' in texts[0]


def test_a_robot_file_names_each_urdf_joint_once(tmp_path):
    from conftest import paper_robot_data, robot_from_data

    from gaits.infra.errors import SpecError

    data = paper_robot_data()
    data["legs"]["LF"]["joints"]["coxa"]["urdf"] = {"joint": "hip", "sign": -1,
                                                    "offset_deg": 10.0}
    robot = robot_from_data(data)
    assert robot.joints[0].urdf_joint.name == "hip"
    assert robot.joints[0].urdf_joint.angle(math.radians(5.0)) == pytest.approx(
        -math.radians(5.0) + math.radians(10.0))
    data["legs"]["RR"]["joints"]["tibia"]["urdf"] = {"joint": "hip"}
    with pytest.raises(SpecError, match="legs.RR.joints.tibia.urdf.joint.*used already"):
        robot_from_data(data)
    data["legs"]["RR"]["joints"]["tibia"]["urdf"] = {"joint": "LF_femur"}   # a default name
    with pytest.raises(SpecError, match="used already"):
        robot_from_data(data)
    data["legs"]["RR"]["joints"]["tibia"]["urdf"] = {"joint": "x", "sign": 2}
    with pytest.raises(SpecError, match="sign"):
        robot_from_data(data)


def test_without_the_extras_one_line_says_what_to_install(tmp_path, monkeypatch):
    src = tmp_path / "bot.urdf"
    src.write_text(test_urdf())
    monkeypatch.setitem(sys.modules, "yourdfpy", None)
    monkeypatch.setitem(sys.modules, "lxml.etree", None)
    done = cli("import-urdf", src, "-o", tmp_path / "bot.yaml", "--servo", "paper")
    assert done.returncode == 2 and "pip install 'hexaplan[urdf]'" in done.stderr
    for name in ("mcap_ros2", "mcap_ros2.writer", "mcap", "mcap.writer"):  # even if loaded
        monkeypatch.setitem(sys.modules, name, None)
    done = cli("export", EXAMPLES / "gaits" / "tripod.yaml", "-o", tmp_path / "r", "--target",
               "ros2", "--quiet")
    assert done.returncode == 2 and "pip install 'hexaplan[ros2]'" in done.stderr
    assert not (tmp_path / "bot.yaml").exists() and not (tmp_path / "r").exists()


def test_a_world_link_above_the_body_and_more_refusals(tmp_path):
    world = ('\n  <link name="world"/>\n  <joint name="float" type="floating">'
             '<parent link="world"/><child link="base_link"/></joint>')
    done, _, out = _import(tmp_path, test_urdf(extra=world))
    assert done.returncode == 0, done.stderr
    assert yaml.safe_load(out.read_text())["legs"]["LF"]["mount"]["x_mm"] == pytest.approx(
        80.0, abs=1e-6)
    out.unlink()
    # a tibia without a foot below it: the foot would be on the knee's axis
    text = test_urdf().replace(f'<origin xyz="0.01 -{L3} 0" rpy="0 0 0"/>',
                               '<origin xyz="0 0 0" rpy="0 0 0"/>', 1)
    _refused(tmp_path, text, '<joint name="lf_tibia_joint"', "lf_tibia_joint", "tibia is")
    flat = test_urdf().replace(f'lower="{LIMITS["femur"][0]}" upper="{LIMITS["femur"][1]}"',
                               'lower="0.5" upper="0.5"', 1)
    _refused(tmp_path, flat, '<joint name="lf_femur_joint"', "lf_femur_joint",
             "lower limit below the upper")
    ns = '<robot name="test bot" xmlns:xacro="http://www.ros.org/wiki/xacro">'
    expanded = test_urdf().replace('<robot name="test bot">', ns)   # xacro's output keeps it
    done, _, out = _import(tmp_path, expanded)
    assert done.returncode == 0, done.stderr
    out.unlink()
    macro = expanded.replace('<link name="lf_hip"/>',
                             '<link name="lf_hip"/><xacro:property name="a" value="1"/>')
    _refused(tmp_path, macro, '<xacro:property', "xacro")
    formula = test_urdf().replace('lower="-0.6"', 'lower="${-pi/5}"', 1)
    _refused(tmp_path, formula, '${-pi/5}', "xacro")


def test_a_urdf_whose_front_is_y(tmp_path):
    """The test robot turned +90 deg in its URDF (its front along +y): --forward +y gives
    the same legs, mounts and yaws as the robot itself."""
    turned = {n: (-y, x, z, yaw + math.pi / 2) for n, (x, y, z, yaw) in MOUNTS.items()}
    text = test_urdf("".join(_leg(n, m) for n, m in turned.items()))
    plain, _, out_plain = _import(tmp_path, test_urdf())
    src = tmp_path / "turned.urdf"
    src.write_text(text)
    refused = cli("import-urdf", src, "-o", tmp_path / "t.yaml", "--servo", "mg996r")
    assert refused.returncode == 2 and "--forward" in refused.stderr
    done = cli("import-urdf", src, "-o", tmp_path / "t.yaml", "--servo", "mg996r",
               "--forward", "+y")
    assert plain.returncode == 0 and done.returncode == 0, done.stderr
    a, b = yaml.safe_load(out_plain.read_text()), yaml.safe_load((tmp_path / "t.yaml").read_text())
    assert b["urdf"]["turn_deg"] == -90.0
    for leg in a["legs"]:
        for key in ("x_mm", "y_mm", "z_mm"):
            assert b["legs"][leg]["mount"][key] == pytest.approx(a["legs"][leg]["mount"][key],
                                                                 abs=1e-6)
        assert math.remainder(b["legs"][leg]["mount"]["yaw_deg"]
                              - a["legs"][leg]["mount"]["yaw_deg"], 360) == pytest.approx(
                                  0.0, abs=1e-6)
        assert b["legs"][leg]["joints"] == a["legs"][leg]["joints"]


def test_a_tibia_without_a_foot_link_ends_where_its_geometry_does(tmp_path):
    import yourdfpy

    legs = "".join(_leg(n, m, foot=n != "lf") for n, m in MOUNTS.items())
    done, src, out = _import(tmp_path, test_urdf(legs))
    assert done.returncode == 0, done.stderr
    # the cylinder along the tibia frame's -y from y = 0 to -0.12 m, 5 mm along the knee's
    # axis (z): its far end (0.01, -0.12, 0.005) m, taken in the leg's plane, z = 0
    assert "moved 5 mm into the leg's plane" in done.stdout
    data = yaml.safe_load(out.read_text())
    robot = load_robot(out)
    urdf = yourdfpy.URDF.load(str(src), build_scene_graph=True, load_meshes=False)
    names = ["lf_coxa_joint", "lf_femur_joint", "lf_tibia_joint"]
    rng = np.random.default_rng(11)
    q = rng.uniform([v[0] for v in LIMITS.values()], [v[1] for v in LIMITS.values()],
                    size=(200, 3))
    ours = _in_root(data, fk_body(_hexaplan_angles(data, "LF", q), robot.leg("LF")))
    for k in range(200):
        urdf.update_cfg(dict(zip(names, q[k], strict=True)))
        tibia = urdf.get_transform("lf_tibia", "base_link")
        theirs = (tibia @ [0.01, -0.12, 0.0, 1.0])[:3] * 1000.0
        assert np.linalg.norm(ours[k] - theirs) < 0.01


def test_masses_from_the_urdf_else_the_preset_said(tmp_path):
    bare = re.sub(r"<inertial>.*?</inertial>", "", test_urdf(), flags=re.S)
    done, _, out = _import(tmp_path, bare)
    assert done.returncode == 0, done.stderr
    data = yaml.safe_load(out.read_text())
    assert (data["body_mass_kg"], data["leg_mass_kg"]) == (1.2, 0.12)   # mg996r's, said:
    assert "no mass for the body's links" in done.stdout
    assert "no mass for the leg's links" in done.stdout
    heavy = test_urdf().replace('<mass value="0.8"/>', '<mass value="900"/>')
    out.unlink()
    done, _, out = _import(tmp_path, heavy)
    assert done.returncode == 2 and "900" in done.stderr and "0.01 to 200 kg" in done.stderr
    assert not out.exists()
