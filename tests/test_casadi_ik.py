from pathlib import Path

import numpy as np
import pytest

from planner.errors import UnreachableTargetError
from planner.ik import casadi_ik, geometric_ik
from planner.ik.native_call import NativeFunction
from planner.model.kinematics import fk_leg
from tests.conftest import far_loop_path, loop_path, need, wide_robot
from tests.test_geometric_ik import paper_targets, random_reachable


def test_paper_points_fk_and_agreement(paper_robot):
    leg = paper_robot.leg("LF")
    t = paper_targets(leg.coxa_mm)
    res = casadi_ik.solve_sequence(t, leg)
    np.testing.assert_allclose(fk_leg(res.angles_rad, leg.links_mm), t, atol=1e-6)
    geo = geometric_ik.solve(t, leg)
    assert np.max(np.abs(res.angles_rad - geo.angles_rad)) <= 1e-9


def test_random_targets_agree_with_geometric(paper_robot):
    leg = paper_robot.leg("RF")
    _, t = random_reachable(leg, 1500, seed=3)
    res = casadi_ik.solve_independent(t, leg)
    np.testing.assert_allclose(fk_leg(res.angles_rad, leg.links_mm), t, atol=1e-6)
    geo = geometric_ik.solve(t, leg, chain=False)
    assert geo.ok.all()
    assert np.max(np.abs(res.angles_rad - geo.angles_rad)) <= 1e-9


def test_smooth_sequence_agrees_and_verifies(paper_robot):
    leg = paper_robot.leg("LR")
    t = loop_path()
    res = casadi_ik.solve_sequence(t, leg)
    assert res.residual_mm.max() <= 1e-6
    assert np.max(np.abs(res.angles_rad - geometric_ik.solve(t, leg).angles_rad)) <= 1e-9


@pytest.mark.parametrize("start_branch", [0, 1])
def test_sequence_keeps_its_knee_branch(start_branch):
    leg = wide_robot().leg("LF")
    path = far_loop_path()
    cands = geometric_ik.candidates(path, leg)
    res = casadi_ik.solve_sequence(path, leg, previous_rad=cands.angles_rad[0, start_branch])
    np.testing.assert_allclose(res.angles_rad, cands.angles_rad[:, start_branch], atol=1e-9)


def test_unreachable_raises_with_leg_and_frame(paper_robot):
    leg = paper_robot.leg("RR")
    t = np.array([[145.0, 0.0, -90.0]] * 5 + [[400.0, 0.0, -90.0]] + [[145.0, 0.0, -90.0]])
    with pytest.raises(UnreachableTargetError) as err:
        casadi_ik.solve_sequence(t, leg, sample_offset=100)
    assert (err.value.leg, err.value.sample, err.value.reason) == ("RR", 105, "too far")


def test_out_of_limits_raises(paper_robot):
    leg = paper_robot.leg("LF")
    with pytest.raises(UnreachableTargetError) as err:
        casadi_ik.solve_sequence([[145.0, 0.0, -90.0], [60.0, 110.0, -90.0]], leg)
    assert (err.value.sample, err.value.reason) == (1, "outside joint limits")


def test_nearest_option_lists_deviations_and_stays_in_limits(paper_robot):
    leg = paper_robot.leg("LF")
    t = np.array([[145.0, 0.0, -90.0], [400.0, 0.0, -90.0], [146.0, 0.0, -90.0]])
    res = casadi_ik.solve_sequence(t, leg, nearest=True)
    assert [f for f, _ in res.deviations] == [1]
    # No pose inside the limits comes closer than the reported one (dense grid search).
    axes = [np.linspace(lo, hi, 41) for lo, hi in zip(leg.lower_rad, leg.upper_rad, strict=True)]
    grid = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 3)
    best_grid = np.min(np.linalg.norm(fk_leg(grid, leg.links_mm) - t[1], axis=1))
    assert np.hypot(370, 90) - 207.66 <= res.deviations[0][1] <= best_grid + 1e-6
    assert np.all(res.angles_rad >= leg.lower_rad - 1e-9)
    assert np.all(res.angles_rad <= leg.upper_rad + 1e-9)
    assert res.residual_mm[2] <= 1e-6


