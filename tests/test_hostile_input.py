"""Hostile and malformed input: one line on stderr, exit 2, no traceback, nothing written.

Each case is run as a user would, through a fresh ``hexaplan`` process, so warnings
printed by numpy or CasADi and tracebacks from any layer count as failures too.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
from conftest import EXAMPLES, PAPER_ROBOT, cli

TRIPOD = EXAMPLES / "gaits" / "tripod.yaml"
ROBOT_TEXT = PAPER_ROBOT.read_text()
BASE = (f"robot: {PAPER_ROBOT}\npattern: {{type: tripod}}\n"
        "body: {stride: {x_mm: 60.0}, height_mm: 90.0}\n"
        "cycle: {time_s: fastest, count: 2}\nswing: {step_height_mm: 30.0}\n")


def run(*args: str, cwd: Path | None = None) -> subprocess.CompletedProcess[str]:
    """The command line, in this process (a device or FIFO read: :func:`run_process`)."""
    return cli(*args, cwd=cwd)


def run_process(*args: str, cwd: Path | None = None) -> subprocess.CompletedProcess[str]:
    env = dict(os.environ, PYTHONWARNINGS="default")
    return subprocess.run([sys.executable, "-m", "firmware_export.cli.main", *args],
                          capture_output=True,
                          text=True, env=env, cwd=cwd, timeout=300)


def assert_one_line_error(proc: subprocess.CompletedProcess[str], *needles: str) -> str:
    err = proc.stderr
    assert proc.returncode == 2, (proc.returncode, proc.stdout[-500:], err[-2000:])
    assert "Traceback" not in err and "Warning" not in err, err
    lines = [line for line in err.splitlines() if line.strip()]
    assert len(lines) == 1, err
    for needle in needles:
        assert needle in lines[0], lines[0]
    return lines[0]


def robot_with(tmp_path: Path, old: str, new: str) -> Path:
    assert old in ROBOT_TEXT
    path = tmp_path / "robot.yaml"
    path.write_text(ROBOT_TEXT.replace(old, new, 1))
    return path


def spec_with(tmp_path: Path, text: str, name: str = "gait.yaml") -> Path:
    path = tmp_path / name
    path.write_text(text)
    return path


BILLION_LAUGHS = BASE + "".join(
    f"l{i}: &l{i} [" + ", ".join([f"*l{i - 1}"] * 9 if i else ["x"] * 9) + "]\n"
    for i in range(9))

SPEC_CASES = {
    "recursive alias": (BASE + "loop: &a [*a]\n", ["recursive alias", ":6:"]),
    "billion laughs": (BILLION_LAUGHS, ["too many values"]),
    "deep nesting": (BASE + "x: " + "[" * 300 + "]" * 300 + "\n", ["nested too deeply"]),
    "mapping as key": (BASE + "? [a]\n: 1\n", ["a plain key", ":6:"]),
    "boolean cycle time": (BASE.replace("fastest", "true"), ["cycle.time_s: got True",
                                                             "'fastest'"]),
    "string count": (BASE.replace("count: 2", 'count: "3"'), ["cycle.count: got '3'",
                                                              "an integer"]),
    "float count": (BASE.replace("count: 2", "count: 2.0"), ["cycle.count"]),
    "string for a boolean": (BASE + 'require_static_stability: "yes"\n',
                             ["require_static_stability: got 'yes'", "true or false"]),
    "integer for a boolean": (BASE + "require_static_stability: 1\n",
                              ["require_static_stability: got 1"]),
    "huge cycle time": (BASE.replace("fastest", "1.0e+300"), ["cycle.time_s", "<= 60"]),
    "cycle time 100000": (BASE.replace("fastest", "100000"), ["cycle.time_s", "<= 60"]),
    "count 100000": (BASE.replace("count: 2", "count: 100000"), ["cycle.count",
                                                                 "<= 1000"]),
    "an hour and more of frames": (BASE.replace("fastest", "60.0").replace("count: 2",
                                                                            "count: 1000"),
                                   ["cycle.count", "at most 180000 frames"]),
    "nan stride": (BASE.replace("x_mm: 60.0", "x_mm: .nan"), ["body.stride.x_mm",
                                                              "finite"]),
    "huge stride": (BASE.replace("x_mm: 60.0", "x_mm: 1.0e+300"), ["body.stride.x_mm"]),
    "huge step height": (BASE.replace("step_height_mm: 30.0", "step_height_mm: 1.0e+9"),
                         ["swing.step_height_mm"]),
    "long name": ("name: " + "a" * 300 + "\n" + BASE, ["name: got", "at most 64"]),
    "name with a slash": ("name: ../../etc/x\n" + BASE, ["name: got '../../etc/x'"]),
    "YAML number as text": (BASE.replace("count: 2", "count: 1e3"),
                            ["cycle.count", "YAML reads '1e3' as text", "in digits, 1000"]),
    "YAML float as text": (BASE.replace("step_height_mm: 30.0", "step_height_mm: 3e1"),
                           ["swing.step_height_mm", "YAML reads '3e1' as text",
                            "a dot and a signed exponent, 3.0e+1"]),
    "duplicate key": (BASE + "swing: {step_height_mm: 10.0}\n", ["duplicate key"]),
    "empty robot path": (BASE.replace(f"robot: {PAPER_ROBOT}", "robot: ''"), ["robot"]),
}


@pytest.mark.slow
@pytest.mark.parametrize("case", sorted(SPEC_CASES))
def test_hostile_spec_is_one_line_and_writes_nothing(tmp_path, case):
    text, needles = SPEC_CASES[case]
    spec = spec_with(tmp_path, text)
    out = tmp_path / "out"
    line = assert_one_line_error(run("plan", str(spec), "-o", str(out)), *needles)
    assert line.startswith(f"hexaplan: error: {spec}")
    assert not out.exists() and sorted(p.name for p in tmp_path.iterdir()) == ["gait.yaml"]


def test_long_file_stem_needs_a_name_key(tmp_path):
    spec = spec_with(tmp_path, BASE, "x" * 200 + ".yaml")
    out = tmp_path / "out"
    assert_one_line_error(run("export", str(spec), "-o", str(out)), "name", "no usable name")
    assert not out.exists()


ROBOT_CASES = {
    "link 1e300": ("femur: 84.88", "femur: 1.0e+300", ["femur", "<= 1000"]),
    "period 1e9 ms": ("period_ms: 20.0", "period_ms: 1.0e+9", ["servo.period_ms", "<= 100"]),
    "period 1e300 ms": ("period_ms: 20.0", "period_ms: 1.0e+300", ["servo.period_ms"]),
    "deg_per_us 1e300": ("deg_per_us: 0.1", "deg_per_us: 1.0e+300", ["servo.deg_per_us"]),
    "tiny speed": ("max_speed_deg_s: 250.0", "max_speed_deg_s: 1.0e-6",
                   ["servo.max_speed_deg_s", ">= 1"]),
    "huge torque": ("stall_torque_nm: 0.94", "stall_torque_nm: 1.0e+300",
                    ["servo.stall_torque_nm"]),
    "huge mass": ("body_mass_kg: 1.2", "body_mass_kg: 1.0e+300", ["body_mass_kg"]),
    "boolean mass": ("body_mass_kg: 1.2", "body_mass_kg: true", ["body_mass_kg: got True"]),
    "string steps": ("steps: 256", "steps: '256'", ["servo.steps: got '256'"]),
    "pulses beyond the period": ("step_us: 4.6875", "step_us: 80.0",
                                 ["servo", "at most at 5000"]),
    "robot name markup": ("name: paper-hexapod", 'name: "a\\"/><x"', ["name: got"]),
    # no servo figure is assumed: each missing one is named, even for a known model
    "no servo speed": ("  max_speed_deg_s: 250.0\n", "", ["servo.max_speed_deg_s", "missing"]),
    "no stall torque": ("  stall_torque_nm: 0.94\n", "", ["servo.stall_torque_nm", "missing"]),
    "another servo, its grid not given": ("  model: HS-645MG\n  pulse_min_us: 900.0\n",
                                          "  model: SG90\n",
                                          ["servo.pulse_min_us", "missing"]),
    # the pins are the PIC18 player's (controllers.pic18_player.pins), not a joint's
    "pin on a joint": ("channel: 0, direction: 1}", "channel: 0, direction: 1, pin: RB1}",
                       ["legs.LF.joints.coxa.pin: unknown key"]),
}


@pytest.mark.slow
@pytest.mark.parametrize("case", sorted(ROBOT_CASES))
def test_absurd_robot_is_refused(tmp_path, case):
    old, new, needles = ROBOT_CASES[case]
    robot = robot_with(tmp_path, old, new)
    spec = spec_with(tmp_path, BASE.replace(str(PAPER_ROBOT), str(robot)))
    out = tmp_path / "out"
    line = assert_one_line_error(run("plan", str(spec), "-o", str(out)), *needles)
    assert str(robot) in line
    assert not out.exists()


def test_direction_true_is_not_one(tmp_path):
    robot = robot_with(tmp_path, "direction: -1", "direction: true")
    assert_one_line_error(run("ik", str(robot), "--leg", "LF", "115", "0", "-90"),
                          "direction", "not a boolean")


@pytest.mark.slow
def test_servo_override_error_is_one_plain_line(tmp_path):
    text = ROBOT_TEXT.replace("coxa:  {min_deg:", "coxa:  {servo: {steps: 2}, min_deg:", 1)
    assert text != ROBOT_TEXT
    robot = tmp_path / "robot.yaml"
    robot.write_text(text)
    line = assert_one_line_error(run("ik", str(robot), "--leg", "LF", "115", "0", "-90"),
                                 "servo")
    assert "pydantic" not in line and "errors.pydantic" not in line and "type=" not in line


@pytest.mark.slow
def test_input_files_are_read_with_a_bound(tmp_path):
    big = tmp_path / "big.yaml"
    big.write_text("a: " + "x" * (3 << 20) + "\n")
    assert_one_line_error(run("validate", str(big)), "file too large")
    assert_one_line_error(run_process("validate", "/dev/zero"), "is a character device")
    assert_one_line_error(run("validate", str(tmp_path)), "is a folder")
    binary = tmp_path / "bin.yaml"
    binary.write_bytes(b"name: \xff\xfe\n")
    assert_one_line_error(run("validate", str(binary)), "not UTF-8")


@pytest.mark.parametrize("args, needles", [
    (["ik", str(PAPER_ROBOT), "--leg", "LF", "115", "0"], ["Z"]),
    (["ik", str(PAPER_ROBOT), "--leg", "LF", "115", "0", "-90", "--previous", "nan", "0", "0"],
     ["--previous", "finite"]),
    (["ik", str(PAPER_ROBOT), "--leg", "LF", "inf", "0", "-90"], ["X", "finite"]),
    (["ik", str(PAPER_ROBOT), "--leg", "XX", "115", "0", "-90"], ["--leg"]),
    (["plan", str(TRIPOD), "-o", ""], ["-o", "folder path"]),
    (["paper-study", str(PAPER_ROBOT), "--threshold-mm", "inf"], ["--threshold-mm"]),
    (["paper-study", str(PAPER_ROBOT), "--threshold-mm", "-1"], ["--threshold-mm"]),
    (["plot", str(TRIPOD), "-o", "x", "--gif-frames", "-1"], ["--gif-frames"]),
    (["export", str(TRIPOD), "-o", "x", "--flash-reserve-bytes", "1e9"],
     ["--flash-reserve-bytes"]),
    (["check", "nope.csv", "--robot", str(PAPER_ROBOT), "--loop", "3"], ["--loop"]),
])
def test_bad_arguments_one_line(tmp_path, args, needles):
    assert_one_line_error(run(*args, cwd=tmp_path), *needles)
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("command", ["", "ik", "validate", "plan", "check", "export",
                                     "compare", "paper-study", "plot", "simulate", "bench",
                                     "schema"])
def test_every_help_prints(command):
    proc = run(*([command] if command else []), "--help")
    assert proc.returncode == 0 and "usage: hexaplan" in proc.stdout, proc.stderr
    assert ":class:" not in proc.stdout and "``" not in proc.stdout


# ---- hexaplan check: corrupt export folders and frame files -------------------------

@pytest.fixture(scope="module")
def export_dir(tmp_path_factory):
    out = tmp_path_factory.mktemp("export") / "tripod"
    proc = run("export", str(TRIPOD), "-o", str(out))
    assert proc.returncode == 0, proc.stderr
    return out


def _manifest_edit(edit):
    def apply(folder: Path) -> None:
        path = folder / "manifest.json"
        data = json.loads(path.read_text())
        data = edit(data)
        path.write_text(json.dumps(data, indent=2))
    return apply


def _drop(key):
    def edit(m):
        del m[key]
        return m
    return edit


def _set(path, value):
    def edit(m):
        node = m
        for part in path[:-1]:
            node = node[part]
        node[path[-1]] = value
        return m
    return edit


def _bin(transform):
    def apply(folder: Path) -> None:
        path = folder / "frames.bin"
        path.write_bytes(transform(path.read_bytes()))
    return apply


CORRUPT = {
    "truncated frames.bin": (_bin(lambda d: d[:-5]), ["frames.bin holds"]),
    "empty frames.bin": (_bin(lambda d: b""), ["frames.bin holds 0 bytes"]),
    "flipped byte": (_bin(lambda d: bytes([d[0] ^ 1]) + d[1:]), ["checksum"]),
    "no checksum": (_manifest_edit(_drop("checksum")), ["checksum", "missing"]),
    "no pulse model": (_manifest_edit(_drop("pulse_model")), ["pulse_model", "missing"]),
    "manifest is a list": (_manifest_edit(lambda m: [m]), ["JSON object"]),
    "wrong channels": (_manifest_edit(_set(("channels",), 17)), ["servo_order", "17"]),
    "channels as text": (_manifest_edit(_set(("channels",), "18")), ["channels: got '18'"]),
    "wrong bytes_per_step": (_manifest_edit(_set(("pulse_model", "bytes_per_step"), 2)),
                             ["bytes_per_step"]),
    "nan servo model": (_manifest_edit(_set(("pulse_model", "step_us"), float("nan"))),
                        ["pulse_model.step_us"]),
    "nan zero offset": (_manifest_edit(_set(("servo_order", 0, "zero_deg"), float("nan"))),
                        ["servo_order.0.zero_deg", "finite"]),
    "servo listed twice": (_manifest_edit(lambda m: {**m, "servo_order": m["servo_order"][:17]
                                                     + m["servo_order"][:1]}),
                           ["each servo once"]),
    "servo_order short": (_manifest_edit(lambda m: {**m, "servo_order": m["servo_order"][:5]}),
                          ["servo_order"]),
    "loop outside the frames": (_manifest_edit(_set(("loop_start_frame",), 5000)),
                                ["loop_start_frame"]),
    "loop reversed": (_manifest_edit(_set(("loop_end_frame",), 1)), ["loop_start_frame <="]),
    "not JSON": (lambda f: (f / "manifest.json").write_text("{"), ["JSON syntax error"]),
    "no manifest": (lambda f: (f / "manifest.json").unlink(), ["file not found"]),
}


@pytest.mark.slow
@pytest.mark.parametrize("case", sorted(CORRUPT))
def test_corrupt_export_folder_is_unreadable_not_a_violation(tmp_path, export_dir, case):
    folder = tmp_path / "copy"
    shutil.copytree(export_dir, folder)
    corrupt, needles = CORRUPT[case]
    corrupt(folder)
    assert_one_line_error(run("check", str(folder), "--robot", str(PAPER_ROBOT),
                              "--allow-quantisation"), *needles)


def test_check_loop_outside_the_frames(export_dir):
    assert_one_line_error(run("check", str(export_dir), "--robot", str(PAPER_ROBOT),
                              "--loop", "5", "4000"), "--loop", "expected 0 <= FIRST <= LAST <")


def _trajectory(tmp_path):
    out = tmp_path / "plan"
    assert run("plan", str(TRIPOD), "-o", str(out)).returncode == 0
    return (out / "trajectory.csv").read_text().splitlines()


@pytest.mark.slow
def test_frames_csv_errors(tmp_path):
    lines = _trajectory(tmp_path)
    robot = str(PAPER_ROBOT)
    header_only = tmp_path / "header.csv"
    header_only.write_text(lines[0] + "\n")
    assert_one_line_error(run("check", str(header_only), "--robot", robot), "no frames")
    # Rows 2 ms apart are not frames 20 ms apart.
    fast = tmp_path / "fast.csv"
    fast.write_text("\n".join([lines[0]] + [f"{k * 0.002:.3f}," + row.split(",", 1)[1]
                                            for k, row in enumerate(lines[1:])]) + "\n")
    assert_one_line_error(run("check", str(fast), "--robot", robot), f"{fast}:3:1: t_s",
                          "2 ms apart")
    backwards = tmp_path / "back.csv"
    backwards.write_text("\n".join([lines[0], lines[2], lines[1]] + lines[3:]) + "\n")
    assert_one_line_error(run("check", str(backwards), "--robot", robot), ":3:1: t_s")
    # Comment and blank rows keep the file's own line numbers: the bad cell is on line 5.
    numbered = tmp_path / "numbered.csv"
    numbered.write_text("# a comment\n\n" + lines[0] + "\n" + lines[1] + "\n"
                        + lines[2].replace(lines[2].split(",")[3], "oops", 1) + "\n")
    assert_one_line_error(run("check", str(numbered), "--robot", robot), f"{numbered}:5:4:",
                          "'oops'")
    nan = tmp_path / "nan.csv"
    cells = lines[1].split(",")
    cells[5] = "nan"
    nan.write_text("\n".join([lines[0], ",".join(cells)]) + "\n")
    assert_one_line_error(run("check", str(nan), "--robot", robot), ":2:6:", "finite")
    wide = tmp_path / "wide.csv"
    wide.write_text(",".join(["0"] * 19) + "\n")
    assert_one_line_error(run("check", str(wide), "--robot", robot), f"{wide}:1:",
                          "18 columns")
    empty = tmp_path / "empty.csv"
    empty.write_text("# nothing\n\n")
    assert_one_line_error(run("check", str(empty), "--robot", robot), "no rows")


@pytest.mark.slow
def test_frames_csv_with_a_repeated_column_is_refused(tmp_path):
    lines = _trajectory(tmp_path)
    header = lines[0].split(",")
    header[5] = header[2]          # a second LF_coxa_deg where another joint was
    twice = tmp_path / "twice.csv"
    twice.write_text("\n".join([",".join(header)] + lines[1:]) + "\n")
    assert_one_line_error(run("check", str(twice), "--robot", str(PAPER_ROBOT)),
                          f"{twice}:1:6: header", "each column once (also column 3)")


@pytest.mark.parametrize(("cell", "ok"), [("128.5", False), ("128.0", True), ("1.28e2", True),
                                          ("127.999", False)])
def test_frames_csv_in_steps_takes_whole_steps_only(tmp_path, cell, ok):
    steps = tmp_path / "steps.csv"
    row = ",".join(["128"] * 18)
    steps.write_text(row + "\n" + ",".join([cell] + ["128"] * 17) + "\n" + row + "\n")
    out = run("check", str(steps), "--robot", str(PAPER_ROBOT), "--units", "step")
    if ok:
        assert out.returncode == 0, out.stderr
    else:
        assert_one_line_error(out, f"{steps}:2:1: LF_coxa_step", "a whole number of steps")


@pytest.mark.slow
@pytest.mark.parametrize("height", ["200.0", "400.0"])
def test_nearest_reachable_of_a_body_height_no_leg_reaches_is_no_traceback(tmp_path, height):
    spec = spec_with(tmp_path, BASE.replace("height_mm: 90.0", f"height_mm: {height}"))
    out = run("plan", str(spec), "-o", str(tmp_path / "out"), "--nearest-reachable")
    assert "Traceback" not in out.stderr and out.returncode in (0, 2), out.stderr
    if out.returncode == 2:
        assert len(out.stderr.strip().splitlines()) == 1, out.stderr
