import subprocess
import sys

from firmware_export.cli.main import main
from tests.conftest import PAPER_ROBOT


def test_ik_prints_both_methods_and_steps(capsys):
    assert main(["ik", str(PAPER_ROBOT), "--leg", "LF", "80", "0", "-75"]) == 0
    out = capsys.readouterr().out
    assert "geometric chosen: coxa    0.0000  femur   32.7364  tibia  -42.7732" in out
    assert "casadi    chosen: coxa    0.0000  femur   32.7364  tibia  -42.7732" in out
    # femur 32.7364 deg -> 1500 + 327.364 us -> (1827.364 - 900) / 4.6875 = 197.84 steps
    assert "LF_femur  channel  1  pulse 1827.364 us  step  197.838" in out


def test_ik_unreachable_exits_2_one_line():
    proc = subprocess.run(
        [sys.executable, "-m", "firmware_export.cli.main", "ik", str(PAPER_ROBOT), "--leg", "LF",
         "300", "0", "-75"], capture_output=True, text=True)
    assert proc.returncode == 2
    assert "Traceback" not in proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and "leg LF, sample 0" in lines[0] and "too far" in lines[0]


def test_usage_errors_are_one_line(capsys):
    import pytest

    for argv in (["plan"], ["export", "x.yaml", "-o", "o", "--target", "foo"], ["nope"]):
        with pytest.raises(SystemExit) as exc:
            main(argv)
        assert exc.value.code == 2
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and err.startswith("hexaplan")
