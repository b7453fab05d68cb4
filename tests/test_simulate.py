import json
import os
import subprocess
import sys
from dataclasses import replace

import numpy as np
import pytest

from firmware_export.cli.main import main
from firmware_export.export import export_walk
from planner.plan import plan_walk
from planner.walk import load_walk
from tests.conftest import EXAMPLES, PAPER_ROBOT, paper_robot_data, robot_from_data


def _need_mujoco():
    """MuJoCo as hexaplan imports it (a broken OpenGL back-end leaves physics working)."""
    from planner.simulation.mujoco_model import SimulationUnavailable, load_mujoco

    try:
        mujoco = load_mujoco()
    except SimulationUnavailable:
        if os.environ.get("CI"):
            pytest.fail("mujoco is required in CI (make test installs hexaplan[sim])")
        pytest.skip("mujoco not installed (pip install 'hexaplan[sim]')")
    return mujoco


def run(spec_path, robot=None, lenient=False, **spec_changes):
    from planner.simulation.simulate import simulate

    walk = load_walk(spec_path)
    if robot is not None or spec_changes:
        from gaits.trajectory import foot_trajectory
        from planner.walk import Walk, geometry

        spec = replace(walk.spec, **spec_changes)
        rob = robot or walk.robot
        walk = Walk(spec, rob, foot_trajectory(geometry(spec, rob), spec.samples_per_cycle))
    plan = plan_walk(walk, nearest=lenient)  # lenient: safety findings listed, not raised
    export = export_walk(plan)
    return simulate(export.plan, export.quantised.angles_rad)


def test_model_follows_the_documented_conventions(paper_robot):
    mujoco = _need_mujoco()
    from planner.model.kinematics import fk_body
    from planner.simulation.mujoco_model import robot_model

    model = robot_model(paper_robot)
    data = mujoco.MjData(model)
    rng = np.random.default_rng(0)
    for _ in range(5):
        q = rng.uniform(paper_robot.lower_rad, paper_robot.upper_rad)
        data.qpos[7:] = q
        mujoco.mj_kinematics(model, data)
        for i, leg in enumerate(paper_robot.legs):
            site = data.site(f"{leg.name}_foot").xpos * 1000
            np.testing.assert_allclose(site, fk_body(q[None, 3 * i:3 * i + 3], leg)[0],
                                       atol=1e-6)


@pytest.mark.slow
@pytest.mark.parametrize("name", ["tripod", "wave"])
def test_walks_travel_as_planned(name):
    _need_mujoco()
    r = run(EXAMPLES / "gaits" / f"{name}.yaml")
    assert r.ok, r.failures
    planned = np.hypot(*r.planned[:2])
    assert planned > 100
    assert np.hypot(r.simulated[0] - r.planned[0], r.simulated[1] - r.planned[1]) \
        <= 0.10 * planned
    assert r.min_body_height_mm > 30


def test_turn_on_the_spot_turns_as_planned():
    _need_mujoco()
    r = run(EXAMPLES / "gaits" / "turn-on-the-spot.yaml")
    assert r.ok, r.failures
    assert abs(r.planned[2]) > 30
    assert abs(r.simulated[2] - r.planned[2]) <= 0.10 * abs(r.planned[2])
    assert np.hypot(*r.simulated[:2]) < 20


def test_dragging_feet_fail_the_travel_check():
    _need_mujoco()
    # Zero step height breaks the swing-foot ground clearance: planned leniently.
    r = run(EXAMPLES / "gaits" / "tripod.yaml", lenient=True, step_height_mm=0.0)
    assert not r.ok
    assert any(f.startswith("travel:") for f in r.failures)
    assert np.hypot(*r.simulated[:2]) < 0.5 * np.hypot(*r.planned[:2])


@pytest.mark.slow
def test_weak_servos_fail_the_torque_check():
    _need_mujoco()
    data = paper_robot_data()
    data["servo"]["stall_torque_nm"] = 0.05
    r = run(EXAMPLES / "gaits" / "tripod.yaml", robot=robot_from_data(data, PAPER_ROBOT),
            lenient=True)  # the quasi-static torque check would refuse it first
    assert any(f.startswith("torque:") for f in r.failures)
    assert max(r.saturated_s.values()) > 0.5


