"""planner: robot model, kinematics, IK, timing onto servo frames, servo-limit checks.

The second stage of hexaplan (it imports ``gaits`` only). Public API::

    walk = load_walk("examples/gaits/tripod.yaml")   # spec + robot + foot trajectories
    plan = plan_walk(walk)                           # IK, toppra timing, 20 ms frames, checks
    plan.frames.angles_rad                           # (n, 18) joint angles [rad]
    plan.summary()                                   # the figures of summary.json
    paths = library_paths.library_paths(load_library("examples/library/moves.yaml"))
    lib = time_library(paths)                        # segments on whole 20 ms frames
    lib.segments["forward->turn_left"].angles_rad    # a transition's frames (n, 18) [rad]
    tour = sequence_plan(lib, "tour")                # a sequence as one continuous walk

Names are imported on first use, so ``import planner`` stays cheap.
"""

from typing import TYPE_CHECKING

from gaits.infra.lazy_exports import lazy_exports

_MODULES = {
    ".model.robot": ("Robot", "Leg", "Joint", "ServoModel", "load_robot", "build_robot",),
    ".walk": ("Walk", "load_walk",),
    ".plan": ("Plan", "LimitClamp", "plan_walk", "retime",),
    ".timing.servo_frames": ("Frames",),
    ".timing.parameterisation": ("Timing", "Binding",),
    ".checks.servo_limits": ("CheckReport", "Violation", "check_frames", "quantisation_allowance",
        "check_segments",),
    ".frames_io": ("FrameFile", "read_frames_csv", "trajectory_csv",),
    "gaits.infra.output_folder": ("write_files",),
    ".model.kinematics": ("fk_leg", "fk_body", "leg_to_body", "body_to_leg",),
    ".library.library_paths": ("LibraryPaths", "library_robot",),
    ".library.library_plan": ("LibraryPlan", "time_library",),
    ".library.segments": ("Segment", "junction_checks",),
    ".library.sequence": ("SequencePlan", "sequence_plan",),
    ".urdf.urdf_import": ("ImportedRobot", "import_urdf",),
    ".urdf.urdf_writer": ("urdf_text",),
    ".urdf.urdf_source": ("UrdfError",),
    ".errors": ("UnreachableTargetError", "TimingError", "ServoLimitError", "SolverError",
        "FrameDataError",),
}
if TYPE_CHECKING:  # what mypy and editors see; _MODULES serves the same names lazily
    from gaits.infra.output_folder import write_files

    from .checks.servo_limits import (
        CheckReport,
        Violation,
        check_frames,
        check_segments,
        quantisation_allowance,
    )
    from .errors import (
        FrameDataError,
        ServoLimitError,
        SolverError,
        TimingError,
        UnreachableTargetError,
    )
    from .frames_io import FrameFile, read_frames_csv, trajectory_csv
    from .library.library_paths import LibraryPaths, library_robot
    from .library.library_plan import LibraryPlan, time_library
    from .library.segments import Segment, junction_checks
    from .library.sequence import SequencePlan, sequence_plan
    from .model.kinematics import body_to_leg, fk_body, fk_leg, leg_to_body
    from .model.robot import Joint, Leg, Robot, ServoModel, build_robot, load_robot
    from .plan import LimitClamp, Plan, plan_walk, retime
    from .timing.parameterisation import Binding, Timing
    from .timing.servo_frames import Frames
    from .urdf.urdf_import import ImportedRobot, import_urdf
    from .urdf.urdf_source import UrdfError
    from .urdf.urdf_writer import urdf_text
    from .walk import Walk, load_walk

__all__ = [name for names in _MODULES.values() for name in names]
__getattr__, __dir__ = lazy_exports(__name__, _MODULES)
