"""Controllers that cannot drive the robot are refused, naming the robot file's line and key
and a fix that exists; each threshold from both sides."""

from __future__ import annotations

import re

import pytest
import yaml
from conftest import EXAMPLES, PAPER_ROBOT

from firmware_export.cli.main import main


def _export(tmp_path, capsys, target, change, source=EXAMPLES / "gaits" / "tripod.yaml"):
    """Export ``source`` for ``target`` on the paper robot changed by ``change``."""
    data = yaml.safe_load(PAPER_ROBOT.read_text())
    change(data)
    robot = tmp_path / "robot.yaml"
    robot.write_text(yaml.safe_dump(data, sort_keys=False))
    spec = tmp_path / source.name
    spec.write_text(source.read_text().replace("../robots/paper-hexapod.yaml", str(robot))
                    .replace("../envelopes/", f"{EXAMPLES / 'envelopes'}/"))
    capsys.readouterr()
    code = main(["export", str(spec), "-o", str(tmp_path / "out"), "--target", target])
    return code, capsys.readouterr().err, robot


def _pca(**values):
    def change(data):
        data["controllers"]["pca9685"].update(values)
    return change


def _channels_from(first):
    def change(data):
        k = first
        for leg in data["legs"].values():
            for joint in leg["joints"].values():
                joint["channel"] = k
                k += 1
    return change


CASES = {
    # 12-bit counter: a 2095 us pulse needs counts of more than 0.512 us (at most ~469 Hz)
    "pca9685 at 400 Hz": ("pca9685", _pca(frequency_hz=400.0), None),
    "pca9685 at 500 Hz": ("pca9685", _pca(frequency_hz=500.0),
                          "controllers.pca9685.frequency_hz: got 500 Hz: a PWM period of"),
    # a PWM period within the 20 ms frame: 50 Hz is 19.99 ms, 49 Hz is 20.48 ms
    "pca9685 at 50 Hz": ("pca9685", _pca(frequency_hz=50.0), None),
    "pca9685 at 49 Hz": ("pca9685", _pca(frequency_hz=49.0), "longer than the 20 ms frame"),
    "pca9685 prescale beyond 255": ("pca9685", _pca(oscillator_hz=30e6, frequency_hz=24.0),
                                    "PRE_SCALE 304"),
    "pca9685 channels beyond 8 boards": ("pca9685", _channels_from(120),
                                         "expected servo channels below 128: 8 boards"),
    "pca9685 one board for 32 channels": ("pca9685", _pca(addresses=[64]),
                                          "expected 2 board addresses"),
    "arduino servo library on an uno": (
        "arduino", lambda d: d["controllers"]["arduino"].update(mcu="atmega328p"),
        "controllers.arduino.mcu: got atmega328p for 18 servos: the Arduino Servo library "
        "drives at most 12 on it; expected atmega2560 (an Arduino Mega, 48 servos), the "
        "pca9685 target (16 servos a board) or the avr-player target"),
    "arduino servo library on a mega": (
        "arduino", lambda d: d["controllers"]["arduino"].update(mcu="atmega2560"), None),
    "maestro mini12": ("maestro", lambda d: d["controllers"]["maestro"].update(model="mini12"),
                       "expected a Maestro with at least 18 channels (mini18 or mini24)"),
    "maestro for 25 channels": ("maestro", _channels_from(7),
                                "no Maestro has 25 channels"),
    "maestro for 24 channels": ("maestro", _channels_from(6), None),
    "ssc32 channel 32": ("ssc32", _channels_from(15),
                         "servo channels up to 32; expected at most 31"),
    "ssc32 channel 31": ("ssc32", _channels_from(14), None),
}


@pytest.mark.parametrize("case", sorted(CASES))
def test_a_controller_that_cannot_drive_the_robot_is_refused(tmp_path, capsys, case):
    target, change, message = CASES[case]
    code, err, robot = _export(tmp_path, capsys, target, change)
    if message is None:
        assert code == 0, err
        return
    assert code == 2 and len(err.strip().splitlines()) == 1, err
    assert message in err, err
    # the robot file first, with the line of the key (or of its section)
    m = re.match(rf"hexaplan: error: {re.escape(str(robot))}:(\d+):\d+: controllers\.(\w+)", err)
    assert m, err
    line = robot.read_text().splitlines()[int(m.group(1)) - 1]
    assert m.group(2) in line or line.lstrip().startswith(("frequency_hz", "mcu", "model",
                                                          "addresses", m.group(2))), line
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize(("key", "value"), [("step_us", 4.7), ("steps", 260),
                                            ("pulse_min_us", 950.0)])
def test_the_pic18_player_refuses_another_grid_at_the_servo_key(tmp_path, capsys, key, value):
    def change(data):
        data["servo"][key] = value
    code, err, robot = _export(tmp_path, capsys, "pic18-player", change)
    assert code == 2 and f"servo.{key}: got {value:g}" in err, err
    m = re.match(rf"hexaplan: error: {re.escape(str(robot))}:(\d+):\d+: servo\.{key}", err)
    assert m and robot.read_text().splitlines()[int(m.group(1)) - 1].strip().startswith(key)


@pytest.mark.parametrize(("mcu", "part", "budget"), [("atmega2560", "ATmega2560", 65536),
                                                     ("atmega328p", "ATmega328P", 24064)])
def test_a_library_too_large_for_the_avr_is_refused_for_the_robots_avr(tmp_path, capsys, mcu,
                                                                        part, budget):
    """Refused before rounding, with the figures of the AVR the robot file names."""
    code, err, _ = _export(tmp_path, capsys, "pca9685", _pca(mcu=mcu),
                           EXAMPLES / "library" / "moves.yaml")
    assert code == 2 and f"pca9685 ({part})" in err and f"at most {budget} bytes" in err, err
