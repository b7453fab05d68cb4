"""The gait spec: YAML -> validated, resolved :class:`GaitSpec`.

See ``examples/gaits/*.yaml`` and ``hexaplan schema`` for the format. Lengths are mm,
angles degrees and times seconds in YAML; the resolved spec holds mm and radians.
"""

from __future__ import annotations

import math
from collections.abc import Iterator, Mapping
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from types import MappingProxyType
from typing import Annotated, Any, Literal

import numpy as np
import numpy.typing as npt
from pydantic import Field, model_validator

from gaits.infra.errors import HexaplanError, SourceLocation, SpecError
from gaits.infra.fields import LEG_NAMES, LegName, Name, StrictModel, number, read_only, whole
from gaits.infra.validation import validate
from gaits.infra.yaml_source import YamlDocument, read_yaml, referenced_file
from gaits.patterns import BUILT_IN, Pattern, built_in
from gaits.swing import PROFILES, Profile
from gaits.tune_section import TuneModel

#: Longest cycle [s] and most cycles a spec may ask for.
MAX_CYCLE_S = 60.0
MAX_CYCLES = 1000
Fraction01 = Annotated[float, number(0.0, 1.0, lo_open=True)]


class PatternModel(StrictModel):
    """``type``: tripod, tetrapod, ripple, wave or custom; custom needs ``phases``."""

    type: Literal["tripod", "tetrapod", "ripple", "wave", "custom"]
    duty_factor: Annotated[float, Field(gt=0, lt=1, allow_inf_nan=False)] | None = None
    phases: dict[LegName, Annotated[float, Field(ge=0, lt=1, allow_inf_nan=False)]] | None = None

    @model_validator(mode="after")
    def _custom(self) -> PatternModel:
        if self.type == "custom":
            if self.phases is None or self.duty_factor is None:
                raise ValueError("a custom pattern to give both phases and duty_factor")
            missing = [leg for leg in LEG_NAMES if leg not in self.phases]
            if missing:
                raise ValueError(f"a phase for every leg (missing: {missing[0]})")
        elif self.phases is not None:
            raise ValueError(f"phases only with type custom (the {self.type} sets its own)")
        return self


class VelocityModel(StrictModel):
    """Body velocity in the walking frame (mm/s, deg/s)."""

    x_mm_s: Annotated[float, number(-2000, 2000)] = 0.0
    y_mm_s: Annotated[float, number(-2000, 2000)] = 0.0
    yaw_deg_s: Annotated[float, number(-360, 360)] = 0.0


class StrideModel(StrictModel):
    """Body motion per cycle in the walking frame (mm, deg)."""

    x_mm: Annotated[float, number(-1000, 1000)] = 0.0
    y_mm: Annotated[float, number(-1000, 1000)] = 0.0
    yaw_deg: Annotated[float, number(-180, 180)] = 0.0


class PoseModel(StrictModel):
    """Body pose offsets: ``R = Rz(yaw) Ry(pitch) Rx(roll)``, pitch positive nose down."""

    roll_deg: Annotated[float, number(-30, 30)] = 0.0
    pitch_deg: Annotated[float, number(-30, 30)] = 0.0
    yaw_deg: Annotated[float, number(-45, 45)] = 0.0
    x_mm: Annotated[float, number(-500, 500)] = 0.0
    y_mm: Annotated[float, number(-500, 500)] = 0.0
    z_mm: Annotated[float, number(-500, 500)] = 0.0


class BodyModel(StrictModel):
    """Body motion: ``velocity`` (needs a fixed cycle time) or ``stride`` per cycle."""

    velocity: VelocityModel | None = None
    stride: StrideModel | None = None
    height_mm: Annotated[float, number(1, 2000)] | None = None
    pose: PoseModel = PoseModel()

    @model_validator(mode="after")
    def _one_motion(self) -> BodyModel:
        if (self.velocity is None) == (self.stride is None):
            raise ValueError("exactly one of velocity or stride")
        return self


class StanceFoot(StrictModel):
    """A neutral foot: ``x_mm``/``y_mm`` or ``radius_mm``/``angle_deg`` (body frame)."""

    x_mm: Annotated[float, number(-3000, 3000)] | None = None
    y_mm: Annotated[float, number(-3000, 3000)] | None = None
    radius_mm: Annotated[float, number(1, 3000)] | None = None
    angle_deg: Annotated[float, number(-360, 360)] | None = None

    @model_validator(mode="after")
    def _form(self) -> StanceFoot:
        cart = self.x_mm is not None and self.y_mm is not None
        polar = self.radius_mm is not None and self.angle_deg is not None
        mixed = (self.x_mm is None) != (self.y_mm is None) or \
            (self.radius_mm is None) != (self.angle_deg is None)
        if cart == polar or mixed:
            raise ValueError("either x_mm and y_mm, or radius_mm and angle_deg")
        return self


