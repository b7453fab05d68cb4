"""The gamepad input and the inputs' failsafe, with a fake joystick.

Expected values are derived by hand from the documented mapping (docs/drive.md): full
travel is the full scale, the deadzone's edge is zero and the output rises linearly past
it; SDL's axes are -1 up and left.
"""

from __future__ import annotations

import math
import os
import subprocess
import sys

import pytest

from firmware_export.cli.main import main
from firmware_export.live.drive import Command
from firmware_export.live.drive_input import SILENT_S, InputSilent, InputWatch, Reading
from firmware_export.live.gamepad import DEFAULT_MAP, GamepadCommands, read_gamepad_map
from tests.conftest import EXAMPLES

TOP_V, TOP_YAW = 100.0, 30.0


class FakePad:
    """A joystick: 6 axes, 8 buttons, set by the test; ``plugged`` False: unplugged;
    ``fail``: the next reads raise InputSilent."""

    name = "'fake pad'"

    def __init__(self) -> None:
        self.axes = [0.0] * 6
        self.buttons = [False] * 8
        self.plugged = True
        self.fail = False

    def read(self):
        if self.fail:
            raise InputSilent("no answer")
        if not self.plugged:
            return None
        return tuple(self.axes), tuple(self.buttons)


def _pad(deadman: bool = True) -> tuple[FakePad, GamepadCommands]:
    pad = FakePad()
    pad.buttons[4] = deadman
    return pad, GamepadCommands(pad, DEFAULT_MAP, TOP_V, TOP_YAW)


def _close(a: Command, b: Command) -> bool:
    return all(math.isclose(x, y, abs_tol=1e-9) for x, y in (
        (a.vx_mm_s, b.vx_mm_s), (a.vy_mm_s, b.vy_mm_s), (a.yaw_deg_s, b.yaw_deg_s)))


@pytest.mark.parametrize(("axes", "want"), [
    ({1: -1.0}, Command(TOP_V, 0, 0)),             # left stick up: forward
    ({1: 1.0}, Command(-TOP_V, 0, 0)),             # down: backward
    ({0: -1.0}, Command(0, TOP_V, 0)),             # left: +y
    ({0: 1.0}, Command(0, -TOP_V, 0)),             # right: -y
    ({3: -1.0}, Command(0, 0, TOP_YAW)),           # right stick left: counter-clockwise
    ({3: 1.0}, Command(0, 0, -TOP_YAW)),
    ({0: -1.0, 1: -1.0}, Command(TOP_V / math.sqrt(2), TOP_V / math.sqrt(2), 0)),  # capped at 1
    ({1: -0.575}, Command(TOP_V * 0.5, 0, 0)),     # (0.575 - 0.15) / 0.85 = 0.5
    ({2: 1.0, 5: 1.0}, Command()),                 # the triggers: not mapped
])
def test_the_sticks_map_to_the_documented_command(axes, want):
    pad, cmds = _pad()
    for k, v in axes.items():
        pad.axes[k] = v
    assert _close(cmds.poll(0.0).command, want)


def test_the_deadzone_from_both_sides():
    pad, cmds = _pad()
    pad.axes[1] = -0.1499                                      # inside: nothing
    pad.axes[3] = 0.1499
    assert cmds.poll(0.0).command == Command()
    pad.axes[1] = -0.16                                        # just outside: a little
    pad.axes[3] = 0.16
    got = cmds.poll(0.0).command
    assert math.isclose(got.vx_mm_s, TOP_V * 0.01 / 0.85)
    assert math.isclose(got.yaw_deg_s, -TOP_YAW * 0.01 / 0.85)
    pad.axes[1], pad.axes[0] = -0.1, -0.1                      # radial: |(0.1, 0.1)| < 0.15
    pad.axes[3] = 0.0
    assert cmds.poll(0.0).command == Command()


def test_the_deadman_released_stands_and_quit_ends():
    pad, cmds = _pad(deadman=False)
    pad.axes[1] = -1.0
    r = cmds.poll(0.0)
    assert r.command == Command() and "deadman" in r.note
    pad.buttons[4] = True
    assert cmds.poll(0.0).command.vx_mm_s == TOP_V
    pad.buttons[7] = True
    assert cmds.poll(0.0).command is None


