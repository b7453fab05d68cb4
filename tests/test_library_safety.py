"""The safety checks on every path of a motion library: moves, transitions, holds,
sequences, the exported steps, and ``play`` (which sends nothing when they fail).

Oracles: capsule distances and ground heights computed here from the README's FK and a
plane fitted here through the planned ground feet; thresholds from both sides.
"""

from __future__ import annotations

import json
import math
import re
import subprocess
import sys
import time

import numpy as np
import pytest
import yaml
from conftest import EXAMPLES, PAPER_ROBOT, brute_segment_distance, paper_robot_data, readme_points

from firmware_export.bench.emulators import Ssc32Emulator
from firmware_export.cli.main import main
from gaits.infra.errors import HexaplanError
from planner.checks.check import ground_planes

LIBRARY = EXAMPLES / "library" / "moves.yaml"
#: Feet of the front and middle legs 18.7 mm apart, their legs crossing (both coxas
#: inside their limits): the stance of the crossing move.
CROSSING = {"LF": (79.6, 154.6), "LM": (67.5, 140.4), "LR": (-151.3, 126.3),
            "RF": (79.6, -154.6), "RM": (67.5, -140.4), "RR": (-151.3, -126.3)}


def _library(tmp_path, moves: dict, robot=PAPER_ROBOT, pairs=(), sequences=None,
             name="lib.yaml"):
    data = {"name": "lib", "robot": str(robot),
            "defaults": {"pattern": {"type": "tripod"}, "body": {"height_mm": 90.0},
                         "cycle": {"time_s": "fastest"},
                         "swing": {"step_height_mm": 30.0, "profile": "smooth"},
                         "require_static_stability": True},
            "stand": {}, "rest": {"height_mm": 55.0}, "moves": moves,
            "transitions": {"pairs": [list(p) for p in pairs], "blend_cycles": 1.0,
                            "max_blend_cycles": 3.0, "through_standing": False}}
    if sequences:
        data["sequences"] = sequences
    path = tmp_path / name
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return path


def _crossing_move():
    return {"body": {"stride": {"x_mm": 10.0}},
            "stance": {leg: {"x_mm": x, "y_mm": y} for leg, (x, y) in CROSSING.items()}}


def _line_of(path, key):
    """Line and column of ``moves.<key>`` in the YAML file (found here by text)."""
    for n, line in enumerate(path.read_text().splitlines(), 1):
        if line.strip().startswith(f"{key}:"):
            return n, line.index(key) + 1
    raise AssertionError(key)