class CycleModel(StrictModel):
    """``time_s``: seconds (0.02 to 60) or ``fastest``; ``count`` 1 to 1000 cycles.

    ``transition_pace``: the share of every servo's speed and acceleration limit the start
    and stop transitions may use (1: as fast as the servos allow; lower: gentler, for a
    slow fixed cycle).
    """

    time_s: Annotated[float, number(0.02, MAX_CYCLE_S)] | Literal["fastest"]
    count: Annotated[int, whole(1, MAX_CYCLES)] = 1
    start_from_standing: bool = True
    end_standing: bool = True
    samples: Annotated[int, whole(24, 20000)] = 240
    transition_pace: Annotated[float, number(0.05, 1.0)] = 1.0


class SwingModel(StrictModel):
    """Swing apex height above the ground (mm) and the swing curve."""

    step_height_mm: Annotated[float, number(0, 500)]
    profile: Literal["smooth", "cycloid"] = "smooth"


class SimulationModel(StrictModel):
    """Pass/fail thresholds of ``hexaplan simulate`` (all optional).

    Attributes:
        travel_tolerance: allowed |simulated - planned| travel as a fraction of planned.
        heading_tolerance: the same for the heading change (turns).
        drift_mm: allowed travel when the plan moves less than this (turn on the spot).
        min_body_height_mm: the body below this height above the floor is a fall.
        max_tilt_deg: largest roll or pitch.
        max_saturated_s: longest total time any actuator may sit at its torque limit.
    """

    travel_tolerance: Fraction01 = 0.10
    heading_tolerance: Fraction01 = 0.10
    drift_mm: Annotated[float, number(0, 10000, lo_open=True)] = 20.0
    min_body_height_mm: Annotated[float, number(0, 2000, lo_open=True)] = 30.0
    max_tilt_deg: Annotated[float, number(0, 90, lo_open=True)] = 20.0
    max_saturated_s: Annotated[float, number(0, 3600)] = 0.5


class GaitModel(StrictModel):
    """A gait spec as written in YAML."""

    name: Name | None = None
    robot: Annotated[str, Field(min_length=1, max_length=4096)] | dict[str, Any]
    pattern: PatternModel
    body: BodyModel
    stance: dict[LegName, StanceFoot] | None = None
    cycle: CycleModel
    swing: SwingModel
    require_static_stability: bool = False
    simulation: SimulationModel = SimulationModel()
    tune: TuneModel | None = None


@dataclass(frozen=True)
class GaitSpec:
    """A validated gait spec, in mm and radians.

    Attributes:
        name: the spec's name (file stem by default).
        source: the file it was read from.
        robot_path: the robot file (resolved against the spec's folder), or None if inline.
        robot_doc: the inline robot section (with source positions), or None.
        pattern: duty factor and phase offsets.
        twist_per_cycle: (3,) body motion per cycle (dx_mm, dy_mm, dyaw_rad); for a
            velocity spec, velocity times the cycle time.
        cycle_time_s: cycle time [s], or None for ``fastest``.
        cycles: number of cycles.
        start_from_standing, end_standing: add the start and stop transitions.
        samples_per_cycle: foot-trajectory samples per gait cycle.
        transition_pace: share of the servo limits the start and stop transitions use.
        height_mm: body height above the ground (None: the robot's standing height).
        pose_rpy_rad: (3,) body roll, pitch, yaw offsets [rad].
        pose_offset_mm: (3,) body translation offset [mm].
        stance_xy_mm: {leg: (x, y)} neutral feet in the body frame, or None (robot's).
        step_height_mm: swing apex [mm].
        swing_profile: ``smooth`` or ``cycloid``.
        require_static_stability: a negative stability margin is an error.
        simulation: thresholds of the physics check.
        key_positions: dotted key -> (line, column) in the spec file, for errors found by
            later stages (read-only).
    """

    name: str
    source: Path | None
    robot_path: Path | None
    robot_doc: YamlDocument | None
    pattern: Pattern
    twist_per_cycle: npt.NDArray[np.float64]
    cycle_time_s: float | None
    cycles: int
    start_from_standing: bool
    end_standing: bool
    samples_per_cycle: int
    height_mm: float | None
    pose_rpy_rad: npt.NDArray[np.float64]
    pose_offset_mm: npt.NDArray[np.float64]
    stance_xy_mm: Mapping[str, tuple[float, float]] | None
    step_height_mm: float
    swing_profile: Profile
    require_static_stability: bool
    simulation: SimulationModel = SimulationModel()
    key_positions: Mapping[str, tuple[int, int]] = field(default_factory=dict)
    transition_pace: float = 1.0


