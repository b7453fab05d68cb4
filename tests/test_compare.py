import json

import numpy as np
import pytest
import yaml

from firmware_export.cli.main import main
from firmware_export.studies.compare import compare_walk
from planner.walk import load_walk
from tests.conftest import EXAMPLES, paper_robot_data


@pytest.mark.slow
def test_single_branch_spec_agrees_to_1e6_rad(tmp_path, capsys):
    assert main(["compare", str(EXAMPLES / "gaits" / "tripod.yaml"), "-o", str(tmp_path)]) == 0
    data = json.loads((tmp_path / "compare.json").read_text())
    assert len(data["joints"]) == 18
    assert data["max_diff_rad"] <= 1e-6
    assert all(not v for v in data["geometric_failed"].values())
    assert all(not v for v in data["other_branch"].values())
    assert all(not v for v in data["branch_changes"].values())
    for mode in ("truncate", "nearest", "foot"):
        assert len(data["quantisation"][mode]) == 6
    assert (tmp_path / "compare.png").stat().st_size > 10_000
    assert "LF_coxa" in capsys.readouterr().out


def crossing_spec(tmp_path):
    """LF's tibia may not go below 20 deg: its knee-up solution exists only while the foot
    is far out (inner knee angle >= 110 deg); its stance reaches in past that, so the leg
    must cross into the knee-down branch."""
    robot = paper_robot_data()
    robot["servo"]["deg_per_us"] = 0.36
    for name, leg in robot["legs"].items():
        for joint in leg["joints"].values():
            joint["min_deg"], joint["max_deg"] = -179.0, 179.0
        if name == "LF":
            leg["joints"]["tibia"]["min_deg"] = 20.0
    mount = np.array([70.0, 45.0])
    lf = mount + (30.0 + 166.8) * np.array([np.sqrt(0.5), np.sqrt(0.5)])
    stance = {"LF": {"x_mm": float(lf[0]), "y_mm": float(lf[1])}}
    for name, (x, y, yaw) in {"LM": (0, 60, 90), "LR": (-70, 45, 135), "RF": (70, -45, -45),
                              "RM": (0, -60, -90), "RR": (-70, -45, -135)}.items():
        a = np.radians(yaw)
        stance[name] = {"x_mm": x + 115 * float(np.cos(a)), "y_mm": y + 115 * float(np.sin(a))}
    spec = {"robot": robot, "pattern": {"type": "tripod"},
            "body": {"stride": {"x_mm": 60.0}, "height_mm": 80.0}, "stance": stance,
            "cycle": {"time_s": "fastest", "count": 1}, "swing": {"step_height_mm": 20.0}}
    path = tmp_path / "crossing.yaml"
    path.write_text(yaml.safe_dump(spec, sort_keys=False))
    return path


def test_branch_crossing_is_listed(tmp_path):
    walk = load_walk(crossing_spec(tmp_path))
    cmp = compare_walk(walk)
    assert cmp.branch_changes["LF"], "the LF leg should change knee branch"
    assert all(not cmp.branch_changes[leg] for leg in ("LM", "LR", "RF", "RM", "RR"))
    # Both methods follow the paper's rule, so they cross at the same samples.
    assert not cmp.other_branch["LF"]
    assert max(d.max_diff_rad for d in cmp.differences) <= 1e-6
    seg, k = cmp.branch_changes["LF"][0]
    q = cmp.angles_casadi[seg]
    before = q[k - 1, 0:3] if k > 0 else None
    assert before is not None
    # The knee flips: the tibia jumps across 90 deg (knee up < 90 < knee down).
    assert (np.degrees(q[k - 1, 2]) - 90) * (np.degrees(q[k, 2]) - 90) < 0


@pytest.mark.slow
def test_compare_lists_every_rounding_of_the_exported_frames(tmp_path):
    import json

    from firmware_export.cli.main import main
    from tests.conftest import EXAMPLES

    out = tmp_path / "cmp"
    assert main(["compare", str(EXAMPLES / "gaits" / "tripod.yaml"), "-o", str(out)]) == 0
    data = json.loads((out / "compare.json").read_text())["frame_rounding"]
    modes = data["modes"]
    assert set(modes) == {"limits", "nearest", "truncate", "foot"}
    # Only limits rounding keeps the acceleration limit; nearest adds up to 2 steps per
    # frame^2 (2344 deg/s^2 of rounding noise) to a plan using ~90 % of 2500 deg/s^2.
    assert max(r["peak_accel_fraction"] for r in modes["limits"]) <= 1.0
    assert max(r["peak_accel_fraction"] for r in modes["nearest"]) > 1.0
    assert data["acceleration_share"] < 0.98
