"""``--target ros2``: the MCAP read back with mcap's reader and rosbags' own ROS 2 Humble
message types (none of hexaplan's code), for a walk, a library, a sequence and a robot
imported from a URDF whose joints have other names, signs and zeros."""

from __future__ import annotations

import io
import math
from pathlib import Path

import numpy as np
import pytest
import yaml
from conftest import EXAMPLES, PAPER_ROBOT, cli

pytest.importorskip("mcap_ros2")
pytest.importorskip("rosbags")
pytestmark = pytest.mark.slow

TRIPOD = EXAMPLES / "gaits" / "tripod.yaml"
PERIOD_NS = 20_000_000


def read_mcap(data: bytes) -> dict[str, list]:
    """topic -> [(schema name, log time ns, message)] decoded by rosbags' Humble types."""
    from mcap.reader import make_reader
    from rosbags.typesys import Stores, get_typestore

    store = get_typestore(Stores.ROS2_HUMBLE)
    out: dict[str, list] = {}
    for schema, channel, message in make_reader(io.BytesIO(data)).iter_messages():
        assert channel.message_encoding == "cdr"
        out.setdefault(channel.topic, []).append(
            (schema.name, message.log_time, store.deserialize_cdr(message.data, schema.name)))
    return out


def _ns(stamp) -> int:
    return int(stamp.sec) * 1_000_000_000 + int(stamp.nanosec)


def _check_messages(msgs: dict[str, list], names: list[str], angles: np.ndarray,
                    speeds: np.ndarray, rows: list[tuple[str, int, int]]) -> None:
    """Topics, types, names, the 20 ms grid and every position, against the plan."""
    traj = msgs["/joint_trajectory_controller/joint_trajectory"]
    states = msgs["/joint_states"]
    assert {s for s, _, _ in traj} == {"trajectory_msgs/msg/JointTrajectory"}
    assert {s for s, _, _ in states} == {"sensor_msgs/msg/JointState"}
    assert len(traj) == len(rows)                       # one trajectory a segment
    for (_, log_ns, msg), (_, first, frames) in zip(traj, rows, strict=True):
        assert list(msg.joint_names) == names
        assert log_ns == first * PERIOD_NS
        assert len(msg.points) == frames
        for k, point in enumerate(msg.points):
            assert _ns(point.time_from_start) == k * PERIOD_NS
            np.testing.assert_allclose(point.positions, angles[first + k], rtol=0, atol=1e-9)
            np.testing.assert_allclose(point.velocities, speeds[first + k], rtol=0, atol=1e-9)
        v = speeds[first:first + frames]
        if frames >= 3:                                   # central differences, by hand
            mid = (v[2] - v[0]) / 0.04
            np.testing.assert_allclose(msg.points[1].accelerations, mid, atol=1e-6)
    assert len(states) == angles.shape[0]
    for k, (_, log_ns, msg) in enumerate(states):
        assert log_ns == k * PERIOD_NS == _ns(msg.header.stamp)
        assert list(msg.name) == names
        np.testing.assert_allclose(msg.position, angles[k], rtol=0, atol=1e-9)


def test_a_walk_read_back_independently():
    from firmware_export.export import export_walk
    from planner.plan import plan_walk
    from planner.walk import load_walk

    export = export_walk(plan_walk(load_walk(TRIPOD)), ("ros2",))
    frames = export.plan.frames
    rows = [(r.name, r.first, r.frames) for r in export.table.segments]
    assert [r[0] for r in rows] == ["start:tripod", "loop:tripod", "stop:tripod"]
    msgs = read_mcap(export.files["tripod.mcap"])
    labels = [j.label for j in export.plan.robot.joints]
    _check_messages(msgs, labels, frames.angles_rad, frames.velocities_rad_s, rows)
    # each goal YAML is its segment's trajectory
    loop = yaml.safe_load(export.files["tripod.loop_tripod.goal.yaml"])["trajectory"]
    assert loop["joint_names"] == labels
    first, n = rows[1][1], rows[1][2]
    np.testing.assert_allclose([p["positions"] for p in loop["points"]],
                               frames.angles_rad[first:first + n], atol=1e-12)
    assert loop["points"][3]["time_from_start"] == {"sec": 0, "nanosec": 60_000_000}
    assert export.manifest["ros2"]["joint_names"] == labels


