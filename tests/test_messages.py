"""Messages a new user meets: one line at the file's line and column, naming the key and
the value, with what was expected; and the figures a command prints agreeing with its
files."""

from __future__ import annotations

import json
import os
import re
import subprocess
import sys

import pytest
import yaml
from conftest import EXAMPLES, PAPER_ROBOT, cli, paper_robot_data

TRIPOD = EXAMPLES / "gaits" / "tripod.yaml"
LIBRARY = EXAMPLES / "library" / "moves.yaml"


def _run(*args, cwd=None):
    return cli(*args, cwd=cwd)


def _one_line(r, code=2):
    assert r.returncode == code, (r.returncode, r.stdout[-500:], r.stderr[-1500:])
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("hexaplan: error: "), r.stderr
    assert "Traceback" not in r.stderr
    return lines[0]


def _copy_examples(tmp_path):
    import shutil

    shutil.copytree(EXAMPLES, tmp_path / "examples")
    return tmp_path / "examples"


@pytest.mark.slow
def test_a_walk_from_standing_starts_on_six_feet():
    from planner.plan import frame_contacts, plan_walk
    from planner.walk import load_walk

    plan = plan_walk(load_walk(TRIPOD))
    contact = frame_contacts(plan.walk, plan.frames)
    assert contact[0].all() and contact[-1].all()        # standing, first and last frame
    assert contact[1].sum() == 3                          # then the tripod lifts three
    out = _run("validate", TRIPOD).stdout
    assert re.search(r"start: .* feet on the ground 3-6", out), out


@pytest.mark.slow
def test_check_with_the_wrong_units_names_the_headers(tmp_path):
    out = tmp_path / "plan"
    assert _run("plan", TRIPOD, "-o", out).returncode == 0
    line = _one_line(_run("check", out / "trajectory.csv", "--robot", PAPER_ROBOT,
                          "--units", "us"))
    assert re.search(r"trajectory\.csv:1: --units: the header's joints are in deg, not us; "
                     r"expected the unit the header names: deg", line), line


def test_validate_of_a_robot_file_validates_the_robot():
    r = _run("validate", PAPER_ROBOT)
    assert r.returncode == 0 and "valid robot file 'paper-hexapod': 6 legs, 18 servos" \
        in r.stdout


def test_no_hint_names_a_key_already_given(tmp_path):
    data = paper_robot_data()
    data["servo"]["center_uss"] = 1500.0          # near center_us, which is given
    robot = tmp_path / "robot.yaml"
    robot.write_text(yaml.safe_dump(data, sort_keys=False))
    line = _one_line(_run("validate", robot))
    assert "servo.center_uss: unknown key" in line and "did you mean" not in line


@pytest.mark.slow
@pytest.mark.parametrize(("args", "tail", "words"), [
    (["--vary", "stride_mm=10:5"], "", ["--vary: got 'stride_mm=10:5'; expected bounds"]),
    (["--vary", "stride_deg"], "", ["--vary: got 'stride_deg'; expected stride_mm"]),
    ([], "tune: null\n", [":14:1: tune: got None; expected a mapping"]),
    ([], "tune: [1, 2]\n", [":14:1: tune: got [1, 2]; expected a mapping"]),
])
def test_tune_errors_name_the_flag_or_the_key(tmp_path, args, tail, words):
    ex = _copy_examples(tmp_path)
    spec = ex / "gaits" / "crab.yaml"
    spec.write_text(spec.read_text() + tail)
    line = _one_line(_run("tune", spec, "-o", tmp_path / "out", *args))
    for w in words:
        assert w in line, line
    assert not (tmp_path / "out").exists()


@pytest.mark.slow
def test_tune_says_the_count_its_files_hold(tmp_path):
    out = tmp_path / "out"
    r = _run("tune", EXAMPLES / "gaits" / "crab.yaml", "-o", out, "--vary", "stride_mm",
             "--budget", "31", "--no-cache", "--progress")
    assert r.returncode == 0, r.stderr
    doc = json.loads((out / "tune.json").read_text())
    m = re.search(r"(\d+) candidate plans, the start among them, of a budget of (\d+)", r.stdout)
    assert m and int(m.group(1)) == doc["evaluated"] == len(doc["evaluations"])
    assert int(m.group(2)) == doc["budget"] == 31
    assert f"tune: {doc['evaluated']} candidate plans of a budget of 31" in r.stderr


