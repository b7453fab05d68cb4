"""Named fixture factories shared by the tests."""

from __future__ import annotations

import copy
from pathlib import Path
from typing import Any

import pytest
import yaml

from gaits.yaml_source import parse_yaml
from planner.robot import Robot, build_robot

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = ROOT / "examples"
PAPER_ROBOT = EXAMPLES / "robots" / "paper-hexapod.yaml"


def paper_robot_data() -> dict[str, Any]:
    """The bundled robot file as plain data (a fresh copy each call)."""
    return copy.deepcopy(yaml.safe_load(PAPER_ROBOT.read_text()))


def robot_from_data(data: dict[str, Any], path: Path | None = None) -> Robot:
    """Build a robot from plain data, as if read from ``path``."""
    return build_robot(parse_yaml(yaml.safe_dump(data, sort_keys=False), path))


def wide_robot() -> Robot:
    """The paper robot with servos and limits wide enough for both knee branches."""
    data = paper_robot_data()
    data["servo"]["deg_per_us"] = 0.36
    for leg in data["legs"].values():
        for joint in leg["joints"].values():
            joint["min_deg"], joint["max_deg"] = -179.0, 179.0
    return robot_from_data(data)


@pytest.fixture
def paper_robot() -> Robot:
    from planner.robot import load_robot

    return load_robot(PAPER_ROBOT)
