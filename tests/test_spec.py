import json
import math

import pytest

from firmware_export.cli.main import main
from gaits.infra.errors import SpecError
from gaits.spec import load_gait_spec
from tests.conftest import PAPER_ROBOT, gait_text, write_gait

CUSTOM = "pattern:\n  type: custom\n  duty_factor: 0.7\n  phases: {LF: 0.0, LM: 0.5, LR: 0.0}"

MALFORMED = [
    ("wrong type", {"step_height_mm": "  step_height_mm: high"},
     "swing.step_height_mm: got 'high'; expected a number"),
    ("unknown key", {"step_height_mm": "  stepheight_mm: 30.0"},
     "swing.stepheight_mm: unknown key; expected one of profile, "
     "step_height_mm (did you mean 'step_height_mm'?)"),
    ("negative height", {"step_height_mm": "  step_height_mm: -5"},
     "swing.step_height_mm: got -5; expected a number >= 0"),
    ("duty factor above 1", {"type": "  type: tripod\n  duty_factor: 1.2"},
     "pattern.duty_factor: got 1.2; expected a number < 1"),
    ("duty factor zero", {"type": "  type: tripod\n  duty_factor: 0"},
     "pattern.duty_factor: got 0; expected a number > 0"),
    ("unknown leg", {"pattern": CUSTOM.replace("LR: 0.0", "XX: 0.1")},
     "pattern.phases.XX: got 'XX'; expected one of 'LF'"),
    ("missing robot file", {"robot": "robot: nope.yaml"},
     "robot: robot file not found: 'nope.yaml'"),
    ("YAML syntax error", {"time_s": "  time_s: [1.0"}, "YAML syntax error"),
    ("unknown pattern", {"type": "  type: gallop"}, "pattern.type: got 'gallop'; expected one of"),
    ("custom without phases", {"type": "  type: custom"},
     "pattern: inconsistent values; expected a custom pattern to give both phases and "
     "duty_factor"),
    ("custom missing a leg", {"pattern": CUSTOM},
     "a phase for every leg (missing: RF)"),
    ("velocity with fastest", {"time_s": "  time_s: fastest"},
     "body.velocity: velocity with a fastest cycle; expected body.stride"),
    ("velocity and stride", {"velocity": "  velocity: {x_mm_s: 5}\n  stride: {x_mm: 5}"},
     "body: inconsistent values; expected exactly one of velocity or stride"),
    ("zero cycles", {"count": "  count: 0"}, "cycle.count: got 0; expected a number >= 1"),
    ("negative cycle time", {"time_s": "  time_s: -1.0"}, "cycle.time_s"),
    ("phase of 1", {"pattern": CUSTOM.replace("LR: 0.0", "LR: 1.0, RF: 0, RM: 0, RR: 0")},
     "pattern.phases.LR: got 1.0; expected a number < 1"),
    ("unknown profile", {"step_height_mm": "  step_height_mm: 30\n  profile: bezier"},
     "swing.profile: got 'bezier'; expected one of 'smooth' or 'cycloid'"),
    ("duplicate key", {"count": "  count: 2\n  count: 3"}, "cycle.count: duplicate key"),
    ("missing swing", {"swing": "", "step_height_mm": ""}, "swing: missing required key"),
    ("not a mapping", None, "expected a YAML mapping at the top"),
]


def _text(replace):
    if replace is None:
        return "- just\n- a list\n"
    text = gait_text()
    for key, new in replace.items():
        lines = text.splitlines()
        idx = next(i for i, ln in enumerate(lines) if ln.strip().startswith(key + ":"))
        if key == "pattern":
            # replace the whole pattern block (the next line is its only child)
            lines[idx:idx + 2] = [new]
        else:
            lines[idx] = new
        text = "\n".join(ln for ln in lines if ln != "") + "\n"
    return text


@pytest.mark.parametrize(("case", "replace", "message"), MALFORMED, ids=[m[0] for m in MALFORMED])
def test_malformed_spec_one_line_error(tmp_path, capsys, case, replace, message):
    path = write_gait(tmp_path, _text(replace))
    with pytest.raises(SpecError) as err:
        load_gait_spec(path)
    text = str(err.value)
    assert message in text
    assert text.startswith(str(path))
    assert "\n" not in text
    assert main(["validate", str(path)]) == 2
    out = capsys.readouterr()
    assert out.err.count("\n") == 1 and "Traceback" not in out.err
    assert message in out.err


def test_error_gives_line_and_column(tmp_path):
    path = write_gait(tmp_path, gait_text(step_height_mm="  step_height_mm: -5"))
    line = gait_text().splitlines().index("  step_height_mm: 30.0") + 1
    with pytest.raises(SpecError) as err:
        load_gait_spec(path)
    assert str(err.value).startswith(f"{path}:{line}:3: swing.step_height_mm")


def test_inline_robot_errors_point_into_the_spec(tmp_path):
    robot = PAPER_ROBOT.read_text().replace("femur: 84.88", "femur: -84.88", 1)
    inline = "robot:\n" + "".join("  " + ln + "\n" for ln in robot.splitlines())
    text = gait_text().replace(f"robot: {PAPER_ROBOT}\n", inline)
    path = write_gait(tmp_path, text)
    assert main(["validate", str(path)]) == 2
    line = text.splitlines().index(next(ln for ln in text.splitlines() if "-84.88" in ln)) + 1
    from planner.walk import load_walk
    with pytest.raises(SpecError) as err:
        load_walk(path)
    assert str(err.value).startswith(f"{path}:{line}:")
    assert "legs.LF.links_mm.femur: got -84.88" in str(err.value)


def test_velocity_becomes_stride_per_cycle(tmp_path):
    text = gait_text(velocity="  velocity: {x_mm_s: 50.0, y_mm_s: -10, yaw_deg_s: 9}")
    spec = load_gait_spec(write_gait(tmp_path, text))
    assert tuple(spec.twist_per_cycle) == pytest.approx((50.0, -10.0, math.radians(9)))


def test_schema_lists_the_keys(capsys):
    assert main(["schema"]) == 0
    schema = json.loads(capsys.readouterr().out)
    assert set(schema["properties"]) >= {"robot", "pattern", "body", "cycle", "swing",
                                         "stance", "require_static_stability"}
    assert schema["additionalProperties"] is False
    assert main(["schema", "robot"]) == 0
    assert "legs" in json.loads(capsys.readouterr().out)["properties"]
