"""The gait spec: YAML -> validated, resolved :class:`GaitSpec`.

See ``examples/gaits/*.yaml`` and ``hexaplan schema`` for the format. Lengths are mm,
angles degrees and times seconds in YAML; the resolved spec holds mm and radians.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Annotated, Any, Literal

import numpy as np
import numpy.typing as npt
from pydantic import BaseModel, ConfigDict, Field, model_validator

from gaits.errors import SpecError
from gaits.patterns import BUILT_IN, LEGS, Pattern, built_in
from gaits.swing import PROFILES
from gaits.yaml_source import YamlDocument, read_yaml, validate

Finite = Annotated[float, Field(allow_inf_nan=False)]
Positive = Annotated[float, Field(gt=0, allow_inf_nan=False)]
LegName = Literal["LF", "LM", "LR", "RF", "RM", "RR"]


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class PatternModel(_Strict):
    """``type``: tripod, tetrapod, ripple, wave or custom; custom needs ``phases``."""

    type: Literal["tripod", "tetrapod", "ripple", "wave", "custom"]
    duty_factor: Annotated[float, Field(gt=0, lt=1)] | None = None
    phases: dict[LegName, Annotated[float, Field(ge=0, lt=1)]] | None = None

    @model_validator(mode="after")
    def _custom(self) -> PatternModel:
        if self.type == "custom":
            if self.phases is None or self.duty_factor is None:
                raise ValueError("a custom pattern to give both phases and duty_factor")
            missing = [leg for leg in LEGS if leg not in self.phases]
            if missing:
                raise ValueError(f"a phase for every leg (missing: {missing[0]})")
        elif self.phases is not None:
            raise ValueError(f"phases only with type custom (the {self.type} sets its own)")
        return self


class VelocityModel(_Strict):
    x_mm_s: Finite = 0.0
    y_mm_s: Finite = 0.0
    yaw_deg_s: Finite = 0.0


class StrideModel(_Strict):
    x_mm: Finite = 0.0
    y_mm: Finite = 0.0
    yaw_deg: Finite = 0.0


class PoseModel(_Strict):
    roll_deg: Annotated[float, Field(ge=-30, le=30)] = 0.0
    pitch_deg: Annotated[float, Field(ge=-30, le=30)] = 0.0
    yaw_deg: Annotated[float, Field(ge=-45, le=45)] = 0.0
    x_mm: Finite = 0.0
    y_mm: Finite = 0.0
    z_mm: Finite = 0.0


class BodyModel(_Strict):
    """Body motion: ``velocity`` (needs a fixed cycle time) or ``stride`` per cycle."""

    velocity: VelocityModel | None = None
    stride: StrideModel | None = None
    height_mm: Positive | None = None
    pose: PoseModel = PoseModel()

    @model_validator(mode="after")
    def _one_motion(self) -> BodyModel:
        if (self.velocity is None) == (self.stride is None):
            raise ValueError("exactly one of velocity or stride")
        return self


class StanceFoot(_Strict):
    """A neutral foot: ``x_mm``/``y_mm`` or ``radius_mm``/``angle_deg`` (body frame)."""

    x_mm: Finite | None = None
    y_mm: Finite | None = None
    radius_mm: Positive | None = None
    angle_deg: Finite | None = None

    @model_validator(mode="after")
    def _form(self) -> StanceFoot:
        cart = self.x_mm is not None and self.y_mm is not None
        polar = self.radius_mm is not None and self.angle_deg is not None
        mixed = (self.x_mm is None) != (self.y_mm is None) or \
            (self.radius_mm is None) != (self.angle_deg is None)
        if cart == polar or mixed:
            raise ValueError("either x_mm and y_mm, or radius_mm and angle_deg")
        return self


class CycleModel(_Strict):
    time_s: Positive | Literal["fastest"]
    count: Annotated[int, Field(ge=1, le=100000)] = 1
    start_from_standing: bool = True
    end_standing: bool = True
    samples: Annotated[int, Field(ge=24, le=20000)] = 240


class SwingModel(_Strict):
    step_height_mm: Annotated[float, Field(ge=0, allow_inf_nan=False)]
    profile: Literal["smooth", "cycloid"] = "smooth"


class SimulationModel(_Strict):
    """Pass/fail thresholds of ``hexaplan simulate`` (all optional)."""

    travel_tolerance: Annotated[float, Field(gt=0, le=1)] = 0.10
    heading_tolerance: Annotated[float, Field(gt=0, le=1)] = 0.10
    drift_mm: Positive = 20.0
    min_body_height_mm: Positive = 30.0
    max_tilt_deg: Annotated[float, Field(gt=0, le=90)] = 20.0
    max_saturated_s: Annotated[float, Field(ge=0, allow_inf_nan=False)] = 0.5


class GaitModel(_Strict):
    """A gait spec as written in YAML."""

    name: str | None = None
    robot: str | dict[str, Any]
    pattern: PatternModel
    body: BodyModel
    stance: dict[LegName, StanceFoot] | None = None
    cycle: CycleModel
    swing: SwingModel
    require_static_stability: bool = False
    simulation: SimulationModel = SimulationModel()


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
        height_mm: body height above the ground (None: the robot's standing height).
        pose_rpy_rad: (3,) body roll, pitch, yaw offsets [rad].
        pose_offset_mm: (3,) body translation offset [mm].
        stance_xy_mm: {leg: (x, y)} neutral feet in the body frame, or None (robot's).
        step_height_mm: swing apex [mm].
        swing_profile: ``smooth`` or ``cycloid``.
        require_static_stability: a negative stability margin is an error.
        simulation: (name, value) thresholds of the physics check.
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
    stance_xy_mm: dict[str, tuple[float, float]] | None
    step_height_mm: float
    swing_profile: str
    require_static_stability: bool
    simulation: tuple[tuple[str, float], ...] = ()


def _frozen(values: Any) -> npt.NDArray[np.float64]:
    arr = np.array(values, dtype=float)
    arr.setflags(write=False)
    return arr


def build_gait_spec(doc: YamlDocument) -> GaitSpec:
    """Validate a parsed gait document into a :class:`GaitSpec`."""
    m = validate(doc, GaitModel)
    base = doc.path.parent if doc.path is not None else Path.cwd()
    robot_path: Path | None = None
    robot_doc: YamlDocument | None = None
    if isinstance(m.robot, str):
        robot_path = (base / m.robot).resolve() if not Path(m.robot).is_absolute() \
            else Path(m.robot)
        if not robot_path.is_file():
            raise SpecError(doc.locate(("robot",)), "robot", m.robot,
                            f"a robot file (looked for {robot_path})",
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
    stance: dict[str, tuple[float, float]] | None = None
    if m.stance is not None:
        missing = [leg for leg in LEGS if leg not in m.stance]
        if missing:
            raise SpecError(doc.locate(("stance",)), "stance", sorted(m.stance),
                            "a neutral foot for every leg, or no stance section",
                            problem=f"stance misses leg {missing[0]}")
        stance = {}
        for leg, foot in m.stance.items():
            if foot.x_mm is not None and foot.y_mm is not None:
                stance[leg] = (foot.x_mm, foot.y_mm)
            elif foot.radius_mm is not None and foot.angle_deg is not None:
                a = math.radians(foot.angle_deg)
                stance[leg] = (foot.radius_mm * math.cos(a), foot.radius_mm * math.sin(a))
    if m.swing.profile not in PROFILES:  # pragma: no cover - Literal excludes it
        raise SpecError(doc.locate(("swing", "profile")), "swing.profile", m.swing.profile,
                        f"one of {PROFILES}")
    pose = m.body.pose
    name = m.name or (doc.path.stem if doc.path is not None else "gait")
    return GaitSpec(
        name=name, source=doc.path, robot_path=robot_path, robot_doc=robot_doc,
        pattern=pattern, twist_per_cycle=_frozen(twist), cycle_time_s=fixed_t,
        cycles=m.cycle.count, start_from_standing=m.cycle.start_from_standing,
        end_standing=m.cycle.end_standing, samples_per_cycle=m.cycle.samples,
        height_mm=m.body.height_mm,
        pose_rpy_rad=_frozen(np.radians([pose.roll_deg, pose.pitch_deg, pose.yaw_deg])),
        pose_offset_mm=_frozen([pose.x_mm, pose.y_mm, pose.z_mm]),
        stance_xy_mm=stance, step_height_mm=m.swing.step_height_mm,
        swing_profile=m.swing.profile, require_static_stability=m.require_static_stability,
        simulation=tuple(sorted(m.simulation.model_dump().items())))


def load_gait_spec(path: str | Path) -> GaitSpec:
    """Read and validate a gait spec file (errors: one-line :class:`SpecError`)."""
    return build_gait_spec(read_yaml(Path(path)))


def gait_json_schema() -> dict[str, Any]:
    """JSON Schema of the gait spec format (for editors)."""
    schema = GaitModel.model_json_schema()
    schema["title"] = "hexaplan gait spec"
    return schema
