"""Motion libraries: transitions without stopping, the segment table, sequences.

The body's motion and the support polygon are measured from the frames alone, by forward
kinematics (stance feet are the feet on the ground plane; the body's motion between two
frames is the rigid motion that carries the common stance feet), never from the planner's
own bookkeeping. The segment table is read back through gcc and gpsim.
"""

from __future__ import annotations

import binascii
import dataclasses
import hashlib
import json
import math
import re
import shutil
import subprocess

import numpy as np
import pytest
from conftest import EXAMPLES, need
from scipy.spatial import ConvexHull

from firmware_export.cli.main import main
from gaits.library.library_file import load_library
from planner.library.library_paths import library_paths
from planner.library.library_plan import time_library
from planner.model.kinematics import fk_body

LIBRARY = EXAMPLES / "library" / "moves.yaml"
ROBOT = EXAMPLES / "robots" / "paper-hexapod.yaml"
GROUND_TOL_MM = 0.01  # a stance foot is on the ground to IK precision; a swing is above


@pytest.fixture(scope="session")
def all_pairs():
    """The example library with every ordered pair of its walking moves, planned."""
    lib = load_library(LIBRARY)
    moves = tuple(lib.moves)
    lib = dataclasses.replace(lib, pairs=tuple((a, b) for a in moves for b in moves if a != b))
    return time_library(library_paths(lib))


@pytest.fixture(scope="module")
def exported(tmp_path_factory):
    out = tmp_path_factory.mktemp("library") / "moves"
    assert main(["export", str(LIBRARY), "-o", str(out), "--target", "pic18",
                 "--target", "ssc32"]) == 0
    return out


def feet_of(angles, robot):
    """(n, 6, 3) body-frame feet by forward kinematics."""
    return np.stack([fk_body(angles[:, 3 * i:3 * i + 3], leg)
                     for i, leg in enumerate(robot.legs)], axis=1)


def rigid_2d(p, q):
    """Rotation angle and translation carrying points p (m, 2) onto q (m, 2) (Kabsch)."""
    pc, qc = p.mean(axis=0), q.mean(axis=0)
    h = (p - pc).T @ (q - qc)
    angle = math.atan2(h[0, 1] - h[1, 0], h[0, 0] + h[1, 1])
    c, s = math.cos(angle), math.sin(angle)
    r = np.array([[c, -s], [s, c]])
    return r, qc - r @ pc


def body_motion(angles, robot, period_s):
    """Per frame step: body speed [mm/s] (RMS over the first frame's feet) and the largest
    stance-foot misfit [mm] of the rigid fit, from FK alone.

    A step across a support switch (a tripod's groups trade places between two frames)
    has fewer than three feet down at both ends: its speed is NaN, and such steps are
    never two in a row.
    """
    feet = feet_of(angles, robot)
    z = feet[:, :, 2]
    down = z <= z.min(axis=1, keepdims=True) + GROUND_TOL_MM
    ref = feet[0, :, :2]
    speed, misfit = [], []
    for k in range(len(feet) - 1):
        both = down[k] & down[k + 1]
        if both.sum() < 3:
            speed.append(math.nan)
            misfit.append(0.0)
            continue
        # feet fixed in the world move in the body frame by the inverse body motion
        r, t = rigid_2d(feet[k + 1, both, :2], feet[k, both, :2])
        moved = ref @ r.T + t
        speed.append(math.sqrt(np.mean(np.sum((moved - ref) ** 2, axis=1))) / period_s)
        fit = feet[k + 1, both, :2] @ r.T + t - feet[k, both, :2]
        misfit.append(float(np.max(np.linalg.norm(fit, axis=1))))
    speed_a = np.array(speed)
    gap = np.isnan(speed_a)
    assert not np.any(gap[1:] & gap[:-1]), "two frame steps in a row without stance feet"
    return speed_a, np.array(misfit), feet, down


def support_margin(feet_xy, com_xy):
    """Signed distance [mm] from com to the edges of the feet's convex hull (+ inside)."""
    hull = ConvexHull(feet_xy)
    eq = hull.equations  # a x + b y + c <= 0 inside, (a, b) unit
    return float(-np.max(eq[:, :2] @ com_xy + eq[:, 2]))


