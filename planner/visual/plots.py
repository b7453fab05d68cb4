"""Plots of plans, comparisons and the paper's study (matplotlib, non-interactive).

Every function returns the image as bytes (PNG or GIF) so callers write files atomically.
"""

from __future__ import annotations

import io
from typing import TYPE_CHECKING

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import numpy.typing as npt  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402
from PIL import Image  # noqa: E402

from gaits.infra.errors import HexaplanError, option  # noqa: E402
from planner.model.kinematics import fk_body, knee_leg, leg_to_body, rot_z  # noqa: E402
from planner.model.robot import JOINT_NAMES, Robot  # noqa: E402
from planner.plan import Plan  # noqa: E402

if TYPE_CHECKING:
    from planner.library.sequence import SequencePlan

Array = npt.NDArray[np.float64]
DPI = 100
SIZE_IN = (12.0, 9.0)  # 1200 x 900 px


def figure_png(fig: Figure) -> bytes:
    """The figure as PNG bytes (no software tag: the same bytes on every run); closes it."""
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=DPI, metadata={"Software": None})
    plt.close(fig)
    return buf.getvalue()


def _grid(title: str) -> tuple[Figure, np.ndarray]:
    fig, axes = plt.subplots(3, 1, figsize=SIZE_IN, sharex=True, layout="constrained")
    fig.suptitle(title)
    return fig, axes


def joint_angles_png(plan: Plan) -> bytes:
    """Joint angles [deg] against time [s] with the joint limits, one panel per joint type."""
    f = plan.frames
    return _angles_png(plan.walk.robot, f.times_s, f.angles_rad, plan.walk.spec.name)


def joint_speed_png(plan: Plan) -> bytes:
    """Joint speed per frame [deg/s] against time [s] with the servo limit."""
    f = plan.frames
    return _speed_png(plan.walk.robot, f.times_s, f.angles_rad, f.period_s, plan.walk.spec.name)


def _angles_png(robot: Robot, times_s: Array, angles_rad: Array, title: str) -> bytes:
    fig, axes = _grid(f"{title}: joint angles")
    deg = np.degrees(angles_rad)
    for k, name in enumerate(JOINT_NAMES):
        ax = axes[k]
        for i, leg in enumerate(robot.legs):
            ax.plot(times_s, deg[:, 3 * i + k], label=leg.name, lw=1.2)
        joint = robot.legs[0].joints[k]
        for lim in (joint.lower_rad, joint.upper_rad):
            ax.axhline(np.degrees(lim), color="k", ls="--", lw=0.8)
        ax.set_ylabel(f"{name} angle [deg]")
        ax.legend(ncol=6, fontsize=8, loc="upper right")
    axes[-1].set_xlabel("time [s]")
    return figure_png(fig)


def _speed_png(robot: Robot, times_s: Array, angles_rad: Array, period_s: float,
               title: str) -> bytes:
    fig, axes = _grid(f"{title}: joint speed per {period_s * 1000:g} ms frame")
    speed = np.abs(np.diff(np.degrees(angles_rad), axis=0)) / period_s
    t = times_s[:-1]
    for k, name in enumerate(JOINT_NAMES):
        ax = axes[k]
        for i, leg in enumerate(robot.legs):
            ax.plot(t, speed[:, 3 * i + k], label=leg.name, lw=1.2)
        ax.axhline(np.degrees(robot.legs[0].joints[k].servo.max_speed_rad_s), color="r",
                   ls="--", lw=1.0, label="servo limit")
        ax.set_ylabel(f"{name} speed [deg/s]")
        ax.legend(ncol=7, fontsize=8, loc="upper right")
    axes[-1].set_xlabel("time [s]")
    return figure_png(fig)


def sequence_angles_png(seq: SequencePlan) -> bytes:
    """A sequence's joint angles [deg] against time [s] with the joint limits."""
    t = np.arange(seq.angles_rad.shape[0], dtype=np.float64) * seq.period_s
    return _angles_png(seq.robot, t, seq.angles_rad, seq.title)


def sequence_speed_png(seq: SequencePlan) -> bytes:
    """A sequence's joint speed per frame [deg/s] against time [s] with the servo limit."""
    t = np.arange(seq.angles_rad.shape[0], dtype=np.float64) * seq.period_s
    return _speed_png(seq.robot, t, seq.angles_rad, seq.period_s, seq.title)