@pytest.mark.parametrize("case", ["a 5000-digit integer", "a link loop", "an unknown pattern"])
def test_a_bad_envelope_is_one_line_at_its_key(tmp_path, case):
    ex = _copy_examples(tmp_path)
    env = ex / "envelopes" / "paper-hexapod-tripod.json"
    text = env.read_text()
    if case == "a 5000-digit integer":
        env.write_text(text.replace('"format_version": 1', '"format_version": ' + "9" * 5000))
        want = "format_version: a number of 5000 characters"
    elif case == "a link loop":
        env.unlink()
        (ex / "envelopes" / "b.json").symlink_to(env)
        env.symlink_to(ex / "envelopes" / "b.json")
        want = "envelope: cannot follow it"
    else:
        data = json.loads(text)
        data["pattern"] = "gallop"
        env.write_text(json.dumps(data))
        want = "pattern: got 'gallop'; expected one of 'tripod', 'tetrapod', 'ripple' or 'wave'"
    line = _one_line(_run("validate", ex / "library" / "moves.yaml"))
    assert want in line and re.search(r"\.(json|yaml):\d+:\d+: ", line), line


@pytest.mark.slow
def test_validate_refuses_the_pin_map_export_refuses(tmp_path):
    data = paper_robot_data()
    pins = [22, 23, 24, 25, 26, 27, 28, 29, 30, 31, 53, 52, 49, 48, 62, 63, 2, 3]
    labels = [f"{leg}_{j}" for leg in ("LF", "LM", "LR", "RF", "RM", "RR")
              for j in ("coxa", "femur", "tibia")]
    data["controllers"]["avr_player"] = {"pins": dict(zip(labels, pins, strict=True))}
    robot = tmp_path / "robot.yaml"
    robot.write_text(yaml.safe_dump(data, sort_keys=False))
    spec = tmp_path / "tripod.yaml"
    spec.write_text(TRIPOD.read_text().replace("../robots/paper-hexapod.yaml", str(robot)))
    for target in (robot, spec):
        line = _one_line(_run("validate", target))
        assert re.search(r"robot\.yaml:\d+:\d+: controllers\.avr_player\.pins: the pins use "
                         r"ports A, B, C, E, K, L", line), line


def test_a_name_holding_a_newline_is_one_line(tmp_path):
    text = LIBRARY.read_text().replace("../robots/", f"{EXAMPLES / 'robots'}/").replace(
        "../envelopes/", f"{EXAMPLES / 'envelopes'}/")
    text = text.replace("  forward: {body: {stride: {x_mm: 60.0}}}\n",
                        '  forward: {body: {stride: {x_mm: 60.0}}}\n  "bad\\nname": {}\n')
    lib = tmp_path / "lib.yaml"
    lib.write_text(text)
    line = _one_line(_run("validate", lib))
    assert "moves.bad\\nname" in line


def test_a_nul_byte_is_one_line_at_its_line_and_column(tmp_path):
    spec = tmp_path / "nul.yaml"
    spec.write_bytes(b"name: tripod\nrobot: x\x00\n")
    line = _one_line(_run("validate", spec))
    assert re.search(r"nul\.yaml:2:9: YAML error: unacceptable character #x0000", line), line


@pytest.mark.slow
def test_a_sequence_error_found_while_planning_names_the_file_and_step():
    from gaits.infra.errors import HexaplanError
    from gaits.library.library_file import load_library
    from planner.library.library_paths import library_paths
    from planner.library.library_plan import time_library, without_transitions
    from planner.library.sequence import sequence_plan

    plan = time_library(library_paths(load_library(LIBRARY)))
    cut = without_transitions(plan, {"forward->turn_left": "clearance: too close"})
    with pytest.raises(HexaplanError) as err:
        sequence_plan(cut, "tour")
    assert re.match(rf"{re.escape(str(LIBRARY))}:\d+:\d+: sequences\.tour\.1\.move: no "
                    r"transition forward -> turn_left \(clearance: too close\)", str(err.value))


def test_every_printed_option_is_its_flag(tmp_path):
    """An option named in a printed line (not only in an error) is shown as its flag."""
    from firmware_export.cli.common import print_lines

    r = subprocess.run([sys.executable, "-c", "from firmware_export.cli.common import "
                        "print_lines; print_lines(['use `nearest_reachable` or `rounding`'])"],
                       capture_output=True, text=True, env=dict(os.environ))
    assert r.stdout.strip() == "use --nearest-reachable or --rounding"
    assert callable(print_lines)