@pytest.mark.parametrize(("stall_nm", "fails"), [(0.66, True), (0.68, False)])
def test_servos_held_at_stall_fail_the_torque_check(stall_nm, fails):
    """The tripod's middle femurs need 0.671 N m quasi-statically: with a 0.66 N m stall they
    sit past it (MuJoCo's actuators may still carry the walk; a servo would not), at 0.68 N m
    they do not. Both planned leniently (safety factor 1)."""
    _need_mujoco()
    data = paper_robot_data()
    data["servo"]["stall_torque_nm"] = stall_nm
    data.setdefault("safety", {})["torque_safety_factor"] = 1.0
    r = run(EXAMPLES / "gaits" / "tripod.yaml", robot=robot_from_data(data, PAPER_ROBOT),
            lenient=True)
    stall = [f for f in r.failures if "quasi-statically" in f]
    assert bool(stall) == fails, r.failures
    if fails:
        assert "LM_femur needs 0.67" in stall[0] or "RM_femur needs 0.67" in stall[0]


@pytest.mark.slow
def test_cli_exit_codes_and_report(tmp_path, capsys):
    _need_mujoco()
    assert main(["simulate", str(EXAMPLES / "gaits" / "wave.yaml"), "-o", str(tmp_path)]) == 0
    data = json.loads((tmp_path / "simulation.json").read_text())
    assert data["passed"] and set(data["slip_per_stance_mm"]) == {"LF", "LM", "LR", "RF",
                                                                  "RM", "RR"}
    spec = tmp_path / "drag.yaml"
    spec.write_text((EXAMPLES / "gaits" / "tripod.yaml").read_text().replace(
        "step_height_mm: 30.0", "step_height_mm: 0.0").replace(
        "../robots/", str(EXAMPLES / "robots") + "/"))
    assert main(["simulate", str(spec)]) == 2  # the swing-foot clearance refuses it
    assert "clearance:" in capsys.readouterr().err
    assert main(["simulate", str(spec), "--nearest-reachable"]) == 1
    assert "FAILED travel" in capsys.readouterr().out


@pytest.mark.slow
def test_render_gif_or_clear_skip_message(tmp_path):
    _need_mujoco()
    env = dict(os.environ)
    code = ("import sys; from firmware_export.cli.main import main; "
            f"sys.exit(main(['simulate', r'{EXAMPLES / 'gaits' / 'wave.yaml'}', '-o', "
            f"r'{tmp_path}', '--render']))")
    # A backend that does not work here: the check still runs and says why no GIF.
    env["MUJOCO_GL"] = "osmesa"
    env["PYOPENGL_PLATFORM"] = "osmesa"
    other = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True,
                           text=True)
    assert other.returncode == 0, other.stderr
    if "rendering skipped" in other.stdout:
        assert "rendering skipped: no offscreen OpenGL" in other.stdout
        assert not (tmp_path / "simulation.gif").exists()
    env["MUJOCO_GL"] = "no-such-backend"
    bad = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True)
    assert bad.returncode == 2 and "MuJoCo could not start" in bad.stderr
    assert "Traceback" not in bad.stderr
    env.pop("MUJOCO_GL")
    env.pop("PYOPENGL_PLATFORM")
    good = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True)
    assert good.returncode == 0, good.stderr
    if "rendering skipped" in good.stdout:
        if os.environ.get("CI"):
            pytest.fail("offscreen rendering must work in CI: " + good.stdout)
        pytest.skip("no offscreen OpenGL here")
    from PIL import Image

    with Image.open(tmp_path / "simulation.gif") as gif:
        assert gif.n_frames > 10


def test_model_name_is_data_not_markup(tmp_path):
    """The robot's name goes into the model through MjSpec, never spliced into XML."""
    _need_mujoco()
    from planner.simulation.mujoco_model import robot_spec

    data = paper_robot_data()
    data["name"] = "a.b-c_d"
    spec = robot_spec(robot_from_data(data))
    assert spec.modelname == "a.b-c_d"
    assert 'model="a.b-c_d"' in spec.to_xml()
