"""The physics check's verdict: every threshold a simulated walk breaks, one line each."""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

from gaits.spec import SimulationModel
from planner.model.robot import Robot

if TYPE_CHECKING:
    from planner.simulation.simulate import Playable, WalkMeter

__all__ = ["failures_of", "quasi_static_stall"]


def failures_of(limits: SimulationModel, planned: tuple[float, float, float],
              sim: tuple[float, float, float], meter: WalkMeter, robot: Robot) -> list[str]:
    """Every threshold the simulated walk breaks, one line each."""
    failures = []
    dist_plan = math.hypot(planned[0], planned[1])
    dist_err = math.hypot(sim[0] - planned[0], sim[1] - planned[1])
    if dist_plan >= limits.drift_mm:
        if dist_err > limits.travel_tolerance * dist_plan:
            failures.append(f"travel: simulated ({sim[0]:.1f}, {sim[1]:.1f}) mm vs planned "
                            f"({planned[0]:.1f}, {planned[1]:.1f}) mm, off by {dist_err:.1f} mm; "
                            f"expected within {limits.travel_tolerance * 100:g} %")
    elif math.hypot(sim[0], sim[1]) > limits.drift_mm:
        failures.append(f"drift: {math.hypot(sim[0], sim[1]):.1f} mm; expected under "
                        f"{limits.drift_mm:g} mm")
    if abs(planned[2]) >= 1.0 and abs(sim[2] - planned[2]) > limits.heading_tolerance * \
            abs(planned[2]):
        failures.append(f"heading: simulated {sim[2]:.2f} deg vs planned {planned[2]:.2f} deg; "
                        f"expected within {limits.heading_tolerance * 100:g} %")
    if meter.min_height * 1000 < limits.min_body_height_mm:
        failures.append(f"fall: body height {meter.min_height * 1000:.1f} mm; expected above "
                        f"{limits.min_body_height_mm:g} mm")
    tilt = math.degrees(max(meter.peak_roll, meter.peak_pitch))
    if tilt > limits.max_tilt_deg:
        failures.append(f"tilt: {tilt:.1f} deg; expected at most {limits.max_tilt_deg:g}")
    worst = int(np.argmax(meter.saturated))
    if meter.saturated[worst] > limits.max_saturated_s:
        failures.append(f"torque: {robot.joints[worst].label} at its torque limit for "
                        f"{meter.saturated[worst]:.2f} s; expected at most "
                        f"{limits.max_saturated_s:g} s")
    return failures


def quasi_static_stall(plan: Playable, robot: Robot) -> list[str]:
    """The plan's own quasi-static torques above stall: servos that sit at their limit.

    MuJoCo's position actuators may still carry such a walk (the load spreads over more
    feet than the planner's split assumes); a real servo held at stall sags or stalls, so
    the physics check does not pass it. Plans that carry no torque figures (a sequence)
    give nothing here.
    """
    peaks = plan.summary().get("peak_torque") if hasattr(plan, "summary") else None
    if not peaks:
        return []
    stall = {j.label: j.servo.stall_torque_nm for j in robot.joints}
    over = [(p["torque_nm"] / stall[lab], lab, p) for lab, p in peaks.items()
            if p["torque_nm"] > stall[lab]]
    if not over:
        return []
    share, lab, p = max(over)
    return [f"torque: {lab} needs {p['torque_nm']:.3f} N m quasi-statically at frame "
            f"{p['frame']}, {share * 100:.0f} % of its {stall[lab]:g} N m stall; expected at "
            "most its stall torque"]