@pytest.fixture(scope="module")
def crossing(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("crossing")
    return _library(tmp, {"forward": {"body": {"stride": {"x_mm": 60.0}}},
                          "crossing": _crossing_move()})


@pytest.mark.parametrize("command", ["validate", "plan", "export"])
def test_a_move_whose_legs_cross_is_refused_at_its_line(crossing, tmp_path, capsys, command):
    out = tmp_path / "out"
    args = [command, str(crossing)] + ([] if command == "validate" else ["-o", str(out)])
    assert main(args) == 2
    err = capsys.readouterr().err.strip()
    line, col = _line_of(crossing, "crossing")
    assert len(err.splitlines()) == 1, err
    assert err.startswith(f"hexaplan: error: {crossing}:{line}:{col}: moves.crossing: "
                          "clearance: L"), err
    assert "expected at least 5 mm (safety.min_clearance_mm)" in err
    assert not out.exists()


def test_the_crossing_legs_are_as_close_as_the_capsules_say(crossing):
    """The distance the check reports is the capsules', found here by brute force on the
    IK sample it names (FK written out as in the README)."""
    from gaits.library.library_file import load_library
    from planner.library.library_paths import library_robot
    from planner.library.move_paths import _move_paths
    from planner.reach_hint import walk_ik
    from planner.walk import Walk

    lib = load_library(crossing)
    robot = library_robot(lib)
    with pytest.raises(HexaplanError) as err:
        _move_paths(lib, robot, "crossing")
    m = re.search(r"(L\w) (\w+) - (L\w) (\w+) (-?[0-9.]+) mm apart at IK sample ([0-9.]+) "
                  r"\((\w+) segment\)", str(err.value))
    assert m, err.value
    from gaits.trajectory import foot_trajectory
    from planner.walk import geometry

    spec = lib.moves["crossing"]
    feet = foot_trajectory(geometry(spec, robot), spec.samples_per_cycle, True, "x")
    joints = walk_ik(Walk(spec, robot, feet))
    seg = getattr(joints, m.group(7))
    k, u = int(float(m.group(6))), float(m.group(6)) % 1
    q = seg.angles_rad[k] + (seg.angles_rad[min(k + 1, len(seg.angles_rad) - 1)]
                             - seg.angles_rad[k]) * u
    legs = {leg.name: (i, leg) for i, leg in enumerate(robot.legs)}
    links = ("coxa", "femur", "tibia")
    pts = {}
    for name in (m.group(1), m.group(3)):
        i, leg = legs[name]
        pts[name] = readme_points(q[3 * i:3 * i + 3], leg)
    a, b = links.index(m.group(2)), links.index(m.group(4))
    best = brute_segment_distance(pts[m.group(1)][a], pts[m.group(1)][a + 1], pts[m.group(3)][b],
                  pts[m.group(3)][b + 1])
    assert float(m.group(5)) == pytest.approx(best - 2 * robot.safety.link_radius_mm, abs=0.05)


def test_a_plan_without_the_plan_level_checks_is_still_refused_as_played(crossing, tmp_path):
    """A drive switch plans without the checks of its IK samples and timed segments: the
    export's checks of the segments as played still refuse the crossing move, at its key;
    and the planning cache never hands an unchecked entry to a plan that checks."""
    from firmware_export.library_export import export_library
    from gaits.infra.disk_cache import DiskCache
    from gaits.library.library_file import load_library
    from planner.library.library_paths import library_paths
    from planner.library.library_plan import time_library

    lib = load_library(crossing)
    cache = DiskCache(tmp_path / "cache")
    plan = time_library(library_paths(lib, jobs=1, cache=cache, safety=False), jobs=1,
                        cache=cache)                      # plans: nothing checked it yet
    assert "loop:crossing" in plan.segments
    with pytest.raises(HexaplanError) as err:
        export_library(plan, ("ssc32",), jobs=1)
    assert "moves.crossing: clearance: L" in str(err.value), err.value
    with pytest.raises(HexaplanError) as err:             # the same cache, checked now
        library_paths(lib, jobs=1, cache=cache)
    assert "moves.crossing: clearance: L" in str(err.value) and "IK sample" in str(err.value)


@pytest.mark.slow
def test_play_of_the_crossing_library_sends_nothing(crossing):
    with Ssc32Emulator() as emu:
        r = subprocess.run([sys.executable, "-m", "firmware_export.cli.main", "play",
                            str(crossing), "--port", emu.port, "--protocol", "ssc32",
                            "--moves", "crossing"], capture_output=True, text=True,
                           timeout=300)
        time.sleep(0.3)
        received = list(emu.commands)
    assert r.returncode == 2, r.stderr
    assert "moves.crossing: clearance: " in r.stderr and len(r.stderr.splitlines()) == 1
    assert received == []






def test_the_ground_is_the_plane_through_the_ground_feet():
    """Feet on the plane z = 0.1 x - 90 (body frame): up is its unit normal towards the
    body, and the body origin stands 90 / sqrt(1.01) mm above it; frames with two feet
    down take the nearest frame's plane; no frame with three feet off a line has none."""
    xy = np.array([[70, 150], [0, 160], [-70, 150], [70, -150], [0, -160], [-70, -150.0]])
    feet = np.concatenate([xy, (0.1 * xy[:, 0] - 90)[:, None]], axis=1)
    frames = np.repeat(feet[None], 3, axis=0)
    contact = np.array([[1, 1, 1, 1, 1, 1], [1, 0, 1, 0, 1, 0], [1, 1, 0, 0, 0, 0]], bool)
    up, offset = ground_planes(frames, contact)
    normal = np.array([-0.1, 0.0, 1.0]) / math.sqrt(1.01)
    for k in range(3):
        assert up[k] == pytest.approx(normal, abs=1e-12)
        assert offset[k] == pytest.approx(90 / math.sqrt(1.01), abs=1e-9)
    line = np.zeros((2, 6, 3))
    line[:, :, 0] = np.arange(6) * 10.0             # six feet on one line: no plane
    with pytest.raises(HexaplanError, match="three feet on the ground off one line"):
        ground_planes(line, np.ones((2, 6), bool))


@pytest.fixture(scope="module")
def forward_only(tmp_path_factory):
    """A library of one move (no transitions) planned with the default safety section."""
    tmp = tmp_path_factory.mktemp("fwd")
    lib = _library(tmp, {"forward": {"body": {"stride": {"x_mm": 60.0}}}})
    out = tmp / "plan"
    assert main(["plan", str(lib), "-o", str(out)]) == 0
    return lib, json.loads((out / "summary.json").read_text())


def test_every_segment_reports_its_clearances_and_torques(forward_only):
    _, summary = forward_only
    names = {s["name"] for s in summary["segments"]}
    assert {"hold:stand", "hold:rest", "start:forward", "loop:forward", "stop:forward",
            "sit_down", "stand_up"} <= names
    for seg in summary["segments"]:
        c = seg["min_clearance_mm"]
        assert {"LF-LM", "RM-RR", "LF-body", "RR-ground"} <= set(c), seg["name"]
        assert min(v for v in c.values() if v is not None) >= 5.0
        assert seg["peak_torque"]["fraction_of_allowed"] <= 1.0
    holds = [s for s in summary["segments"] if s["kind"] == "hold"]
    assert all(s["min_clearance_mm"]["LF-ground"] is None for s in holds)   # never swings


def test_a_loops_ground_clearance_is_its_swinging_feet_above_the_ground(forward_only):
    """Recomputed here: each frame's ground is the least-squares plane z = a x + b y + c
    through its planned ground feet, each foot's height its FK foot's distance above it,
    over the middle three fifths of each swing."""
    from gaits.library.library_file import load_library
    from planner.library.library_paths import library_paths
    from planner.library.library_plan import time_library

    lib_path, summary = forward_only
    plan = time_library(library_paths(load_library(lib_path)))
    seg = plan.segments["loop:forward"]
    robot = plan.robot
    q, feet, contact = (np.asarray(a) for a in (seg.angles_rad, seg.feet_mm, seg.contact))
    least = {leg.name: math.inf for leg in robot.legs}
    for i, leg in enumerate(robot.legs):
        runs, k = [], 0
        while k < len(contact):
            if contact[k, i]:
                k += 1
                continue
            end = k
            while end < len(contact) and not contact[end, i]:
                end += 1
            runs.append((k, end))
            k = end
        for lo, hi in runs:
            cut = math.ceil(0.2 * (hi - lo))
            for f in range(lo + cut, hi - cut):
                down = feet[f, contact[f]]
                a = np.column_stack([down[:, 0], down[:, 1], np.ones(len(down))])
                (ga, gb, gc), *_ = np.linalg.lstsq(a, down[:, 2], rcond=None)
                foot = readme_points(q[f, 3 * i:3 * i + 3], leg)[3]
                height = (foot[2] - ga * foot[0] - gb * foot[1] - gc) / math.sqrt(
                    1 + ga * ga + gb * gb)
                least[leg.name] = min(least[leg.name], height)
    reported = next(s for s in summary["segments"] if s["name"] == "loop:forward")
    for name, value in least.items():
        assert reported["min_clearance_mm"][f"{name}-ground"] == pytest.approx(value, abs=0.01)


def _robot_with(tmp_path, **changes):
    data = paper_robot_data()
    for key, value in changes.items():
        if key == "body_mass_kg":
            data[key] = value
        else:
            data.setdefault("safety", {})[key] = value
    path = tmp_path / "robot.yaml"
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return path


def test_the_clearance_minimum_holds_from_both_sides_on_a_library(forward_only, tmp_path,
                                                                  capsys):
    """The library's least clearance over every segment is where the check turns: 0.2 mm
    under it plans, 0.2 mm over it is refused at the move's (or pose's) line."""
    _, summary = forward_only
    least, where = min((v, s["name"]) for s in summary["segments"]
                       for v in s["min_clearance_mm"].values() if v is not None)
    moves = {"forward": {"body": {"stride": {"x_mm": 60.0}}}}
    for side in ("a", "b"):
        (tmp_path / side).mkdir()
    inside = _library(tmp_path, moves, _robot_with(
        tmp_path / "a", min_clearance_mm=round(least - 0.2, 3)), name="a.yaml")
    assert main(["plan", str(inside), "-o", str(tmp_path / "pa")]) == 0
    outside = _library(tmp_path, moves, _robot_with(
        tmp_path / "b", min_clearance_mm=round(least + 0.2, 3)), name="b.yaml")
    capsys.readouterr()
    assert main(["plan", str(outside), "-o", str(tmp_path / "pb")]) == 2
    err = capsys.readouterr().err
    assert "clearance: " in err and f"{outside}:" in err, (where, err)
    assert not (tmp_path / "pb").exists()


def test_the_torque_limit_holds_from_both_sides_on_a_library(forward_only, tmp_path, capsys):
    """The largest torque over every segment, as a share of the stall torque, is the
    factor at which the check turns: 0.5 % above it plans, 0.5 % below is refused."""
    _, summary = forward_only
    need = max(s["peak_torque"]["torque_nm"] for s in summary["segments"]) / 0.94
    moves = {"forward": {"body": {"stride": {"x_mm": 60.0}}}}
    for side, factor, code in (("a", need * 1.005, 0), ("b", need * 0.995, 2)):
        (tmp_path / side).mkdir()
        path = _library(tmp_path, moves, _robot_with(
            tmp_path / side, torque_safety_factor=round(factor, 4)), name=f"{side}.yaml")
        capsys.readouterr()
        assert main(["plan", str(path), "-o", str(tmp_path / f"p{side}")]) == code
        if code:
            err = capsys.readouterr().err
            assert re.search(r"torque: \w\w_\w+ needs [0-9.]+ N m at (frame|IK sample) \d+ "
                             r"\(\w+(:forward)? segment\)", err), err


def test_a_heavier_body_is_refused_on_a_library_naming_the_joint(tmp_path, capsys):
    heavy = _robot_with(tmp_path, body_mass_kg=3.0)
    lib = _library(tmp_path, {"forward": {"body": {"stride": {"x_mm": 60.0}}}}, heavy)
    assert main(["plan", str(lib), "-o", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert "torque: " in err and "_femur needs" in err and "safety.torque_safety_factor" in err


@pytest.mark.slow
def test_steps_rounded_below_the_clearance_are_not_exported_though_the_plan_passes(
        tmp_path, capsys):
    """The example library with a 25 mm wave step: its wave-to-forward transition plans
    with its swinging feet 5.7 mm above the ground, and its steps, rounded to the PIC18's
    4.6875 us, put one under the 5 mm minimum: the export leaves that pair unplanned, as a
    transition that cannot be timed is, with the figures; every other segment is exported
    and passes ``check``."""
    text = LIBRARY.read_text().replace("../robots/", f"{EXAMPLES / 'robots'}/").replace(
        "../envelopes/", f"{EXAMPLES / 'envelopes'}/")
    assert "swing: {step_height_mm: 30.0}" in text
    lib = tmp_path / "moves.yaml"
    lib.write_text(text.replace("swing: {step_height_mm: 30.0}", "swing: {step_height_mm: 25.0}"))
    assert main(["plan", str(lib), "-o", str(tmp_path / "plan")]) == 0
    planned = json.loads((tmp_path / "plan" / "summary.json").read_text())
    seg = next(s for s in planned["segments"] if s["name"] == "wave_forward->forward")
    assert min(v for v in seg["min_clearance_mm"].values() if v is not None) >= 5.0
    capsys.readouterr()
    out = tmp_path / "out"
    assert main(["export", str(lib), "-o", str(out)]) == 0
    manifest = json.loads((out / "manifest.json").read_text())
    names = [s["name"] for s in manifest["segments"]]
    assert "wave_forward->forward" not in names and "crab_right->wave_forward" in names
    why = next(u["reason"] for u in manifest["unplanned_pairs"]
               if (u["from"], u["to"]) == ("wave_forward", "forward"))
    assert re.match(r"clearance: \w\w swinging foot - ground [0-4]\.\d\d mm apart at frame "
                    r"\d+ \(wave_forward->forward segment\); expected at least 5 mm "
                    r"\(safety\.min_clearance_mm\) \(its steps rounded\)", why), why
    assert main(["check", str(out), "--robot", str(PAPER_ROBOT)]) == 0


def test_a_sequence_is_checked_as_the_chain_it_plays(tmp_path, capsys, monkeypatch):
    """Each segment passes, and so must their chain: a minimum raised after the library
    was planned (as if the chain broke it) is found by the sequence's own check, at the
    sequence's line."""
    from gaits.library.library_file import load_library
    from planner.library import sequence as seq_mod
    from planner.library.library_paths import library_paths
    from planner.library.library_plan import time_library

    lib_path = _library(tmp_path, {"forward": {"body": {"stride": {"x_mm": 60.0}}}},
                        sequences={"walk": [{"move": "forward", "cycles": 2}]})
    plan = time_library(library_paths(load_library(lib_path)))
    assert seq_mod.sequence_plan(plan, "walk").angles_rad.shape[0] > 0
    from dataclasses import replace

    strict = plan.paths.robot.safety.model_copy(update={"min_clearance_mm": 80.0})
    robot = replace(plan.paths.robot, safety=strict)
    strict_plan = replace(plan, paths=replace(plan.paths, robot=robot))
    with pytest.raises(HexaplanError) as err:
        seq_mod.sequence_plan(strict_plan, "walk")
    line, col = _line_of(lib_path, "walk")
    assert str(err.value).startswith(f"{lib_path}:{line}:{col}: sequences.walk: clearance: ")