def build_gait_spec(doc: YamlDocument) -> GaitSpec:
    """Validate a parsed gait document into a :class:`GaitSpec`."""
    m = validate(doc, GaitModel)
    robot_path: Path | None = None
    robot_doc: YamlDocument | None = None
    if isinstance(m.robot, str):
        robot_path = referenced_file(doc, ("robot",), m.robot, "a robot file",
                                     problem=f"robot file not found: {m.robot!r}")
    else:
        robot_doc = doc.sub(("robot",))
    fixed_t = None if m.cycle.time_s == "fastest" else float(m.cycle.time_s)
    if m.body.velocity is not None:
        if fixed_t is None:
            raise SpecError(doc.locate(("body", "velocity")), "body.velocity",
                            m.body.velocity.model_dump(),
                            "body.stride when cycle.time_s is fastest (a velocity needs a "
                            "fixed cycle time)", problem="velocity with a fastest cycle")
        v = m.body.velocity
        twist = [v.x_mm_s * fixed_t, v.y_mm_s * fixed_t, math.radians(v.yaw_deg_s) * fixed_t]
    else:
        stride = m.body.stride
        if stride is None:  # pragma: no cover - excluded by the model validator
            raise SpecError(doc.locate(("body",)), "body", None, "velocity or stride")
        twist = [stride.x_mm, stride.y_mm, math.radians(stride.yaw_deg)]
    if m.pattern.type == "custom":
        if m.pattern.phases is None or m.pattern.duty_factor is None:  # pragma: no cover
            raise SpecError(doc.locate(("pattern",)), "pattern", None, "phases and duty")
        pattern = Pattern("custom", m.pattern.duty_factor,
                          {str(k): v for k, v in m.pattern.phases.items()})
    else:
        if m.pattern.type not in BUILT_IN:  # pragma: no cover - Literal excludes it
            raise SpecError(doc.locate(("pattern", "type")), "pattern.type", m.pattern.type,
                            f"one of {BUILT_IN}")
        pattern = built_in(m.pattern.type, m.pattern.duty_factor)
    stance = stance_xy(doc, m.stance, ("stance",))
    if m.swing.profile not in PROFILES:  # pragma: no cover - Literal excludes it
        raise SpecError(doc.locate(("swing", "profile")), "swing.profile", m.swing.profile,
                        f"one of {PROFILES}")
    pose = m.body.pose
    name = m.name or _default_name(doc)
    return GaitSpec(
        name=name, source=doc.path, robot_path=robot_path, robot_doc=robot_doc,
        pattern=pattern, twist_per_cycle=read_only(twist), cycle_time_s=fixed_t,
        cycles=m.cycle.count, start_from_standing=m.cycle.start_from_standing,
        end_standing=m.cycle.end_standing, samples_per_cycle=m.cycle.samples,
        transition_pace=m.cycle.transition_pace,
        height_mm=m.body.height_mm,
        pose_rpy_rad=read_only(np.radians([pose.roll_deg, pose.pitch_deg, pose.yaw_deg])),
        pose_offset_mm=read_only([pose.x_mm, pose.y_mm, pose.z_mm]),
        stance_xy_mm=None if stance is None else MappingProxyType(stance),
        step_height_mm=m.swing.step_height_mm,
        swing_profile=m.swing.profile, require_static_stability=m.require_static_stability,
        simulation=m.simulation,
        key_positions=MappingProxyType({".".join(map(str, k)): v for k, v in doc.marks.items()
                                        if k}))


def stance_xy(doc: YamlDocument, stance: Mapping[Any, StanceFoot] | None,
              key: tuple[str | int, ...]) -> dict[str, tuple[float, float]] | None:
    """Neutral feet {leg: (x_mm, y_mm)} of a validated ``stance`` section (None: none)."""
    if stance is None:
        return None
    missing = [leg for leg in LEG_NAMES if leg not in stance]
    if missing:
        raise SpecError(doc.locate(key), ".".join(map(str, key)), sorted(stance),
                        "a neutral foot for every leg, or no stance section",
                        problem=f"stance misses leg {missing[0]}")
    out: dict[str, tuple[float, float]] = {}
    for leg, foot in stance.items():
        if foot.x_mm is not None and foot.y_mm is not None:
            out[leg] = (foot.x_mm, foot.y_mm)
        elif foot.radius_mm is not None and foot.angle_deg is not None:
            a = math.radians(foot.angle_deg)
            out[leg] = (foot.radius_mm * math.cos(a), foot.radius_mm * math.sin(a))
    return out


@contextmanager
def errors_name(spec: GaitSpec) -> Iterator[None]:
    """Make any :class:`HexaplanError` raised inside name ``spec``'s file.

    The line and column of the key the message starts with are added where known: for
    stages after the spec is read (IK, timing, export).
    """
    try:
        yield
    except HexaplanError as err:
        raise err.at(spec.source, spec.key_positions) from None


def _default_name(doc: YamlDocument) -> str:
    """The spec's file stem, when it is a valid name (it names output files)."""
    if doc.path is None:
        return "gait"
    try:
        return _NAME_CHECK.model_validate({"name": doc.path.stem}).name
    except ValueError:
        raise SpecError(SourceLocation(doc.path), "name", doc.path.stem,
                        "a name: key (the file name is not a valid name: at most 64 letters, "
                        "digits, '-', '_' and '.')", problem="no usable name") from None


class _NameOnly(StrictModel):
    name: Name


_NAME_CHECK = _NameOnly


def load_gait_spec(path: str | Path) -> GaitSpec:
    """Read and validate a gait spec file (errors: one-line :class:`SpecError`)."""
    return build_gait_spec(read_yaml(Path(path)))


def gait_json_schema() -> dict[str, Any]:
    """JSON Schema of the gait spec format (for editors)."""
    schema = GaitModel.model_json_schema()
    schema["title"] = "hexaplan gait spec"
    return schema
