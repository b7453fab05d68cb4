import math

import pytest

from gaits.infra.errors import SpecError
from gaits.infra.fields import LEG_NAMES
from gaits.infra.yaml_source import parse_yaml
from planner.model.robot import build_robot, load_robot
from tests.conftest import PAPER_ROBOT, paper_robot_data, robot_from_data


def test_paper_robot_values(paper_robot):
    assert paper_robot.leg_names == LEG_NAMES
    leg = paper_robot.leg("LF")
    assert (leg.femur_mm, leg.tibia_mm) == (84.88, 122.78)
    servo = leg.joints[0].servo
    assert servo.pulse_max_us == pytest.approx(900 + 255 * 4.6875)
    assert math.degrees(servo.rad_per_step) == pytest.approx(0.46875)
    assert [j.channel for j in paper_robot.joints] == list(range(18))
    assert paper_robot.frame_period_s == 0.02


def _edit(path, value):
    data = paper_robot_data()
    node = data
    for part in path[:-1]:
        node = node[part]
    if value is KeyError:
        del node[path[-1]]
    else:
        node[path[-1]] = value
    return data


BAD = [
    (("legs", "LF", "links_mm", "femur"), -3.0,
     "legs.LF.links_mm.femur: got -3.0; expected a number >= 1"),
    (("legs", "LF", "links_mm", "femur"), "long",
     "legs.LF.links_mm.femur: got 'long'; expected a number"),
    (("legs", "LM", "joints", "coxa", "min_deg"), 50.0,
     "legs.LM.joints.coxa: inconsistent values; expected min_deg < max_deg"),
    (("legs", "LM", "joints", "coxa", "direction"), 2, "expected one of 1 or -1"),
    (("legs", "RR", "joints", "tibia", "max_deg"), 80.0,
     "legs.RR.joints.tibia.max_deg: got 80.0; expected an angle the servo can reach"),
    (("legs", "RR", "joints", "tibia", "channel"), 0,
     "expected a channel not used already (by LF_coxa)"),
    (("servo", "step_us"), 0.0, "servo.step_us: got 0.0; expected a number >= 0.01"),
    (("servo", "center_us"), 3000.0, "center_us 3000.0 inside the pulse range"),
    (("legs", "XX"), {"a": 1}, "legs.XX: got 'XX'; expected one of 'LF'"),
    (("legs", "LR"), KeyError, "missing: LR"),
    (("standing",), KeyError, "standing: missing required key"),
    (("body_mass_kg",), KeyError, "body_mass_kg: missing required key"),  # weighed, not assumed
    (("leg_mass_kg",), KeyError, "leg_mass_kg: missing required key"),
    (("servo", "max_sped_deg_s"), 3.0, "max_sped_deg_s: unknown key; expected one of"),
]


@pytest.mark.parametrize(("path", "value", "message"), BAD)
def test_bad_robot_files_one_line_error(path, value, message):
    with pytest.raises(SpecError) as err:
        robot_from_data(_edit(path, value))
    text = str(err.value)
    assert message in text
    assert "\n" not in text


def test_misspelt_key_suggests_and_gives_line(tmp_path):
    text = PAPER_ROBOT.read_text().replace("max_speed_deg_s: 250.0", "max_sped_deg_s: 250.0")
    f = tmp_path / "r.yaml"
    f.write_text(text)
    line = next(i for i, ln in enumerate(text.splitlines(), 1) if "max_sped" in ln)
    with pytest.raises(SpecError) as err:
        load_robot(f)
    assert str(err.value).startswith(f"{f}:{line}:3: servo.max_sped_deg_s: unknown key")
    assert "(did you mean 'max_speed_deg_s'?)" in str(err.value)


def test_yaml_syntax_error_and_missing_file(tmp_path):
    with pytest.raises(SpecError, match=r"<input>:3:1: YAML syntax error"):
        build_robot(parse_yaml("name: x\nlegs: [1, 2\n"))
    with pytest.raises(SpecError, match="file not found"):
        load_robot(tmp_path / "nope.yaml")