def antiparallel(a, b):
    """Whether two twists point opposite ways (their blend passes through zero)."""
    cross = np.linalg.norm(np.cross(a, b))
    return cross < 1e-9 * (np.linalg.norm(a) * np.linalg.norm(b)) and float(a @ b) < 0


@pytest.mark.slow
def test_every_pair_of_the_example_library_is_planned_or_reported(all_pairs):
    moves = list(all_pairs.paths.moves)
    assert len(moves) == 9
    for a in moves:
        for b in moves:
            if a == b:
                continue
            planned = f"{a}->{b}" in all_pairs.segments
            reason = all_pairs.unplanned.get((a, b), "")
            assert planned != bool(reason), (a, b, reason)
    # every pair times within the servo limits; the safety checks refuse those whose
    # swinging feet pass too near the ground or ask a femur for too much torque (the
    # transitions into and out of the wave gait), each named with its figures
    for (a, b), why in all_pairs.unplanned.items():
        assert "wave_forward" in (a, b), (a, b, why)
        assert re.match(r"(clearance: \w\w swinging foot - ground [0-9.]+ mm apart|"
                        r"torque: \w\w_femur needs [0-9.]+ N m) at frame \d+ "
                        rf"\({a}->{b} segment\); expected at (least 5 mm|most 0.752 N m)",
                        why), why


@pytest.mark.slow
def test_walking_transitions_never_stop_and_stay_stable_by_fk(all_pairs):
    robot = all_pairs.robot
    period = robot.frame_period_s
    com = np.asarray(robot.center_of_mass_mm)[:2]
    lib = all_pairs.paths.library
    for spec in lib.moves.values():  # body frame = walking frame for these moves
        assert not np.any(spec.pose_rpy_rad) and not np.any(spec.pose_offset_mm)
    checked = 0
    for name, seg in all_pairs.segments.items():
        if seg.kind != "transition":
            continue
        a = all_pairs.segments[f"loop:{seg.source}"]
        b = all_pairs.segments[f"loop:{seg.target}"]
        # as the firmware plays it: A's last frames, the transition, B's first frames
        q = np.concatenate([a.angles_rad[-3:], seg.angles_rad, b.angles_rad[:3]])
        speed, misfit, feet, down = body_motion(q, robot, period)
        assert misfit.max() < 0.05, f"{name}: stance feet slip {misfit.max():.3f} mm"
        xa = lib.moves[seg.source].twist_per_cycle
        xb = lib.moves[seg.target].twist_per_cycle
        full = min(np.nanmin(speed[:3]), np.nanmin(speed[-3:]))
        slow = speed < 0.2 * full
        gap = np.isnan(speed)  # a support switch between slow steps is part of the dip
        slow[1:-1] |= gap[1:-1] & (slow[:-2] | slow[2:])
        if antiparallel(np.asarray(xa), np.asarray(xb)):
            # one dip through zero: a single run of slow steps, falling strictly to one
            # minimum and rising strictly again (no standing still, not even briefly)
            runs = np.flatnonzero(np.diff(np.concatenate([[0], slow.astype(int), [0]])))
            assert len(runs) == 2, f"{name}: the body slows down {len(runs) // 2} times"
            dip = speed[runs[0]:runs[1]]
            dip = dip[~np.isnan(dip)]
            k = int(np.argmin(dip))
            assert np.all(np.diff(dip[:k + 1]) < 0) and np.all(np.diff(dip[k:]) > 0), (
                f"{name}: the body's speed dips more than once: {np.round(dip, 2)}")
        else:
            assert not slow.any() and np.nanmin(speed) > 5.0, (
                f"{name}: body speed down to {np.nanmin(speed):.2f} mm/s")
        for k in range(len(q)):
            m = support_margin(feet[k, down[k], :2], com)
            assert m >= 0.0, f"{name}: frame {k}: centre of mass {-m:.2f} mm outside"
        checked += 1
    assert checked == 72 - len(all_pairs.unplanned)