def sequence_png(seq: SequencePlan) -> bytes:
    """Body speed [mm/s], feet on the ground and the body's path, segments marked."""
    from planner.library.segments import body_speed

    t = np.arange(seq.angles_rad.shape[0], dtype=np.float64) * seq.period_s
    fig, axes = plt.subplots(3, 1, figsize=SIZE_IN, layout="constrained")
    fig.suptitle(f"{seq.title}: body speed, feet down and path")
    pts = np.asarray(seq.feet_mm[0, :, :2])
    speed = body_speed(np.asarray(seq.body_pose), np.asarray(seq.end_pose), pts, seq.period_s)
    axes[0].plot(t, speed, lw=1.2)
    axes[0].set_ylabel("body speed [mm/s]")
    axes[1].step(t, seq.contact.sum(axis=1), where="post", lw=1.2)
    axes[1].set_ylabel("feet on the ground")
    for ax in axes[:2]:
        for _name, first, _count in seq.parts:
            ax.axvline(first * seq.period_s, color="0.8", lw=0.6)
        ax.set_xlabel("time [s]")
    axes[2].plot(seq.body_pose[:, 0], seq.body_pose[:, 1], lw=1.2)
    axes[2].set_aspect("equal", adjustable="datalim")
    axes[2].set_xlabel("x [mm] (first frame's walking frame)")
    axes[2].set_ylabel("y [mm]")
    return figure_png(fig)


def torque_png(plan: Plan) -> bytes:
    """Quasi-static joint torque [N m] against time [s] with the allowed torque."""
    robot, f = plan.walk.robot, plan.frames
    if plan.safety is None:
        raise ValueError("the plan has no safety report")
    fig, axes = _grid(f"{plan.walk.spec.name}: quasi-static joint torque")
    torque = np.abs(plan.safety.torque_nm)
    for k, name in enumerate(JOINT_NAMES):
        ax = axes[k]
        for i, leg in enumerate(robot.legs):
            ax.plot(f.times_s, torque[:, 3 * i + k], label=leg.name, lw=1.2)
        joint = robot.legs[0].joints[k]
        ax.axhline(joint.servo.stall_torque_nm * robot.safety.torque_safety_factor,
                   color="r", ls="--", lw=1.0, label="allowed (stall x safety factor)")
        ax.set_ylabel(f"{name} |torque| [N m]")
        ax.legend(ncol=4, fontsize=8, loc="upper right")
    axes[-1].set_xlabel("time [s]")
    return figure_png(fig)


def foot_paths_png(plan: Plan) -> bytes:
    """Foot paths of one cycle in the body frame: top view (x, y) and side view (x, z)."""
    walk = plan.walk
    feet = walk.feet.cycle.feet_mm
    fig, (top, side) = plt.subplots(1, 2, figsize=SIZE_IN, layout="constrained")
    fig.suptitle(f"{walk.spec.name}: foot paths over one cycle (body frame)")
    for i, leg in enumerate(walk.robot.legs):
        top.plot(feet[:, i, 0], feet[:, i, 1], label=leg.name)
        side.plot(feet[:, i, 0], feet[:, i, 2], label=leg.name)
        top.plot(*leg.mount_mm[:2], "ko", ms=3)
    top.set(xlabel="x [mm]", ylabel="y [mm]", title="top view", aspect="equal")
    side.set(xlabel="x [mm]", ylabel="z [mm]", title="side view (equal axes)")
    side.set_aspect("equal", adjustable="datalim")
    top.legend(fontsize=8)
    return figure_png(fig)


def stability_png(plan: Plan) -> bytes:
    """Static stability margin [mm] over the walk's gait phase."""
    walk = plan.walk
    fig, ax = plt.subplots(figsize=SIZE_IN, layout="constrained")
    for path in walk.feet.segments:  # start < 0 <= cycle < 1, stop from the last cycle
        ax.plot(path.phase, path.margin_mm, label=path.segment)
    ax.axhline(0.0, color="r", ls="--", lw=1.0)
    ax.set(xlabel="gait phase [cycles]", ylabel="stability margin [mm]",
           title=f"{walk.spec.name}: static stability margin (centre of mass to support edge)")
    ax.legend()
    return figure_png(fig)


def _stick(robot: Robot, angles_rad: Array) -> tuple[Array, Array]:
    """(6, 3, 3) hip, knee and foot per leg, body frame [mm]; (7, 3) body outline."""
    pts = np.empty((6, 3, 3))
    for i, leg in enumerate(robot.legs):
        q = angles_rad[3 * i:3 * i + 3]
        pts[i, 0] = leg.mount_mm
        pts[i, 1] = leg_to_body(knee_leg(q, leg.links_mm), leg)
        pts[i, 2] = fk_body(q[None, :], leg)[0]
    order = [robot.leg_names.index(n) for n in ("LF", "LM", "LR", "RR", "RM", "RF", "LF")]
    return pts, pts[order, 0]