def test_compiled_and_virtual_machine_agree(paper_robot, monkeypatch):
    """The compiled IK computes what CasADi's VM computes, and is really compiled."""
    import os

    monkeypatch.delenv("HEXAPLAN_NATIVE", raising=False)
    need(os.environ.get("CC", "cc"))  # the compiled IK needs a C compiler (CI installs gcc)
    casadi_ik._compiled.cache_clear()  # private helpers on purpose: compiled vs VM
    casadi_ik._library.cache_clear()
    leg = paper_robot.leg("LM")
    prm = casadi_ik._params(leg)
    s = np.linspace(0, 1, 16)
    t = np.stack([145 + 20 * np.cos(2 * np.pi * s), 30 * np.sin(2 * np.pi * s),
                  -90 + 0 * s], axis=1)
    tiles = np.tile(prm[:, None], (1, 16))
    vm = casadi_ik._newton(casadi_ik.ITERATIONS).mapaccum("vm_check", 16)
    direct = casadi_ik._compiled(True, casadi_ik.ITERATIONS, 16)
    assert isinstance(direct, NativeFunction), "the compiled library is not called directly"
    assert not vm.is_a("External")
    a = np.asarray(vm(np.zeros(3), t.T, tiles))
    c = np.empty((16, 3))
    direct.call_at(((np.zeros(3), 0), (np.ascontiguousarray(t), 0),
                    (np.ascontiguousarray(tiles.T), 0)), (c, 0))
    np.testing.assert_allclose(a, c.T, atol=1e-15)
    with pytest.raises(ValueError, match="C-contiguous float64"):    # a strided view
        direct.call_at(((np.zeros(3), 0), (t.T, 0), (tiles.T, 0)), (c, 0))
    with pytest.raises(ValueError, match="48 values from 3"):          # one row short
        direct.call_at(((np.zeros(3), 0), (np.ascontiguousarray(t), 3), (tiles.T.copy(), 0)),
                       (c, 0))
    monkeypatch.setenv("HEXAPLAN_NATIVE", "0")
    casadi_ik._compiled.cache_clear()
    casadi_ik._library.cache_clear()
    assert not isinstance(casadi_ik._compiled(True, casadi_ik.ITERATIONS, 16), NativeFunction)
    casadi_ik._compiled.cache_clear()
    casadi_ik._library.cache_clear()


def test_newton_path_answers_every_chunk_and_tail_without_fallback(paper_robot):
    """Across full chunks and a padded tail, every step comes from the fast (Newton) path
    on its own target, and agrees with the closed-form geometric IK."""
    leg = paper_robot.leg("RF")
    n = 2 * casadi_ik.CHUNK + casadi_ik.SMALL_CHUNK + 5   # two chunks, one small, a tail
    path = loop_path(n)
    seq = casadi_ik.solve_sequence(path, leg, np.zeros(3))
    geo = geometric_ik.solve(path, leg, np.zeros(3))
    assert seq.fallback_samples == ()
    np.testing.assert_allclose(seq.angles_rad, geo.angles_rad, atol=1e-9)
    ind = casadi_ik.solve_independent(path[::-1], leg)
    assert ind.fallback_samples == ()
    np.testing.assert_allclose(fk_leg(ind.angles_rad, leg.links_mm), path[::-1], atol=1e-6)


def test_a_damaged_cached_library_is_built_again(tmp_path):
    """A cached library that does not load (here: cut short) is rebuilt, not trusted.

    Each run is a fresh process: a library already loaded is never read again.
    """
    import os
    import subprocess
    import sys

    need(os.environ.get("CC", "cc"))  # the compiled IK needs a C compiler (CI installs gcc)
    script = (
        "import numpy as np\n"
        "from planner.ik import casadi_ik\n"
        "from planner.model.kinematics import fk_leg\n"
        "from planner.ik.native_call import NativeFunction\n"
        "from planner.model.robot import load_robot\n"
        "from tests.conftest import loop_path\n"
        "leg = load_robot('examples/robots/paper-hexapod.yaml').leg('LM')\n"
        "assert isinstance(casadi_ik._compiled(True, casadi_ik.ITERATIONS, 16),"
        " NativeFunction)\n"
        "path = loop_path(40)\n"
        "res = casadi_ik.solve_sequence(path, leg, np.zeros(3))\n"
        "assert res.fallback_samples == ()\n"
        "assert np.abs(fk_leg(res.angles_rad, leg.links_mm) - path).max() < 1e-6\n")
    env = {k: v for k, v in os.environ.items() if k != "HEXAPLAN_NATIVE"}
    env["HEXAPLAN_CACHE_DIR"] = str(tmp_path)
    root = Path(__file__).resolve().parents[1]

    def run() -> None:
        done = subprocess.run([sys.executable, "-c", script], cwd=root, env=env,
                              capture_output=True, text=True, timeout=300)
        assert done.returncode == 0, done.stderr[-2000:]

    run()
    libs = sorted(tmp_path.rglob("*.so"))
    assert libs, "the first run left no library in the cache"
    for lib in libs:  # a new, short file in its place (the old one stays whole for others)
        short = lib.with_suffix(".part")
        short.write_bytes(lib.read_bytes()[:100])
        short.replace(lib)
    run()
    assert all(lib.stat().st_size > 1000 for lib in libs)