@pytest.mark.slow
def test_transition_starts_on_the_loop_seam_and_lands_on_the_next(all_pairs):
    for name, seg in all_pairs.segments.items():
        if seg.kind != "transition":
            continue
        a = all_pairs.segments[f"loop:{seg.source}"].angles_rad
        b = all_pairs.segments[f"loop:{seg.target}"].angles_rad
        assert np.max(np.abs(seg.angles_rad[0] - a[0])) < 1e-6, name
        # its last frame, then B's first, steps like B's own last-to-first
        assert np.max(np.abs((b[0] - seg.angles_rad[-1]) - (b[0] - b[-1]))) < 0.01, name


@pytest.mark.slow
def test_library_export_and_every_junction_pass_check(exported, capsys):
    assert main(["check", str(exported), "--robot", str(ROBOT)]) == 0
    out = capsys.readouterr().out
    m = json.loads((exported / "manifest.json").read_text())
    junctions = sum(len([k for k in s["next_index"] if k != s["index"]])
                    for s in m["segments"])
    assert f"{len(m['segments'])} segments and {junctions} junctions" in out


@pytest.mark.slow
def test_check_finds_a_broken_junction(exported, tmp_path, capsys):
    m = json.loads((exported / "manifest.json").read_text())
    seg = next(s for s in m["segments"] if s["name"] == "forward->turn_left")
    data = bytearray((exported / "frames.bin").read_bytes())
    data[seg["first_frame"] * 18 + 1] += 12  # first frame of the transition, one servo
    bad = tmp_path / "bad"
    shutil.copytree(exported, bad)
    (bad / "frames.bin").write_bytes(bytes(data))
    # a consistent forgery (checksum and hash updated): only the junction check can tell
    m["checksum"]["value"] = f"0x{binascii.crc_hqx(bytes(data), 0xFFFF):04X}"
    m["files"]["frames.bin"] = hashlib.sha256(bytes(data)).hexdigest()
    (bad / "manifest.json").write_text(json.dumps(m))
    assert main(["check", str(bad), "--robot", str(ROBOT)]) == 1
    assert "loop:forward -> forward->turn_left" in capsys.readouterr().out


@pytest.mark.slow
def test_a_library_over_the_flash_budget_is_refused_with_the_figures(exported, tmp_path,
                                                                     capsys):
    m = json.loads((exported / "manifest.json").read_text())
    frames = m["frames"]
    links = sum(len(s["next_index"]) for s in m["segments"])
    need_bytes = frames * 18 + 2 * (7 * len(m["segments"]) + links)
    reserve = 65536 - need_bytes + 18  # one frame short
    out = tmp_path / "big"
    assert main(["export", str(LIBRARY), "-o", str(out), "--flash-reserve-bytes",
                 str(reserve)]) == 2
    err = capsys.readouterr().err
    assert f"the {frames}-frame table needs {need_bytes} bytes" in err
    assert f"expected at most {need_bytes - 18} bytes" in err
    assert not out.exists()


def test_segment_table_read_back_through_gcc_equals_the_manifest(exported, tmp_path):
    gcc = need("gcc")
    m = json.loads((exported / "manifest.json").read_text())
    keys = ("first", "count", "kind", "from", "to", "next_at", "next_count")
    prog = ['#include <stdio.h>', '#include "moves.h"', "int main(void) {",
            "  for (unsigned k = 0; k < HEXAPLAN_MOVES_SEGMENTS; k++) {"]
    prog += [f'    printf("%u ", (unsigned)moves_seg_{k}[k]);' for k in keys]
    prog += ['    for (unsigned j = 0; j < moves_seg_next_count[k]; j++)',
             '      printf("%u ", (unsigned)moves_seg_next[moves_seg_next_at[k] + j]);',
             '    printf("\\n");', "  }", "  return 0;", "}"]
    (tmp_path / "read.c").write_text("\n".join(prog) + "\n")
    subprocess.run([gcc, "-std=c99", "-Wall", "-Wextra", "-Werror", "-I", str(exported),
                    "-o", "read", "read.c"], cwd=tmp_path, check=True)
    rows = subprocess.run([str(tmp_path / "read")], capture_output=True, text=True,
                          check=True).stdout.splitlines()
    kinds = ["hold", "start", "loop", "transition", "stop", "pose"]
    assert len(rows) == len(m["segments"])
    for row, s in zip(rows, m["segments"], strict=True):
        v = [int(x) for x in row.split()]
        assert v[0] == s["first_frame"] and v[1] == s["frames"], s["name"]
        assert kinds[v[2]] == s["kind"]
        assert m["moves"][v[3]] == s["from"] and m["moves"][v[4]] == s["to"]
        assert v[7:] == s["next_index"]


