"""``validate`` checks all that planning would find before timing: the robot file, its
controllers, reachability and a library's sequences and totals."""

from __future__ import annotations

import pytest
import yaml
from conftest import EXAMPLES, PAPER_ROBOT

from firmware_export.cli.main import main

ROBOTS = EXAMPLES / "robots"
LIBRARY = (EXAMPLES / "library" / "moves.yaml").read_text().replace(
    "../robots/", str(ROBOTS) + "/").replace("../envelopes/", f"{EXAMPLES / 'envelopes'}/")


def _run(capsys, *args):
    capsys.readouterr()
    code = main(list(args))
    out = capsys.readouterr()
    return code, out.err


def test_validate_finds_the_unreachable_target_plan_finds(tmp_path, capsys):
    spec = tmp_path / "far.yaml"
    spec.write_text((EXAMPLES / "gaits" / "tripod.yaml").read_text()
                    .replace("../robots/", str(ROBOTS) + "/")
                    .replace("height_mm: 90.0", "height_mm: 200.0"))
    code, err = _run(capsys, "validate", str(spec))
    assert code == 2 and "far.yaml" in err, err
    plan_code, plan_err = _run(capsys, "plan", str(spec), "-o", str(tmp_path / "out"))
    assert plan_code == 2 and plan_err == err     # the same line as planning gives


def test_validate_of_a_library_checks_its_robot_file(tmp_path, capsys):
    data = yaml.safe_load(PAPER_ROBOT.read_text())
    data["legs"]["LF"]["links_mm"]["femur"] = 0.0
    robot = tmp_path / "robot.yaml"
    robot.write_text(yaml.safe_dump(data, sort_keys=False))
    lib = tmp_path / "lib.yaml"
    lib.write_text(LIBRARY.replace(str(ROBOTS / "paper-hexapod.yaml"), str(robot)))
    code, err = _run(capsys, "validate", str(lib))
    assert code == 2 and "robot.yaml" in err and "legs.LF.links_mm.femur" in err, err


def test_validate_of_a_library_checks_its_controllers(tmp_path, capsys):
    data = yaml.safe_load(PAPER_ROBOT.read_text())
    data["controllers"]["maestro"]["model"] = "mini32"
    robot = tmp_path / "robot.yaml"
    robot.write_text(yaml.safe_dump(data, sort_keys=False))
    lib = tmp_path / "lib.yaml"
    lib.write_text(LIBRARY.replace(str(ROBOTS / "paper-hexapod.yaml"), str(robot)))
    code, err = _run(capsys, "validate", str(lib))
    assert code == 2 and "controllers.maestro.model" in err, err


def test_a_sequence_step_without_a_transition_is_refused_at_its_line(tmp_path, capsys):
    text = LIBRARY.replace("tour: [", "tour: [{move: backward, cycles: 1}, ", 1)
    if text == LIBRARY:  # the example writes the sequence as a block list
        text = LIBRARY.replace("  tour:\n", "  tour:\n    - {move: forward, cycles: 1}\n"
                               "    - {move: crab_left, cycles: 1}\n", 1)
    assert text != LIBRARY
    lib = tmp_path / "lib.yaml"
    lib.write_text(text)
    code, err = _run(capsys, "validate", str(lib))
    assert code == 2 and "no transition forward -> crab_left" in err, err
    line = int(err.split("lib.yaml:", 1)[1].split(":", 1)[0])
    assert "crab_left" in text.splitlines()[line - 1]
    # with through_standing the same sequence is valid (it stops and starts)
    lib.write_text(text.replace("through_standing: false", "through_standing: true")
                   if "through_standing: false" in text else
                   text.replace("transitions:\n", "transitions:\n  through_standing: true\n", 1))
    code, err = _run(capsys, "validate", str(lib))
    assert code == 0, err


@pytest.mark.parametrize(("steps", "ok"), [
    ("[{move: forward, cycles: 500}, {move: forward, cycles: 500}]", True),
    ("[{move: forward, cycles: 500}, {move: forward, cycles: 501}]", False),
    ("[{move: rest, hold_s: 300.0}, {move: rest, hold_s: 300.0}]", True),
    ("[{move: rest, hold_s: 300.0}, {move: rest, hold_s: 300.5}]", False),
])
def test_a_sequence_is_bounded_in_total_before_planning(tmp_path, capsys, steps, ok):
    lib = tmp_path / "lib.yaml"
    body = LIBRARY.split("sequences:", 1)[0]
    lib.write_text(body + f"sequences:\n  long: {steps}\n")
    code, err = _run(capsys, "validate", str(lib))
    if ok:
        assert code == 0, err
    else:
        assert code == 2 and "sequences.long" in err and "too long" in err, err


def _tripod(tmp_path, old, new):
    spec = tmp_path / "gait.yaml"
    spec.write_text((EXAMPLES / "gaits" / "tripod.yaml").read_text()
                    .replace("../robots/", str(ROBOTS) + "/").replace(old, new))
    return spec


@pytest.mark.parametrize(("old", "new", "key"), [
    ("step_height_mm: 30.0", "step_height_mm: 120.0", "swing.step_height_mm"),
    ("stride: {x_mm: 60.0}", "stride: {x_mm: 300.0}", "body.stride"),
    ("height_mm: 90.0", "height_mm: 200.0", "body.height_mm"),
])
def test_an_unreachable_walk_names_the_key_and_what_keeps_it_in_reach(tmp_path, capsys, old,
                                                                        new, key):
    import re

    code, err = _run(capsys, "validate", str(_tripod(tmp_path, old, new)))
    assert code == 2 and key in err, err
    if key == "swing.step_height_mm":
        best = float(re.search(r"at most ([\d.]+) mm keeps every foot in reach", err).group(1))
        # the figure itself is in reach, 1 mm more is not (the plan's own IK decides)
        inside = _tripod(tmp_path, old, f"step_height_mm: {best}")
        assert _run(capsys, "validate", str(inside))[0] == 0
        outside = _tripod(tmp_path, old, f"step_height_mm: {best + 1.0}")
        assert "swing.step_height_mm" in _run(capsys, "validate", str(outside))[1]
    if key == "body.stride":
        share = float(re.search(r"at most ([\d.]+) % of it", err).group(1))
        x = float(re.search(r"x_mm ([\d.]+) per cycle", err).group(1))
        assert abs(x - 300.0 * share / 100) < 0.2
        assert _run(capsys, "validate", str(_tripod(tmp_path, old, f"stride: {{x_mm: {x}}}")))[0] \
            == 0
        assert _run(capsys, "validate",
                    str(_tripod(tmp_path, old, f"stride: {{x_mm: {x + 5.0}}}")))[0] == 2


def test_validate_says_how_long_the_transitions_take_to_plan(tmp_path, capsys):
    """10 pairs at 0.06 s each on 2 workers: 0.3 s, said before anything is planned."""
    code = main(["validate", str(EXAMPLES / "library" / "moves.yaml"), "--jobs", "2"])
    out = capsys.readouterr().out
    assert code == 0 and "10 transition pairs" in out and "about 0.3 s on 2 worker(s)" in out
