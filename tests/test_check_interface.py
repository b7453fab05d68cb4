"""One check interface: a check written in one module, added to the one list, refuses a
walk, a library segment and a tuning candidate alike, by its own name."""

from __future__ import annotations

from typing import ClassVar

import numpy as np
import pytest
import yaml
from conftest import EXAMPLES, PAPER_ROBOT

from firmware_export.tuning.candidate import constraint_of
from gaits.infra.errors import HexaplanError
from planner.checks import safety
from planner.checks.check import Check, CheckError, CheckResult, Motion


class KneeTooHigh(CheckError):
    check = "knee height"
    constraint = "knee height"


class KneeHeight(Check):
    """No knee above the hip plane by more than ``limit_mm`` (a test's own rule)."""

    name: ClassVar[str] = "knee height"

    def __init__(self, limit_mm: float) -> None:
        self.limit_mm = limit_mm

    def run(self, motion: Motion) -> CheckResult:
        from planner.model.kinematics import link_points

        knee_z = link_points(np.asarray(motion.angles_rad), motion.robot)[:, :, 2, 2]
        k, leg = np.unravel_index(int(np.argmax(knee_z)), knee_z.shape)
        found = ()
        if knee_z[k, leg] > self.limit_mm:
            found = (KneeTooHigh(f"knee height: {motion.robot.legs[leg].name} knee "
                                 f"{knee_z[k, leg]:.1f} mm above the hips at frame {k} "
                                 f"({motion.segment_at(k)}); expected at most "
                                 f"{self.limit_mm:g} mm"),)
        return CheckResult(self.name, {"highest_knee_mm": float(knee_z.max())}, found)


@pytest.fixture
def strict(monkeypatch):
    """The list with the new check, at a limit every motion breaks (the knees never sink
    50 mm below the hip plane)."""
    monkeypatch.setattr(safety, "SAFETY_CHECKS", (*safety.SAFETY_CHECKS, KneeHeight(-50.0)))


def test_the_new_check_refuses_a_walk(strict):
    from planner.plan import plan_walk
    from planner.walk import load_walk

    with pytest.raises(KneeTooHigh, match="knee height: .. knee"):
        plan_walk(load_walk(EXAMPLES / "gaits" / "tripod.yaml"))


def test_the_new_check_refuses_a_library_segment(strict, tmp_path):
    from gaits.library.library_file import load_library
    from planner.library.library_paths import library_paths
    from planner.library.library_plan import time_library

    lib = tmp_path / "lib.yaml"
    lib.write_text(yaml.safe_dump({
        "name": "one", "robot": str(PAPER_ROBOT), "stand": {},
        "defaults": {"pattern": {"type": "tripod"}, "cycle": {"time_s": "fastest"},
                     "swing": {"step_height_mm": 30.0}},
        "moves": {"forward": {"body": {"stride": {"x_mm": 60.0}}}},
        "transitions": {"pairs": []}}, sort_keys=False))
    with pytest.raises(HexaplanError, match=r"lib\.yaml:\d+:\d+: .*knee height: "):
        time_library(library_paths(load_library(lib), jobs=1), jobs=1)


def test_the_new_check_binds_a_tuning_candidate_by_its_name(strict):
    from firmware_export.tuning.candidate import Evaluator
    from firmware_export.tuning.space import tune_space
    from gaits.infra.yaml_source import read_yaml
    from gaits.spec import build_gait_spec
    from planner.walk import spec_robot

    doc = read_yaml(EXAMPLES / "gaits" / "tripod.yaml")
    spec = build_gait_spec(doc)
    space = tune_space(doc, spec, spec_robot(spec), {"stride_mm": None})
    ev = Evaluator(space, spec.source, "pic18", 20.0, None)(space.snap((60.0,)))
    assert not ev.feasible and ev.constraint == "knee height"
    assert constraint_of(KneeTooHigh("x")) == "knee height"


def test_without_it_the_same_three_pass():
    from planner.plan import plan_walk
    from planner.walk import load_walk

    assert plan_walk(load_walk(EXAMPLES / "gaits" / "tripod.yaml")).safety is not None