def _small_library(tmp_path: Path, robot: Path = PAPER_ROBOT) -> Path:
    path = tmp_path / "lib.yaml"
    path.write_text(
        f"name: small\nrobot: {robot}\n"
        "defaults: {pattern: {type: tripod}, body: {height_mm: 90.0}, cycle: {time_s: 1.2},"
        " swing: {step_height_mm: 25.0}}\nstand: {}\n"
        "moves:\n  slow: {body: {stride: {x_mm: 20.0}}}\n  fast: {body: {stride: {x_mm: 40.0}}}\n"
        "transitions: {pairs: [[slow, fast]]}\n"
        "sequences:\n  go: [{move: slow, cycles: 2}, {move: fast, cycles: 1}]\n")
    return path


def test_a_library_gives_one_trajectory_per_segment(tmp_path):
    from firmware_export.library_export import export_library
    from gaits.library.library_file import load_library
    from planner.library.library_paths import library_paths
    from planner.library.library_plan import time_library

    lib = time_library(library_paths(load_library(_small_library(tmp_path)), jobs=1), jobs=1)
    export = export_library(lib, ("ros2",), jobs=1)
    rows = [(r.name, r.first, r.frames) for r in export.table.segments]
    assert len(rows) == len(export.plan.segments) >= 6   # holds, starts, loops, stops, slow->fast
    assert "slow->fast" in {r[0] for r in rows}
    angles = np.concatenate([export.plan.segments[n].angles_rad for n, _, _ in rows])
    speeds = np.concatenate([export.plan.segments[n].velocities_rad_s for n, _, _ in rows])
    labels = [j.label for j in export.plan.robot.joints]
    _check_messages(read_mcap(export.files["small.mcap"]), labels, angles, speeds, rows)
    assert "small.slow_to_fast.goal.yaml" in export.files


def test_a_sequence_and_byte_identical_re_runs(tmp_path):
    lib = _small_library(tmp_path)
    outs = []
    for k in range(2):
        out = tmp_path / f"out{k}"
        done = cli("export", lib, "--sequence", "go", "-o", out, "--target", "ros2",
                   "--jobs", "1", "--no-cache")
        assert done.returncode == 0, done.stderr
        outs.append(out)
    files = sorted(p.name for p in outs[0].iterdir())
    assert files == sorted(p.name for p in outs[1].iterdir())
    for name in files:
        assert (outs[0] / name).read_bytes() == (outs[1] / name).read_bytes(), name
    msgs = read_mcap((outs[0] / "small_go.mcap").read_bytes())
    parts = [m for _, _, m in msgs["/joint_trajectory_controller/joint_trajectory"]]
    frames = sum(len(m.points) for m in parts)
    assert frames == len(msgs["/joint_states"])          # the parts tile the sequence
    assert len(parts) >= 4                               # hold, start, loops, stop, ...


def test_the_urdf_names_signs_and_zeros_of_an_imported_robot(tmp_path):
    pytest.importorskip("yourdfpy")
    from test_urdf import test_urdf

    src, robot_file = tmp_path / "bot.urdf", tmp_path / "bot.yaml"
    src.write_text(test_urdf())
    assert cli("import-urdf", src, "-o", robot_file, "--servo", "mg996r").returncode == 0
    spec = tmp_path / "tripod.yaml"
    spec.write_text(f"name: tripod\nrobot: {robot_file}\npattern: {{type: tripod}}\n"
                    "body: {stride: {x_mm: 20.0}}\ncycle: {time_s: 1.5, count: 2}\n"
                    "swing: {step_height_mm: 20.0}\n")
    from firmware_export.export import export_walk
    from planner.plan import plan_walk
    from planner.walk import load_walk

    export = export_walk(plan_walk(load_walk(spec)), ("ros2",))
    data = yaml.safe_load(robot_file.read_text())
    names, sign, offset = [], [], []
    for leg in ("LF", "LM", "LR", "RF", "RM", "RR"):
        for joint in ("coxa", "femur", "tibia"):
            m = data["legs"][leg]["joints"][joint]["urdf"]
            names.append(m["joint"])
            sign.append(m["sign"])
            offset.append(math.radians(m["offset_deg"]))
    assert names[:3] == ["lf_coxa_joint", "lf_femur_joint", "lf_tibia_joint"]
    assert set(sign) == {1, -1} and any(abs(o) > 0.1 for o in offset)
    frames = export.plan.frames
    angles = frames.angles_rad * np.array(sign) + np.array(offset)
    speeds = frames.velocities_rad_s * np.array(sign)
    rows = [(r.name, r.first, r.frames) for r in export.table.segments]
    _check_messages(read_mcap(export.files["tripod.mcap"]), names, angles, speeds, rows)