def test_segment_table_read_back_through_gpsim_equals_the_manifest(exported, tmp_path):
    gpasm, gpsim = need("gpasm"), need("gpsim")
    m = json.loads((exported / "manifest.json").read_text())
    words = 7 * len(m["segments"]) + max(1, sum(len(s["next_index"]) for s in m["segments"]))
    (tmp_path / "moves.inc").write_bytes((exported / "moves.inc").read_bytes())
    asm = f"""
    list p=18f26k22
    #include <p18f26k22.inc>
    org 0
    clrf TRISB
    movlw low(moves_segments)
    movwf TBLPTRL
    movlw high(moves_segments)
    movwf TBLPTRH
    movlw upper(moves_segments)
    movwf TBLPTRU
    movlw low(D'{2 * words}')
    movwf 0x10
    movlw high(D'{2 * words}') + 1
    movwf 0x11
next_byte:
    tblrd*+
    movff TABLAT, LATB
    decfsz 0x10, f
    bra next_byte
    decfsz 0x11, f
    bra next_byte
done:
    bra done
    org 0x200
    #include "moves.inc"
    end
"""
    (tmp_path / "read.asm").write_text(asm)
    subprocess.run([gpasm, "-o", "read.hex", "read.asm"], cwd=tmp_path, check=True,
                   capture_output=True)
    (tmp_path / "run.stc").write_text("log on run.log\nlog w 0xf8a\nbreak c 200000\nrun\n"
                                      "quit\n")
    subprocess.run([gpsim, "-i", "-s", "read.cod", "-c", "run.stc"], cwd=tmp_path,
                   capture_output=True, text=True, timeout=600, check=True)
    log = (tmp_path / "run.log").read_text()
    written = [int(x, 16) for x in re.findall(r"Wrote: 0x([0-9A-Fa-f]+) to latb\(", log)]
    got = np.frombuffer(bytes(written[:2 * words]), dtype="<u2")
    rows = got[:7 * len(m["segments"])].reshape(-1, 7)
    nexts = got[7 * len(m["segments"]):]
    kinds = ["hold", "start", "loop", "transition", "stop", "pose"]
    for r, s in zip(rows, m["segments"], strict=True):
        assert (r[0], r[1]) == (s["first_frame"], s["frames"]), s["name"]
        assert kinds[r[2]] == s["kind"]
        assert m["moves"][r[3]] == s["from"] and m["moves"][r[4]] == s["to"]
        assert list(nexts[r[5]:r[5] + r[6]]) == s["next_index"]


@pytest.mark.slow
def test_bundled_sequence_walks_in_mujoco_within_five_percent(tmp_path):
    pytest.importorskip("mujoco")
    out = tmp_path / "sim"
    assert main(["simulate", str(LIBRARY), "--sequence", "tour", "-o", str(out)]) == 0
    d = json.loads((out / "simulation.json").read_text())
    p, s = d["planned_travel"], d["simulated_travel"]
    planned = math.hypot(p["x_mm"], p["y_mm"])
    assert planned > 400
    assert abs(math.hypot(s["x_mm"], s["y_mm"]) - planned) <= 0.05 * planned
    assert abs(s["heading_deg"] - p["heading_deg"]) <= 0.05 * abs(p["heading_deg"])


@pytest.mark.slow
def test_sequence_plan_checks_and_travels_as_its_moves_say(tmp_path, capsys):
    out = tmp_path / "tour"
    assert main(["plan", str(LIBRARY), "--sequence", "tour", "-o", str(out)]) == 0
    assert main(["check", str(out / "trajectory.csv"), "--robot", str(ROBOT)]) == 0
    s = json.loads((out / "summary.json").read_text())
    names = [g["name"] for g in s["segments"]]
    assert names[:4] == ["start:forward", "loop:forward", "loop:forward", "loop:forward"]
    assert "forward->turn_left" in names and names[-2:] == ["stop:wave_forward", "hold:stand"]
    # heading: the two turn_left loops turn 12 deg each, the transitions into and out of
    # the turn part of a stride each (at most three cycles of 12 deg)
    assert 24.0 < s["planned_travel"]["heading_deg"] < 24.0 + 2 * 3 * 12.0


