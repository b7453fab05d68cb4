"""``hexaplan calibrate`` driven through a pseudo-terminal with key presses, an SSC-32
emulator on another: the jogged pulses as the emulator decodes them, by the README's
calibration formula, and the robot file changed only in the calibrated values."""

from __future__ import annotations

import difflib
import os
import subprocess
import sys
import time

import pytest
from conftest import PAPER_ROBOT, read_until

from firmware_export.bench.emulators import Ssc32Emulator

#: Each of these tests takes over a second (left out by make test-fast).
pytestmark = pytest.mark.slow


def _calibrate(tmp_path, keys, pause=0.3):
    robot = tmp_path / "robot.yaml"
    robot.write_text(PAPER_ROBOT.read_text())
    master, slave = os.openpty()
    with Ssc32Emulator() as emu:
        proc = subprocess.Popen([sys.executable, "-m", "firmware_export.cli.main", "calibrate",
                                 str(robot), "--port", emu.port, "--protocol", "ssc32"],
                                stdin=slave, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                                text=True)
        head = read_until(proc, "keys:")       # said once it reads keys, on any load
        for k in keys:
            os.write(master, k.encode())
            time.sleep(pause if k != "d" else 1.5)
        out, err = proc.communicate(timeout=60)
        out = head + out
        time.sleep(0.2)
    os.close(master)
    os.close(slave)
    return proc.returncode, out, err, robot, emu.commands


def test_jogged_trims_and_a_reversed_direction_are_sent_and_written(tmp_path):
    code, out, err, robot, commands = _calibrate(tmp_path, ["n", "+", "+", "+", "]", "r", "w"])
    assert code == 0, err
    first, last = commands[0][1], commands[-1][1]
    p0 = first[1]                              # LF femur is channel 1, trim 0, direction 1
    deg = (p0 - 1500) * 0.1                    # the standing femur angle, from the pulse
    # trim 13 us and direction -1: 1500 + 13 - (deg / 0.1), within the whole-us rounding
    assert abs(last[1] - (1500 + 13 - deg / 0.1)) <= 1
    assert all(last[c] == first[c] for c in first if c != 1)      # no other servo moved
    trims = [c[1][1] - p0 for c in commands[2:6]]   # after the hold and the n
    assert trims == [1, 2, 3, 13]              # each nudge sent as it was made
    before = PAPER_ROBOT.read_text().splitlines()
    after = robot.read_text().splitlines()
    changed = [ln for ln in difflib.ndiff(before, after) if ln[:2] in ("- ", "+ ")]
    assert changed == ["-       femur: {min_deg: -55.0, max_deg: 55.0, channel: 1, direction: 1}",
                       "+       femur: {min_deg: -55.0, max_deg: 55.0, channel: 1, direction: "
                       "-1, trim_us: 13.0}"], changed
    assert (tmp_path / "robot.yaml.bak").read_text() == PAPER_ROBOT.read_text()
    assert "# The hexapod of the source paper" in robot.read_text()


def test_pulses_outside_the_servo_range_are_refused_and_never_sent(tmp_path):
    code, out, err, robot, commands = _calibrate(tmp_path, ["n"] + ["]"] * 70 + ["q"],
                                                 pause=0.05)
    assert code == 0, err
    assert "refused" in out and "outside the servo's 900-2095.31 µs" in out
    assert max(c[1][1] for c in commands) <= 2095
    assert robot.read_text() == PAPER_ROBOT.read_text()          # q: nothing written
    assert not (tmp_path / "robot.yaml.bak").exists()


def test_the_direction_test_moves_the_joint_positive_and_back(tmp_path):
    code, out, err, robot, commands = _calibrate(tmp_path, ["n", "n", "d", "q"])
    assert code == 0, err
    tibia = [c[1][2] for c in commands]        # LF tibia: channel 2, direction 1
    assert max(tibia) - tibia[0] in (49, 50, 51)   # +5 deg at 0.1 deg/us: +50 us
    assert tibia[-1] == tibia[0]


def test_a_port_lost_mid_session_keeps_the_trims_and_offers_to_write_them(tmp_path):
    robot = tmp_path / "robot.yaml"
    robot.write_text(PAPER_ROBOT.read_text())
    master, slave = os.openpty()
    emu = Ssc32Emulator().__enter__()
    proc = subprocess.Popen([sys.executable, "-m", "firmware_export.cli.main", "calibrate",
                             str(robot), "--port", emu.port, "--protocol", "ssc32"],
                            stdin=slave, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True)
    head = read_until(proc, "keys:")               # said once it reads keys, on any load
    for k in ("n", "+", "+"):
        os.write(master, k.encode())
        time.sleep(0.3)
    emu.close()                                   # the controller goes away
    time.sleep(0.3)
    for _ in range(40):                           # nudges until sending them fails
        os.write(master, b"+")
        time.sleep(0.05)
    time.sleep(2.5)
    os.write(master, b"w")
    out, err = proc.communicate(timeout=60)
    out = head + out
    os.close(master)
    os.close(slave)
    assert proc.returncode == 1, (out, err)
    assert len(err.strip().splitlines()) == 1 and "Traceback" not in err
    import re

    from planner.model.robot import load_robot

    m = re.search(r"the session's values: LF femur trim_us (\d+)", out)
    assert m and "w writes them" in out, out
    assert load_robot(robot).leg("LF").joints[1].trim_us == float(m.group(1)) > 2.0
