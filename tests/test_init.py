"""``hexaplan init``: each preset validates, plans and exports as written; the servo range
may be given as pulse_min_us/pulse_max_us, with the PIC18 grid derived from it."""

from __future__ import annotations

import math
import subprocess
import sys

import pytest
from conftest import PAPER_ROBOT

from planner.model.presets import PRESETS
from planner.model.robot import load_robot


def _hexaplan(*args, cwd=None):
    return subprocess.run([sys.executable, "-m", "firmware_export.cli.main", *map(str, args)],
                          capture_output=True, text=True, cwd=cwd)


#: The controllers each preset's robot file configures, exported besides the PIC18 table.
TARGETS = {"paper": ["pca9685", "arduino", "ssc32", "maestro", "pic18-player"],
           "mg996r": ["ssc32"], "sg90": ["pca9685"]}


@pytest.mark.slow
@pytest.mark.parametrize("preset", sorted(PRESETS))
def test_a_preset_validates_plans_and_exports_as_written(tmp_path, preset):
    folder = tmp_path / f"my-{preset}"
    run = _hexaplan("init", folder, "--preset", preset)
    assert run.returncode == 0, run.stderr
    assert sorted(p.name for p in folder.iterdir()) == ["robot.yaml", "tripod.yaml"]
    text = (folder / "robot.yaml").read_text()
    assert text.count("\n#") >= 10 and f"name: my-{preset}" in text
    for args in (["validate", folder / "robot.yaml"], ["validate", folder / "tripod.yaml"],
                 ["plan", folder / "tripod.yaml", "-o", tmp_path / "plan", "--quiet"],
                 ["export", folder / "tripod.yaml", "-o", tmp_path / "export", "--quiet",
                  "--target", "pic18", *(a for t in TARGETS[preset] for a in ("--target", t))],
                 ["check", tmp_path / "export", folder / "robot.yaml"]):
        run = _hexaplan(*args)
        assert run.returncode == 0, (args[0], run.stderr[-2000:])
    assert (tmp_path / "export" / "tripod.inc").is_file()


def test_the_paper_preset_is_the_papers_robot(tmp_path):
    """Its figures are the hand-written example's (the paper's grid derived from 900-2100)."""
    run = _hexaplan("init", tmp_path / "paper", "--preset", "paper")
    assert run.returncode == 0, run.stderr
    mine, paper = load_robot(tmp_path / "paper" / "robot.yaml"), load_robot(PAPER_ROBOT)
    assert [j.servo for j in mine.joints] == [j.servo for j in paper.joints]
    for a, b in zip(mine.legs, paper.legs, strict=True):
        assert a.name == b.name and a.links_mm == b.links_mm
        assert (a.mount_mm == b.mount_mm).all() and a.mount_yaw_rad == b.mount_yaw_rad
        assert (a.lower_rad == b.lower_rad).all() and (a.upper_rad == b.upper_rad).all()
    assert [(j.channel, j.direction) for j in mine.joints] == \
        [(j.channel, j.direction) for j in paper.joints]
    assert (mine.standing_reach_mm, mine.standing_height_mm, mine.body_mass_kg) == \
        (paper.standing_reach_mm, paper.standing_height_mm, paper.body_mass_kg)


@pytest.mark.parametrize("path", ["exists-empty", "exists-file", "robot.yaml"])
def test_an_existing_path_or_a_file_name_is_refused_and_left_alone(tmp_path, path):
    target = tmp_path / path
    if path == "exists-empty":
        target.mkdir()
    elif path == "exists-file":
        target.write_text("mine\n")
    run = _hexaplan("init", target)
    assert run.returncode == 2 and run.stderr.count("\n") == 1 and "Traceback" not in run.stderr
    assert str(target) in run.stderr
    if path == "exists-empty":
        assert list(target.iterdir()) == []
    elif path == "exists-file":
        assert target.read_text() == "mine\n"
    else:
        assert not target.exists()
    assert [p.name for p in tmp_path.iterdir()] == ([path] if path != "robot.yaml" else [])


def _with_servo(tmp_path, old: str, new: str):
    text = PAPER_ROBOT.read_text()
    assert old in text
    path = tmp_path / "robot.yaml"
    path.write_text(text.replace(old, new))
    return path


GRID = "  step_us: 4.6875\n  steps: 256\n"


@pytest.mark.parametrize(("pulse_max_us", "cycles"), [
    (2100.0, 75),          # (2100 - 900) / 255 = 4.706 us = 75.3 cycles of 0.0625 us
    (2095.3125, 75),       # 900 + 255 * 75 * 0.0625 exactly: the last step at the maximum
    (2095.31, 74),         # just below it: 75 cycles would pass the maximum
])
def test_the_pic18_grid_is_derived_from_the_pulse_range(tmp_path, pulse_max_us, cycles):
    robot = load_robot(_with_servo(tmp_path, GRID, f"  pulse_max_us: {pulse_max_us}\n"))
    servo = robot.joints[0].servo
    assert servo.steps == 256
    assert servo.step_us == cycles * 0.0625
    assert servo.pulse_max_us <= pulse_max_us
    assert 900.0 + 255 * (cycles + 1) * 0.0625 > pulse_max_us   # one cycle more would not fit


@pytest.mark.parametrize(("grid", "expected"), [
    ("  pulse_max_us: 2100.0\n  steps: 256\n", "not both"),
    ("  step_us: 4.6875\n", "steps"),
    ("  pulse_max_us: 915.9\n", "at least 15.9375"),
])
def test_a_grid_given_both_ways_or_half_is_refused(tmp_path, grid, expected):
    run = _hexaplan("validate", _with_servo(tmp_path, GRID, grid))
    assert run.returncode == 2 and run.stderr.count("\n") == 1, run.stderr
    assert "servo" in run.stderr and expected in run.stderr


def test_a_joint_may_give_its_own_range(tmp_path):
    path = _with_servo(tmp_path, "coxa:  {min_deg: -45.0, max_deg: 45.0, channel: 0, "
                       "direction: 1}", "coxa:  {min_deg: -45.0, max_deg: 45.0, channel: 0, "
                       "direction: 1, servo: {pulse_max_us: 2100.0}}")
    robot = load_robot(path)
    assert [j.servo for j in robot.joints[:2]] == [robot.joints[1].servo] * 2
    assert math.isclose(robot.joints[0].servo.pulse_max_us, 2095.3125)