def test_single_walk_export_has_start_loop_stop_segments(tmp_path):
    out = tmp_path / "tripod"
    assert main(["export", str(EXAMPLES / "gaits" / "tripod.yaml"), "-o", str(out)]) == 0
    m = json.loads((out / "manifest.json").read_text())
    rows = {s["name"]: s for s in m["segments"]}
    assert list(rows) == ["start:tripod", "loop:tripod", "stop:tripod"]
    assert rows["start:tripod"]["first_frame"] == 0
    assert rows["loop:tripod"]["first_frame"] == m["loop_start_frame"]
    assert rows["loop:tripod"]["frames"] == m["loop_end_frame"] - m["loop_start_frame"] + 1
    assert rows["loop:tripod"]["next"] == ["loop:tripod", "stop:tripod"]
    stop = rows["stop:tripod"]
    assert stop["first_frame"] + stop["frames"] == m["frames"]
    assert "HEXAPLAN_TRIPOD_SEG_LOOP_TRIPOD 1u" in (out / "tripod.h").read_text()


@pytest.mark.slow
def test_one_or_two_worker_processes_write_the_same_bytes(tmp_path):
    outs = []
    for jobs in ("1", "2"):
        out = tmp_path / f"jobs{jobs}"
        assert main(["export", str(LIBRARY), "-o", str(out), "--jobs", jobs,
                     "--target", "pic18", "--target", "maestro"]) == 0
        outs.append(out)
    names = sorted(p.name for p in outs[0].iterdir())
    assert names == sorted(p.name for p in outs[1].iterdir())
    for name in names:
        assert (outs[0] / name).read_bytes() == (outs[1] / name).read_bytes(), name


@pytest.mark.slow
def test_pose_blends_have_finite_toppra_sets_at_every_limit_share():
    """A pose blend starts and ends with every joint at rest (q' ~ 1e-7): toppra's sets
    must stay finite there for any share of the limits (they were NaN for some shares
    while the path-acceleration cap was 1e9)."""
    import planner.timing.path_profile as pp

    paths = library_paths(load_library(EXAMPLES / "library" / "moves.yaml"), jobs=1)
    poses = {n: b for n, b in paths.blends.items() if b.kind == "pose"}
    assert set(poses) == {"sit_down", "stand_up"}
    for name, blend in poses.items():
        seg = blend.joints
        spline = pp.Spline(seg.phase, seg.angles_rad, bc_type="natural")
        grid = np.asarray(seg.phase)[(seg.phase >= 0) & (seg.phase <= blend.path.length)]
        for share in np.linspace(0.3, 1.0, 36):
            inst = pp.toppra_instance(spline, grid, paths.robot, float(share))
            sets = inst.compute_controllable_sets(0.0, 0.0)
            assert np.isfinite(sets).all(), (name, share)


