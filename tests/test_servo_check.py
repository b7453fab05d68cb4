import numpy as np
import pytest

from firmware_export.cli.main import main
from planner.checks.servo_limits import check_frames
from tests.conftest import EXAMPLES, PAPER_ROBOT


def test_hand_built_frames(paper_robot):
    """Speed 4 deg/frame = 200 deg/s passes; 6 deg/frame = 300 deg/s breaks 250 deg/s."""
    q = np.zeros((4, 18))
    q[:, 0] = np.radians([0.0, 4.0, 8.0, 14.0])
    rep = check_frames(q, paper_robot)
    speeds = [v for v in rep.violations if v.quantity == "speed"]
    assert [(v.leg, v.joint, v.frame) for v in speeds] == [("LF", "coxa", 2)]
    assert speeds[0].value == pytest.approx(300.0) and speeds[0].excess == pytest.approx(50.0)
    # second differences: (8 - 8 + 0) = 0 at frame 1, (14 - 16 + 4) = 2 deg at frame 2:
    # 2 / 0.02^2 = 5000 deg/s^2 > 2500.
    accels = [v for v in rep.violations if v.quantity == "acceleration"]
    assert [(v.frame, round(v.value)) for v in accels] == [(2, 5000)]
    assert rep.peak_speed_ratio[0] == pytest.approx(300 / 250)


def test_loop_seam_is_checked(paper_robot):
    q = np.zeros((10, 18))
    q[:, 3] = np.radians(np.linspace(0, 9, 10))   # 1 deg per frame, then jump back 9 deg
    assert check_frames(q, paper_robot).ok
    rep = check_frames(q, paper_robot, loop=(0, 9))
    assert any(v.quantity == "speed" and v.frame == 9 and v.joint == "coxa" and v.leg == "LM"
               for v in rep.violations)


@pytest.fixture(scope="module")
def tripod_csv(tmp_path_factory):
    out = tmp_path_factory.mktemp("tripod")
    assert main(["plan", str(EXAMPLES / "gaits" / "tripod.yaml"), "-o", str(out)]) == 0
    return out / "trajectory.csv"


def _edit(path, out, frame, column, delta=None, value=None):
    lines = path.read_text().splitlines()
    cells = lines[frame + 1].split(",")
    cells[column] = f"{float(cells[column]) + delta:.6f}" if delta is not None else value
    lines[frame + 1] = ",".join(cells)
    out.write_text("\n".join(lines) + "\n")
    return out


def test_check_passes_untouched_file(tripod_csv, capsys):
    assert main(["check", str(tripod_csv), "--robot", str(PAPER_ROBOT)]) == 0
    assert "within every servo's" in capsys.readouterr().out


@pytest.mark.parametrize(("case", "frame", "column", "delta", "value", "expect"), [
    ("speed", 150, 2, 8.0, None, ("LF", "femur", "speed")),
    ("acceleration", 1, 5, 0.8, None, ("LM", "femur", "acceleration")),   # at rest: 40 deg/s
    ("limit", 2, 1, None, "45.5", ("LF", "coxa", "limit")),
])
def test_check_finds_seeded_violations(tripod_csv, tmp_path, capsys, case, frame, column,
                                       delta, value, expect):
    bad = _edit(tripod_csv, tmp_path / "bad.csv", frame, column, delta, value)
    assert main(["check", str(bad), "--robot", str(PAPER_ROBOT)]) == 1
    out = capsys.readouterr().out
    rows = [ln.split() for ln in out.splitlines()[2:]]
    hits = [r for r in rows if r[:2] == list(expect[:2]) and r[3] == expect[2]]
    assert hits, out
    assert int(hits[0][2]) in (frame - 1, frame, frame + 1)


def test_check_pulse_range_from_us_csv(tmp_path, capsys, paper_robot):
    from planner.frames_io import column_names
    from planner.model.servo import angles_to_pulses

    q = np.zeros((3, 18))
    pulses = angles_to_pulses(q, paper_robot.joints)
    pulses[1, 17] = 2150.0   # above the 2095.3 us top of the 256-step range
    header = ",".join(column_names(paper_robot, "us"))
    body = "\n".join(",".join(f"{v:.3f}" for v in row) for row in pulses)
    f = tmp_path / "pulses.csv"
    f.write_text(header + "\n" + body + "\n")
    assert main(["check", str(f), "--robot", str(PAPER_ROBOT)]) == 1
    out = capsys.readouterr().out
    assert any(r.split()[:4] == ["RR", "tibia", "1", "pulse"] for r in out.splitlines())


def test_check_steps_headerless_and_unreadable(tmp_path, capsys):
    f = tmp_path / "steps.csv"
    f.write_text("\n".join(",".join(["128"] * 18) for _ in range(5)) + "\n")
    assert main(["check", str(f), "--robot", str(PAPER_ROBOT), "--units", "step"]) == 0
    f.write_text("1,2,three\n")
    assert main(["check", str(f), "--robot", str(PAPER_ROBOT)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "header" in err
    assert main(["check", str(tmp_path / "missing.csv"), "--robot", str(PAPER_ROBOT)]) == 2
