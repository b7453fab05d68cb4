import json
import math

import pytest

from firmware_export.cli.main import main
from firmware_export.studies.paper_study import points
from tests.conftest import PAPER_ROBOT

STEP = math.radians(0.46875)


def hand_steps(y, depth=75.0, l4=84.88, l5=122.78):
    """Independent: law of cosines in the paper's side view, then the pulse model."""
    b = math.hypot(y, depth)
    femur = math.degrees(math.atan2(y, depth) + math.acos((l4**2 + b**2 - l5**2) / (2 * l4 * b))
                         - math.pi / 2)
    tibia = math.degrees(math.acos((l4**2 + l5**2 - b**2) / (2 * l4 * l5))) - 90
    return [(1500 + a / 0.1 - 900) / 4.6875 for a in (0.0, femur, tibia)]


def test_equations_9_to_11(paper_robot, tmp_path, capsys):
    assert main(["paper-study", str(PAPER_ROBOT), "-o", str(tmp_path)]) == 0
    data = json.loads((tmp_path / "paper_study.json").read_text())
    eq = data["equations"]
    assert eq["eq9_dy_tibia_mm"] == pytest.approx(122.78 * math.tan(STEP))
    assert round(eq["eq9_dy_tibia_mm"], 2) == 1.00
    assert round(eq["eq10_dz_femur_mm"], 2) == 0.69
    assert eq["eq11_dx_coxa_mm"]["113"] == pytest.approx(113 * math.tan(STEP))
    assert sum(data["sweep_y_50_to_113_step_0.1mm"].values()) == 631
    ws = data["workspace_foot_error_mm"]
    assert ws["foot"]["worst"] <= ws["nearest"]["worst"] <= ws["truncate"]["worst"]
    assert (tmp_path / "workspace.png").stat().st_size > 10_000
    assert "sweep y = 50..113" in capsys.readouterr().out


@pytest.mark.parametrize("y", [50.0, 70.0, 89.0, 113.0])
def test_four_points_steps_under_both_rules(paper_robot, y):
    res = {r.y_mm: r for r in points(paper_robot.leg("LF"))}[y]
    exact = hand_steps(y)
    assert list(res.steps_exact) == pytest.approx(exact, abs=1e-9)
    assert list(res.steps_pc) == [math.floor(v + 0.5) for v in exact]
    assert list(res.steps_mcu) == [math.floor(v) for v in exact]
    # Where both rules agree the feet agree: class I; else the feet differ.
    if list(res.steps_pc) == list(res.steps_mcu):
        assert res.cls == "I" and res.dy_mm == res.dz_mm == 0
    else:
        assert res.cls != "I" or max(res.dy_mm, res.dz_mm) <= 0.1


def test_classification_rule():
    from firmware_export.studies.paper_study import classify

    assert classify([0.05, 0.05, 0.3, 0.3], [0.05, 0.3, 0.05, 0.3], 0.1) == ["I", "II", "III",
                                                                           "IV"]
