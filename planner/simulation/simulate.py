"""Physics check in MuJoCo: play the exported, quantised frames and measure the walk.

MuJoCo is reached through :mod:`planner.simulation.mujoco_model` (the optional ``hexaplan[sim]``
extra). The
commands are the frames decoded from the exported steps, one per frame period, held
between frames as a servo holds its last pulse; the robot first settles on the first
frame's pose.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Any, Protocol

import numpy as np
import numpy.typing as npt

from gaits.spec import SimulationModel
from planner.model.kinematics import yaw_roll_pitch
from planner.model.robot import Robot
from planner.simulation.mujoco_model import (
    SimSettings,
    gl_problem,
    load_mujoco,
    robot_model,
)
from planner.simulation.sim_checks import failures_of, quasi_static_stall

Array = npt.NDArray[np.float64]
#: The share of its stall torque at which a servo counts as saturated: it cannot hold its
#: position against more (a servo near stall sags; at exactly stall it stalls).
SATURATED = 0.95


@dataclass(frozen=True)
class SimReport:
    """What the simulated walk did.

    Attributes:
        planned: (x_mm, y_mm, heading_deg) travel of the plan.
        simulated: the same measured in the simulation.
        min_body_height_mm: lowest body height during playback: the body frame's origin
            (the hip plane) above the floor, which stands ``foot_radius_mm`` above the
            planned height (the model's feet are spheres around the planned foot points),
            less the sag of its joints.
        planned_height_mm: the planned body height.
        foot_radius_mm: the model's foot sphere radius.
        peak_roll_deg, peak_pitch_deg: largest |roll| and |pitch|.
        slip_mm: leg -> mean horizontal foot travel per stance while loaded [mm].
        saturated_s: actuator -> time at its torque limit [s].
        peak_torque_fraction: actuator -> peak |torque| / stall torque.
        failures: the checks that failed (empty: the gait passes).
    """

    planned: tuple[float, float, float]
    simulated: tuple[float, float, float]
    min_body_height_mm: float
    peak_roll_deg: float
    peak_pitch_deg: float
    slip_mm: Mapping[str, float]
    saturated_s: Mapping[str, float]
    peak_torque_fraction: Mapping[str, float]
    failures: tuple[str, ...] = field(default=())
    planned_height_mm: float = 0.0
    foot_radius_mm: float = 0.0

    @property
    def ok(self) -> bool:
        """Every check passed."""
        return not self.failures

    def as_dict(self) -> dict[str, Any]:
        """Plain data for ``simulation.json``."""
        r = 6
        return {
            "planned_travel": _travel(self.planned),
            "simulated_travel": _travel(self.simulated),
            "min_body_height_mm": round(self.min_body_height_mm, r),
            "planned_body_height_mm": round(self.planned_height_mm, r),
            "foot_radius_mm": round(self.foot_radius_mm, r),
            "peak_roll_deg": round(self.peak_roll_deg, r),
            "peak_pitch_deg": round(self.peak_pitch_deg, r),
            "slip_per_stance_mm": {k: round(v, r) for k, v in self.slip_mm.items()},
            "saturated_s": {k: round(v, r) for k, v in self.saturated_s.items()},
            "peak_torque_fraction": {k: round(v, r) for k, v in self.peak_torque_fraction.items()},
            "failures": list(self.failures),
            "passed": self.ok,
        }


def _travel(t: tuple[float, float, float]) -> dict[str, float]:
    return {"x_mm": round(float(t[0]), 6), "y_mm": round(float(t[1]), 6),
            "heading_deg": round(float(t[2]), 6)}


class Playable(Protocol):
    """What a physics check needs of a planned walk.

    A :class:`~planner.plan.Plan` or a :class:`~planner.library.sequence.SequencePlan`.
    """

    @property
    def robot(self) -> Robot: ...
    @property
    def period_s(self) -> float: ...
    @property
    def height_mm(self) -> float: ...
    @property
    def thresholds(self) -> SimulationModel: ...
    def planned_travel(self) -> tuple[float, float, float]: ...
    def stances_per_leg(self) -> npt.NDArray[np.int64]: ...


def thresholds_of(plan: Playable) -> SimulationModel:
    """The spec's pass/fail thresholds (defaults where it gives none)."""
    return plan.thresholds


FrameHook = Callable[[Any, Any, int], None]


class WalkMeter:
    """What one simulated walk measures, updated after every physics step.

    Attributes (SI units, as MuJoCo gives them): ``saturated`` (18,) seconds at the
    torque limit, ``peak_torque`` (18,) N m, ``slip`` (6,) m of horizontal foot travel
    while loaded, lowest body height (m) and peak roll and pitch (rad).
    """

    def __init__(self, mujoco: Any, model: Any, data: Any, robot: Robot) -> None:
        self.mujoco, self.model, self.dt = mujoco, model, model.opt.timestep
        geom, site = mujoco.mjtObj.mjOBJ_GEOM, mujoco.mjtObj.mjOBJ_SITE
        self.floor = mujoco.mj_name2id(model, geom, "floor")
        self.feet = [mujoco.mj_name2id(model, geom, f"{leg.name}_foot") for leg in robot.legs]
        self.sites = [mujoco.mj_name2id(model, site, f"{leg.name}_foot") for leg in robot.legs]
        self.stall = np.array([j.servo.stall_torque_nm for j in robot.joints])
        self.saturated = np.zeros(18)
        self.peak_torque = np.zeros(18)
        self.slip = np.zeros(6)
        self.was_loaded = np.zeros(6, dtype=bool)
        self.last_xy = self._feet_xy(data)
        self.min_height, self.peak_roll, self.peak_pitch = math.inf, 0.0, 0.0
        self._force = np.zeros(6)

    def _feet_xy(self, data: Any) -> Array:
        return np.array([data.site_xpos[s][:2] for s in self.sites])

    def _loaded(self, data: Any) -> npt.NDArray[np.bool_]:
        """Feet pressing on the floor with more than 0.5 N."""
        loaded = np.zeros(6, dtype=bool)
        for c in range(data.ncon):
            con = data.contact[c]
            pair = {con.geom1, con.geom2}
            if self.floor not in pair:
                continue
            for i, g in enumerate(self.feet):
                if g in pair:
                    self.mujoco.mj_contactForce(self.model, data, c, self._force)
                    loaded[i] |= self._force[0] > 0.5
        return loaded

    def step(self, data: Any) -> None:
        """Account for the physics step just taken."""
        tau = np.abs(data.actuator_force)
        self.peak_torque = np.maximum(self.peak_torque, tau)
        self.saturated += (tau >= SATURATED * self.stall) * self.dt
        loaded = self._loaded(data)
        xy = self._feet_xy(data)
        moved = np.linalg.norm(xy - self.last_xy, axis=1)
        self.slip += np.where(loaded & self.was_loaded, moved, 0.0)
        self.was_loaded, self.last_xy = loaded, xy
        _yaw, roll, pitch = yaw_roll_pitch(data.qpos[3:7])
        self.min_height = min(self.min_height, float(data.qpos[2]))
        self.peak_roll = max(self.peak_roll, abs(roll))
        self.peak_pitch = max(self.peak_pitch, abs(pitch))


def _travel_since(data: Any, start_pos: Array, start_yaw: float) -> tuple[float, float, float]:
    """(x_mm, y_mm, heading_deg) moved since the start, in the start's heading frame."""
    yaw_end = yaw_roll_pitch(data.qpos[3:7])[0]
    d = data.qpos[:3] - start_pos
    cy, sy = math.cos(start_yaw), math.sin(start_yaw)
    turn = math.atan2(math.sin(yaw_end - start_yaw), math.cos(yaw_end - start_yaw))
    return (float(cy * d[0] + sy * d[1]) * 1000, float(-sy * d[0] + cy * d[1]) * 1000,
            math.degrees(turn))


def simulate(plan: Playable, commands_rad: npt.ArrayLike, thresholds: SimulationModel | None = None,
             settings: SimSettings | None = None, settle_s: float = 1.0,
             on_frame: FrameHook | None = None) -> SimReport:
    """Play (n, 18) joint commands [rad], one per frame period, and check the walk.

    Args:
        plan: the plan the commands came from (robot, frame period, planned travel).
        commands_rad: (n, 18) commands decoded from the exported steps.
        thresholds: pass/fail limits.
        settings: physics settings.
        settle_s: time on the first command before playback [s].
        on_frame: called as ``on_frame(model, data, k)`` after each frame ``k``.
    """
    mujoco = load_mujoco()
    limits = thresholds or thresholds_of(plan)
    robot = plan.robot
    cmd = np.asarray(commands_rad, dtype=float)
    height = plan.height_mm
    settings = settings or SimSettings()
    model = robot_model(robot, settings, height + 5.0)
    data = mujoco.MjData(model)
    data.qpos[7:] = cmd[0]
    data.ctrl[:] = cmd[0]
    mujoco.mj_forward(model, data)
    dt = model.opt.timestep
    per_frame = max(1, round(plan.period_s / dt))
    for _ in range(round(settle_s / dt)):
        mujoco.mj_step(model, data)
    start_pos = data.qpos[:3].copy()
    start_yaw = yaw_roll_pitch(data.qpos[3:7])[0]
    meter = WalkMeter(mujoco, model, data, robot)
    for k in range(cmd.shape[0]):
        data.ctrl[:] = cmd[k]
        for _ in range(per_frame):
            mujoco.mj_step(model, data)
            meter.step(data)
        if on_frame is not None:
            on_frame(model, data, k)
    sim = _travel_since(data, start_pos, start_yaw)
    planned = plan.planned_travel()
    stances = plan.stances_per_leg()  # from the plan's contact schedule, not contact flicker
    labels = [j.label for j in robot.joints]
    return SimReport(
        planned=planned, simulated=sim, min_body_height_mm=meter.min_height * 1000,
        peak_roll_deg=math.degrees(meter.peak_roll),
        peak_pitch_deg=math.degrees(meter.peak_pitch),
        slip_mm=MappingProxyType({leg.name: float(meter.slip[i] * 1000 / max(int(stances[i]), 1))
                                  for i, leg in enumerate(robot.legs)}),
        saturated_s=MappingProxyType({lab: float(v) for lab, v in
                                      zip(labels, meter.saturated, strict=True)}),
        peak_torque_fraction=MappingProxyType({lab: float(v) for lab, v in zip(
            labels, meter.peak_torque / meter.stall, strict=True)}),
        failures=tuple(failures_of(limits, planned, sim, meter, robot)
                       + quasi_static_stall(plan, robot)),
        planned_height_mm=height, foot_radius_mm=settings.foot_radius_mm)


def _renderer_or_reason(mujoco: Any, model: Any, size: tuple[int, int]) -> tuple[Any, str]:
    if gl_problem():
        return None, (f"rendering skipped: no offscreen OpenGL ({gl_problem()}); set "
                      "MUJOCO_GL to egl or osmesa and install PyOpenGL and Mesa")
    try:
        return mujoco.Renderer(model, size[0], size[1]), ""
    except Exception as err:  # noqa: BLE001 - any GL failure means "no rendering here"
        first = str(err).splitlines()[0] if str(err) else "failed"
        return None, (f"rendering skipped: no offscreen OpenGL ({type(err).__name__}: {first});"
                      " set MUJOCO_GL to egl or osmesa and install PyOpenGL and Mesa")


def render_gif(plan: Playable, commands_rad: npt.ArrayLike, every: int = 5,
               size: tuple[int, int] = (320, 480)) -> tuple[bytes | None, str]:
    """Render the simulated walk to a GIF, one image every ``every`` frames.

    Needs an offscreen OpenGL (``MUJOCO_GL=egl``, the default here, or ``osmesa``) and
    PyOpenGL. Returns (GIF bytes, message); the bytes are None, and the message says why,
    when rendering is not available.
    """
    import io

    from PIL import Image

    mujoco = load_mujoco()
    probe = robot_model(plan.robot)
    renderer, reason = _renderer_or_reason(mujoco, probe, size)
    if renderer is None:
        return None, reason
    renderer.close()
    images: list[Image.Image] = []
    state: dict[str, Any] = {}
    camera = mujoco.MjvCamera()
    camera.distance, camera.elevation, camera.azimuth = 0.9, -25.0, 135.0

    def grab(model: Any, data: Any, k: int) -> None:
        if k % every:
            return
        if "renderer" not in state:
            state["renderer"] = mujoco.Renderer(model, size[0], size[1])
        camera.lookat[:] = data.qpos[:3]
        state["renderer"].update_scene(data, camera=camera)
        images.append(Image.fromarray(state["renderer"].render()))

    try:
        simulate(plan, commands_rad, on_frame=grab)
    finally:
        if "renderer" in state:
            state["renderer"].close()
    buf = io.BytesIO()
    images[0].save(buf, format="GIF", save_all=True, append_images=images[1:],
                   duration=round(1000 * plan.period_s * every), loop=0)
    return buf.getvalue(), f"rendered {len(images)} images, one every {every} frames"