def test_the_speed_buttons_step_the_scale_once_a_press():
    pad, cmds = _pad()
    pad.axes[1] = -1.0
    pad.buttons[0] = True                                      # slower, held 3 polls
    for _ in range(3):
        got = cmds.poll(0.0).command
    assert math.isclose(got.vx_mm_s, 0.75 * TOP_V)
    pad.buttons[0] = False
    cmds.poll(0.0)
    for _ in range(4):                                         # four presses: down to 0.25
        pad.buttons[0] = True
        cmds.poll(0.0)
        pad.buttons[0] = False
        got = cmds.poll(0.0).command
    assert math.isclose(got.vx_mm_s, 0.25 * TOP_V)
    pad.buttons[3] = True                                      # faster
    assert math.isclose(cmds.poll(0.0).command.vx_mm_s, 0.5 * TOP_V)


def test_an_unplugged_pad_stands_at_once_and_needs_the_deadman_again():
    pad, cmds = _pad()
    watch = InputWatch(cmds)
    pad.axes[1] = -1.0
    assert watch.poll(0.0).command.vx_mm_s == TOP_V
    pad.plugged = False
    r = watch.poll(0.02)
    assert r.command == Command() and "unplugged" in r.note
    pad.plugged = True                                         # back, deadman still held
    r = watch.poll(0.04)
    assert r.command == Command() and "press it again" in r.note
    pad.buttons[4] = False
    assert watch.poll(0.06).command == Command()
    pad.buttons[4] = True
    assert watch.poll(0.08).command.vx_mm_s == TOP_V


class _Silent:
    """An input whose polls fail from ``after`` [s] on."""

    def __init__(self, after: float) -> None:
        self.after = after

    def poll(self, now: float) -> Reading:
        if now >= self.after:
            raise InputSilent("no reading")
        return Reading(Command(50.0))


def test_a_silent_input_holds_until_half_a_second_then_stands():
    watch = InputWatch(_Silent(1.0))
    assert watch.poll(0.98).command == Command(50.0)           # the last good reading
    assert watch.poll(0.98 + SILENT_S - 0.01).command == Command(50.0)     # just inside
    r = watch.poll(0.98 + SILENT_S + 0.001)                                # just outside
    assert r.command == Command() and "silent" in r.note
    assert SILENT_S == 0.5


def test_a_pad_that_fails_to_answer_is_silent_not_lost():
    pad, cmds = _pad()
    pad.axes[1] = -1.0
    watch = InputWatch(cmds)
    assert watch.poll(0.0).command.vx_mm_s == TOP_V
    pad.fail = True
    assert watch.poll(0.3).command.vx_mm_s == TOP_V
    assert watch.poll(0.6).command == Command()


def test_the_bundled_mapping_is_the_default():
    assert read_gamepad_map(EXAMPLES / "drive" / "gamepad.yaml") == DEFAULT_MAP


@pytest.mark.parametrize(("text", "where", "expected"), [
    ("deadzone: 0.95\n", ":1:1: deadzone", "<= 0.9"),
    ("axes: {vx: 40}\n", ":1:8: axes.vx", "<= 31"),
    ("buttons: {deadman: 3}\n", ":1:11: buttons.deadman", "button 3 is faster's too by def"),
    ("buttons: {quit: 2, slower: 2}\n", ":1:20: buttons.slower", "button 2 is quit's too)"),
    ("sticks: {}\n", ":1:1: sticks", "axes"),
    ("invert: {vx: 1}\n", ":1:10: invert.vx", "true or false"),
])
def test_a_bad_mapping_file_is_one_line_before_the_port_opens(tmp_path, capsys, text, where,
                                                              expected):
    path = tmp_path / "pad.yaml"
    path.write_text(text)
    capsys.readouterr()
    code = main(["drive", str(EXAMPLES / "library" / "drive.yaml"), "--port", "/dev/null/x",
                 "--target", "ssc32", "--input", "gamepad", "--gamepad-map", str(path)])
    err = capsys.readouterr().err.strip()
    assert code == 2 and len(err.splitlines()) == 1 and "Traceback" not in err, err
    assert f"pad.yaml{where}" in err and expected in err, err


def test_no_gamepad_plugged_in_is_one_line(tmp_path):
    """Through pygame itself (SDL sees no pad on this machine): one line, exit 2."""
    pytest.importorskip("pygame", reason="pygame-ce (the gamepad extra) is not installed")
    env = {**os.environ, "SDL_JOYSTICK_DEVICE": "/nonexistent"}
    r = subprocess.run([sys.executable, "-m", "firmware_export.cli.main", "drive",
                        str(EXAMPLES / "library" / "drive.yaml"), "--port", "/dev/null/x",
                        "--target", "ssc32", "--input", "gamepad"], capture_output=True,
                       text=True, timeout=300, env=env)
    err = r.stderr.strip()
    assert r.returncode == 2 and len(err.splitlines()) == 1, err
    assert "gamepad" in err and "expected one plugged in" in err, err
