"""planner: robot model, kinematics, IK, timing onto servo frames, servo-limit checks.

The second stage of hexaplan (it imports ``gaits`` only). Public API::

    walk = load_walk("examples/gaits/tripod.yaml")   # spec + robot + foot trajectories
    plan = plan_walk(walk)                           # IK, toppra timing, 20 ms frames, checks
    plan.frames.angles_rad                           # (n, 18) joint angles [rad]
    plan.summary()                                   # the figures of summary.json

Names are imported on first use, so ``import planner`` stays cheap.
"""

from gaits.lazy import lazy_exports

__all__ = ["Robot", "Leg", "Joint", "ServoModel", "load_robot", "build_robot",
           "Walk", "load_walk", "Plan", "LimitClamp", "plan_walk", "retime", "Frames",
           "Timing", "Binding", "CheckReport", "Violation", "check_frames",
           "quantisation_allowance", "FrameFile", "read_frames_csv", "trajectory_csv",
           "write_files", "fk_leg", "fk_body", "leg_to_body", "body_to_leg",
           "UnreachableTargetError", "TimingError", "ServoLimitError", "SolverError",
           "FrameDataError"]

__getattr__, __dir__ = lazy_exports(__name__, {
    "Robot": "robot", "Leg": "robot", "Joint": "robot", "ServoModel": "robot",
    "load_robot": "robot", "build_robot": "robot", "Walk": "walk", "load_walk": "walk",
    "Plan": "plan", "LimitClamp": "plan", "plan_walk": "plan", "retime": "plan",
    "Frames": "frames", "Timing": "timing", "Binding": "timing",
    "CheckReport": "servo_check", "Violation": "servo_check", "check_frames": "servo_check",
    "quantisation_allowance": "servo_check", "FrameFile": "frames_io",
    "read_frames_csv": "frames_io", "trajectory_csv": "frames_io", "write_files": "output",
    "fk_leg": "kinematics", "fk_body": "kinematics", "leg_to_body": "kinematics",
    "body_to_leg": "kinematics", "UnreachableTargetError": "errors",
    "TimingError": "errors", "ServoLimitError": "errors", "SolverError": "errors",
    "FrameDataError": "errors",
})