def walk_gif(plan: Plan, instants: int = 60, fps: int = 10) -> bytes:
    """A stick-figure GIF of the walk, top and side views.

    One GIF image at each of ``instants`` evenly spaced servo frames.
    """
    walk, f = plan.walk, plan.frames
    robot = walk.robot
    idx = np.unique(np.linspace(0, f.times_s.shape[0] - 1, instants).round().astype(int))
    if idx.shape[0] < instants:  # fewer planned frames than asked: repeat none, say so
        raise HexaplanError(f"{option('gif_frames')}: got {instants}; expected at most the "
                            f"plan's {f.times_s.shape[0]} frames")
    pose = walk.feet.body_pose(f.phase[idx])
    fig, (top, side) = plt.subplots(1, 2, figsize=(10.0, 5.0), dpi=80, layout="constrained")
    span = np.ptp(pose[:, :2], axis=0).max() + 500.0
    centre = pose[:, :2].mean(axis=0)

    geom = walk.feet.geometry

    def world(points_body: Array, p: Array) -> Array:
        points = points_body @ geom.pose_rotation.T + geom.pose_offset_mm  # walking frame
        return points @ rot_z(p[2]).T + np.array([p[0], p[1], geom.height_mm])

    lim = (centre[0] - span / 2, centre[0] + span / 2)
    top.set(xlim=lim, ylim=(centre[1] - span / 2, centre[1] + span / 2), aspect="equal",
            xlabel="x [mm]", ylabel="y [mm]", title="top view (world)")
    side.set(xlim=lim, ylim=(-10, 200), xlabel="x [mm]", ylabel="z above ground [mm]",
             title="side view (world, equal axes)", aspect="equal")
    side.axhline(0, color="0.5")
    body_top, = top.plot([], [], "k-", lw=2)
    body_side, = side.plot([], [], "k-", lw=2)
    legs_top = [top.plot([], [], "o-", ms=3)[0] for _ in range(6)]
    legs_side = [side.plot([], [], "o-", ms=3)[0] for _ in range(6)]
    stamp = fig.suptitle(f"{walk.spec.name}: t = 0.00 s")  # reserves its space in the layout
    fig.canvas.draw()
    fig.set_layout_engine("none")
    stamp.set_text("")  # the background holds everything but the moving artists
    fig.canvas.draw()
    canvas = fig.canvas
    background = canvas.copy_from_bbox(fig.bbox)  # type: ignore[attr-defined]
    images = []
    for k in range(len(idx)):
        legs, body = _stick(robot, f.angles_rad[idx[k]])
        legs, body = world(legs, pose[k]), world(body, pose[k])
        body_top.set_data(body[:, 0], body[:, 1])
        body_side.set_data(body[:, 0], body[:, 2])
        for i in range(6):
            legs_top[i].set_data(legs[i, :, 0], legs[i, :, 1])
            legs_side[i].set_data(legs[i, :, 0], legs[i, :, 2])
        stamp.set_text(f"{walk.spec.name}: t = {f.times_s[idx[k]]:.2f} s")
        canvas.restore_region(background)  # type: ignore[attr-defined]
        for artist in (body_top, *legs_top):
            top.draw_artist(artist)
        for artist in (body_side, *legs_side):
            side.draw_artist(artist)
        fig.draw_artist(stamp)
        rgba = np.asarray(canvas.buffer_rgba())  # type: ignore[attr-defined]
        images.append(Image.fromarray(rgba[..., :3].copy()).quantize(colors=64))
    plt.close(fig)
    buf = io.BytesIO()
    images[0].save(buf, format="GIF", save_all=True, append_images=images[1:],
                   duration=round(1000 / fps), loop=0)
    return buf.getvalue()


def walk_plot_files(plan: Plan, gif_instants: int) -> dict[str, bytes]:
    """What ``hexaplan plot`` writes for a walk: five PNGs and ``walk.gif`` (0: no GIF)."""
    files = {"joint_angles.png": joint_angles_png(plan), "joint_speed.png": joint_speed_png(plan),
             "foot_paths.png": foot_paths_png(plan), "stability.png": stability_png(plan),
             "torque.png": torque_png(plan)}
    if gif_instants > 0:
        files["walk.gif"] = walk_gif(plan, gif_instants)
    return files


def sequence_plot_files(seq: SequencePlan) -> dict[str, bytes]:
    """What ``hexaplan plot`` writes for a sequence of a library."""
    return {"joint_angles.png": sequence_angles_png(seq),
            "joint_speed.png": sequence_speed_png(seq), "sequence.png": sequence_png(seq)}
