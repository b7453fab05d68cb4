"""``hexaplan tune``: the tuned tripod against the bundled one, a brute-force grid and MuJoCo.

The independent checks plan every spec with the public planner and export API (not the
tuner's own evaluator): the speed is the spec's stride over the exported plan's cycle.
"""

import json
import math

import numpy as np
import pytest
import yaml

from firmware_export.cli.main import main
from firmware_export.export import export_walk
from gaits.infra.errors import HexaplanError
from gaits.infra.parallel import parallel_map
from planner.plan import plan_walk
from planner.walk import load_walk
from tests.conftest import EXAMPLES, PAPER_ROBOT

#: Each of these tests takes over a second, or shares a fixture that does (an envelope, a tune).
pytestmark = pytest.mark.slow

TRIPOD = EXAMPLES / "gaits" / "tripod.yaml"


def exported(path):
    """(speed mm/s, exported plan) of a gait spec, with every check the export makes."""
    plan = plan_walk(load_walk(path))
    out = export_walk(plan, ("pic18",)).plan.with_safety()
    twist = out.walk.spec.twist_per_cycle
    return math.hypot(twist[0], twist[1]) / out.timing.cycle_time_s, out


@pytest.fixture(scope="module")
def tuned(tmp_path_factory):
    """The CLI's tune of the bundled tripod (default budget and bounds)."""
    out = tmp_path_factory.mktemp("tune") / "tuned"
    assert main(["tune", str(TRIPOD), "-o", str(out), "--quiet"]) == 0
    return out, json.loads((out / "tune.json").read_text())


@pytest.fixture(scope="module")
def bundled():
    return exported(TRIPOD)


@pytest.mark.slow
def test_tuned_tripod_plans_passes_check_and_walks_faster(tuned, bundled, tmp_path):
    out, report = tuned
    speed, plan = exported(out / "tuned.yaml")
    own_speed, own_plan = bundled
    assert speed >= 1.25 * own_speed, (speed, own_speed)
    assert speed == pytest.approx(report["best"]["speed"], rel=1e-6)
    # margin at least min(20 mm, the tripod's own), clearances and torques inside the robot's
    want = min(20.0, own_plan.walk.feet.min_margin_mm)
    assert plan.walk.feet.min_margin_mm >= want
    safety = plan.robot.safety
    clear = plan.summary()["min_clearance_mm"]
    assert min(v for v in clear.values() if v is not None) >= safety.min_clearance_mm
    assert max(p["fraction_of_allowed"] for p in plan.summary()["peak_torque"].values()) <= 1.0
    firmware = tmp_path / "fw"
    assert main(["export", str(out / "tuned.yaml"), "-o", str(firmware), "--quiet"]) == 0
    assert main(["check", str(firmware), "--robot", str(PAPER_ROBOT)]) == 0


def test_tune_json_names_the_best_and_what_binds(tuned):
    out, report = tuned
    passing = [e for e in report["evaluations"] if e["feasible"]]
    assert len(report["evaluations"]) <= report["budget"] == 200
    assert max(e["speed"] for e in passing) == report["best"]["speed"]
    assert report["best"]["binding"].endswith(("acceleration", "speed"))
    assert report["binding"].startswith(report["best"]["binding"])
    assert all(e["binding"] for e in report["evaluations"])
    failed = {e["binding"] for e in report["evaluations"] if not e["feasible"]}
    assert "swing-foot ground clearance" in failed           # the edges the issue names
    assert any(b.startswith("reach of") for b in failed)
    spec = yaml.safe_load((out / "tuned.yaml").read_text())
    best = report["best"]["values"]
    assert spec["body"]["stride"] == {"x_mm": best["stride_mm"]}
    assert spec["swing"]["step_height_mm"] == best["step_height_mm"]
    assert spec["body"]["height_mm"] == best["body_height_mm"]
    assert spec["pattern"]["duty_factor"] == best["duty_factor"]
    png = (out / "tune.png").read_bytes()
    assert png.startswith(b"\x89PNG") and len(png) > 20_000


def _grid_point(args):
    path, stride, step = args
    try:
        speed, plan = exported(path)
    except HexaplanError:
        return None
    return speed, plan.walk.feet.min_margin_mm


@pytest.mark.slow
def test_no_grid_point_beats_the_tune_by_3_percent(tuned, tmp_path):
    """Stride 40-160 mm by 10, step height 15-40 mm by 5, the other keys as tuned."""
    out, report = tuned
    base = yaml.safe_load((out / "tuned.yaml").read_text())
    jobs = []
    for stride in range(40, 161, 10):
        for step in range(15, 41, 5):
            spec = json.loads(json.dumps(base))
            spec["body"]["stride"] = {"x_mm": float(stride)}
            spec["swing"]["step_height_mm"] = float(step)
            spec["robot"] = str(PAPER_ROBOT)
            path = out.parent / f"grid-{stride}-{step}.yaml"
            path.write_text(yaml.safe_dump(spec))
            jobs.append((path, stride, step))
    results = parallel_map(_grid_point, jobs)
    margin = report["min_stability_margin_mm"]
    speeds = [r[0] for r in results if r is not None and r[1] >= margin]
    assert len(speeds) >= 20                                   # the grid is not vacuous
    assert max(speeds) <= 1.03 * report["best"]["speed"], (max(speeds), report["best"])


def test_tuned_walk_passes_mujoco(tuned, tmp_path):
    from tests.test_simulate import _need_mujoco

    _need_mujoco()
    out, _ = tuned
    assert main(["simulate", str(out / "tuned.yaml"), "-o", str(tmp_path / "sim"),
                 "--quiet"]) == 0
    sim = json.loads((tmp_path / "sim" / "simulation.json").read_text())
    assert sim["passed"] is True
    p, s = sim["planned_travel"], sim["simulated_travel"]
    planned = np.hypot(p["x_mm"], p["y_mm"])
    assert planned > 1000                                   # 4 cycles of the tuned stride
    assert np.hypot(s["x_mm"] - p["x_mm"], s["y_mm"] - p["y_mm"]) <= 0.10 * planned
