"""ROS 2 messages of a planned export, written as MCAP (``pip install 'hexaplan[ros2]'``).

The one module on ``mcap`` and ``mcap-ros2-support``, which need no ROS install. It writes
``trajectory_msgs/msg/JointTrajectory`` on :data:`TRAJECTORY_TOPIC` (one message a
segment, at the segment's start on the export's timeline, its points every frame period
from ``time_from_start`` 0; header stamp 0: "start on arrival", as ros2_control takes it)
and ``sensor_msgs/msg/JointState`` on :data:`STATE_TOPIC` at every frame, for playback in
RViz. The schemas are the ROS 2 message definitions (Humble), with their dependencies;
CDR-encoded, uncompressed chunks, so the same export gives the same bytes.
"""

from __future__ import annotations

import io
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from gaits.infra.errors import HexaplanError

__all__ = ["RosSegment", "mcap_bytes", "goal_document", "TRAJECTORY_TOPIC", "STATE_TOPIC",
           "TRAJECTORY_TYPE", "STATE_TYPE"]

TRAJECTORY_TOPIC = "/joint_trajectory_controller/joint_trajectory"
STATE_TOPIC = "/joint_states"
TRAJECTORY_TYPE = "trajectory_msgs/msg/JointTrajectory"
STATE_TYPE = "sensor_msgs/msg/JointState"
_SEPARATOR = "=" * 80
_TIME = "int32 sec\nuint32 nanosec\n"
_HEADER = "builtin_interfaces/Time stamp\nstring frame_id\n"
_TRAJECTORY = "\n".join([
    "std_msgs/Header header", "string[] joint_names",
    "trajectory_msgs/JointTrajectoryPoint[] points", _SEPARATOR,
    "MSG: std_msgs/Header", _HEADER + _SEPARATOR,
    "MSG: builtin_interfaces/Time", _TIME + _SEPARATOR,
    "MSG: trajectory_msgs/JointTrajectoryPoint",
    "float64[] positions", "float64[] velocities", "float64[] accelerations",
    "float64[] effort", "builtin_interfaces/Duration time_from_start", _SEPARATOR,
    "MSG: builtin_interfaces/Duration", _TIME])
_STATE = "\n".join([
    "std_msgs/Header header", "string[] name", "float64[] position", "float64[] velocity",
    "float64[] effort", _SEPARATOR,
    "MSG: std_msgs/Header", _HEADER + _SEPARATOR,
    "MSG: builtin_interfaces/Time", _TIME])

Array = npt.NDArray[np.float64]


@dataclass(frozen=True)
class RosSegment:
    """One segment's trajectory in the URDF's joints.

    Attributes:
        name: the segment's name (``loop:tripod``).
        first: its first frame on the export's timeline.
        positions: (n, 18) [rad]; velocities (n, 18) [rad/s]; accelerations (n, 18)
            [rad/s²]; joints in ``joint_names`` order.
    """

    name: str
    first: int
    positions: Array
    velocities: Array
    accelerations: Array


def _stamp(ns: int) -> dict[str, int]:
    return {"sec": ns // 1_000_000_000, "nanosec": ns % 1_000_000_000}


def _trajectory(names: Sequence[str], seg: RosSegment, period_ns: int) -> dict[str, object]:
    points = [{"positions": seg.positions[k].tolist(), "velocities": seg.velocities[k].tolist(),
               "accelerations": seg.accelerations[k].tolist(), "effort": [],
               "time_from_start": _stamp(k * period_ns)}
              for k in range(seg.positions.shape[0])]
    return {"header": {"stamp": _stamp(0), "frame_id": ""}, "joint_names": list(names),
            "points": points}


def goal_document(names: Sequence[str], seg: RosSegment, period_ns: int) -> dict[str, object]:
    """A ``control_msgs/action/FollowJointTrajectory`` goal of one segment (plain data)."""
    traj = _trajectory(names, seg, period_ns)
    traj.pop("header")
    return {"trajectory": traj}


def mcap_bytes(names: Sequence[str], segments: Sequence[RosSegment], states: Array,
               rates: Array, period_ns: int) -> bytes:
    """The MCAP: a JointTrajectory a segment, a JointState a frame.

    ``states``, ``rates``: (n, 18) positions [rad] and velocities [rad/s] of every frame
    on the timeline, joints in ``names`` order.
    """
    try:
        from mcap.writer import CompressionType
        from mcap_ros2.writer import Writer
    except ImportError as err:
        raise HexaplanError("the ros2 target needs mcap and mcap-ros2-support: pip install "
                            "'hexaplan[ros2]'") from err
    buf = io.BytesIO()
    writer = Writer(buf, compression=CompressionType.NONE)
    trajectory = writer.register_msgdef(TRAJECTORY_TYPE, _TRAJECTORY)
    state = writer.register_msgdef(STATE_TYPE, _STATE)
    starts = {seg.first: [] for seg in segments}  # type: dict[int, list[RosSegment]]
    for seg in segments:
        starts[seg.first].append(seg)
    for k in range(states.shape[0]):
        t = k * period_ns
        for seg in starts.get(k, ()):
            writer.write_message(TRAJECTORY_TOPIC, trajectory,
                                 _trajectory(names, seg, period_ns), log_time=t,
                                 publish_time=t)
        writer.write_message(STATE_TOPIC, state, {
            "header": {"stamp": _stamp(t), "frame_id": ""}, "name": list(names),
            "position": states[k].tolist(), "velocity": rates[k].tolist(), "effort": []},
            log_time=t, publish_time=t, sequence=k)
    writer.finish()
    return buf.getvalue()