def test_generated_library_for_the_scale_benchmark_is_valid_at_ten_times(tmp_path):
    """``bench scale`` plans 90 generated moves (above the old 64-move cap): one ring, or
    ten disjoint copies of the nine-move ring."""
    from firmware_export.bench.bench_scale import generated_library

    robot = (EXAMPLES / "robots" / "paper-hexapod.yaml").resolve()
    for ring, next_of in ((None, lambda i: (i + 1) % 90),
                          (9, lambda i: 9 * (i // 9) + (i + 1) % 9)):
        path = tmp_path / f"gen-{ring}.yaml"
        path.write_text(generated_library(90, robot, ring))
        lib = load_library(path)
        assert len(lib.moves) == 90 and len(lib.pairs) == 90
        names = list(lib.moves)
        assert lib.pairs == tuple((names[i], names[next_of(i)]) for i in range(90))
        strides = re.findall(r"stride: (\{[^}]*\})", path.read_text())
        assert len(strides) == 90 and len(set(strides)) == 90     # every move walks differently
    one = re.findall(r"stride: (\{[^}]*\})", generated_library(9, robot))
    assert one == re.findall(r"stride: (\{[^}]*\})", generated_library(9, robot, 9))
    with pytest.raises(ValueError, match="whole number"):
        generated_library(91, robot, 9)


@pytest.mark.slow
def test_retiming_some_moves_lends_the_rest_and_equals_a_fresh_plan():
    """Re-timing two moves with ``reuse`` gives the bytes a fresh plan gives, and leaves
    every segment that touches neither move exactly as it was."""
    lib = load_library(EXAMPLES / "library" / "moves.yaml")
    paths = library_paths(lib, jobs=1)
    first = time_library(paths, 0.9, jobs=1)
    starts = dict(first.start_shares, forward=0.8, turn_left=0.85)
    lent = time_library(paths, 0.9, jobs=1, shares=starts, reuse=first)
    fresh = time_library(paths, 0.9, jobs=1, shares=starts)
    assert list(lent.segments) == list(fresh.segments)
    assert lent.unplanned == fresh.unplanned and lent.move_shares == fresh.move_shares
    for name, seg in fresh.segments.items():
        assert lent.segments[name].angles_rad.tobytes() == seg.angles_rad.tobytes(), name
        assert lent.segments[name].next == seg.next, name
    touched = {n for n, s in first.segments.items() if {"forward", "turn_left"} & {s.source,
                                                                               s.target}}
    assert "loop:forward" in touched and "forward->turn_left" in touched
    for name, seg in first.segments.items():
        if name not in touched:
            assert lent.segments[name].angles_rad.tobytes() == seg.angles_rad.tobytes(), name
    assert lent.segments["loop:forward"].frames > first.segments["loop:forward"].frames


@pytest.mark.parametrize("height_mm", [89.5, 86.2, 84.0])
def test_a_move_standing_a_little_lower_than_stand_plans(tmp_path, height_mm):
    """The pose blend from stand to a move's own standing pose a few mm lower (the joints
    move at most 0.05 rad) once came out "not controllable" in toppra; it plans, and every
    frame of it is within the servo limits."""
    from planner.checks.servo_limits import check_frames

    lib = tmp_path / "low.yaml"
    lib.write_text(f"name: low\nrobot: {EXAMPLES / 'robots' / 'paper-hexapod.yaml'}\n"
                   "defaults: {pattern: {type: tripod, duty_factor: 0.5}, swing: "
                   "{step_height_mm: 20.7}}\nstand: {}\nmoves:\n"
                   f"  fwd: {{body: {{stride: {{x_mm: 96.55}}, height_mm: {height_mm}}}, "
                   "cycle: {time_s: 1.1}}\n")
    plan = time_library(library_paths(load_library(lib)))
    for name in ("start:fwd", "stop:fwd"):
        seg = plan.segments[name]
        assert check_frames(seg.angles_rad, plan.paths.robot).ok, name


def test_a_plan_cut_to_some_segments_keeps_their_links_among_them(all_pairs):
    """A drive switch exports a cut of its library's plan: each kept segment keeps the
    successors it had among the kept ones, the rest as they were timed."""
    from gaits.infra.errors import HexaplanError
    from planner.library.library_plan import only_segments

    a, b = next(iter(all_pairs.paths.library.pairs))
    keep = ("hold:stand", f"loop:{a}", f"loop:{b}", f"stop:{b}", f"{a}->{b}")
    cut = only_segments(all_pairs, keep)
    assert set(cut.segments) == set(keep)
    assert list(cut.segments) == [n for n in all_pairs.segments if n in keep]   # table order
    assert set(cut.segments[f"loop:{a}"].next) == {f"loop:{a}", f"{a}->{b}"}
    assert cut.segments[f"{a}->{b}"].next == (f"loop:{b}",)
    assert cut.segments[f"stop:{b}"].next == ("hold:stand",)
    assert cut.segments[f"loop:{b}"].frames == all_pairs.segments[f"loop:{b}"].frames
    np.testing.assert_array_equal(cut.segments[f"{a}->{b}"].angles_rad,
                                  all_pairs.segments[f"{a}->{b}"].angles_rad)
    with pytest.raises(HexaplanError, match="no segment 'start:nowhere'"):
        only_segments(all_pairs, ("hold:stand", "start:nowhere"))
