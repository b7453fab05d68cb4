"""Every bundled gait spec loads and produces a sensible foot trajectory."""

from pathlib import Path

import numpy as np
import pytest

from planner.walk import load_walk
from tests.conftest import EXAMPLES

SPECS = sorted((EXAMPLES / "gaits").glob("*.yaml"))
EXPECTED_DOWN = {"tripod": 3, "crab": 3, "turn-on-the-spot": 3, "ripple": 4,
                 "tetrapod-arc": 4, "wave": 5}


def test_the_required_examples_exist():
    assert {p.stem for p in SPECS} >= set(EXPECTED_DOWN)


@pytest.mark.parametrize("spec", SPECS, ids=[p.stem for p in SPECS])
def test_example_spec_produces_trajectory(spec: Path):
    walk = load_walk(spec)
    feet = walk.feet
    assert feet.cycle.feet_mm.shape == (walk.spec.samples_per_cycle, 6, 3)
    assert np.isfinite(feet.cycle.feet_mm).all()
    assert feet.min_margin_mm > 0
    down = feet.cycle.contact.sum(axis=1)
    if spec.stem in EXPECTED_DOWN:
        assert down.min() == EXPECTED_DOWN[spec.stem]


@pytest.mark.slow
def test_example_scripts_run(tmp_path):
    import subprocess
    import sys

    out = subprocess.run([sys.executable, str(EXAMPLES / "paper_points.py")], check=True,
                         capture_output=True, text=True).stdout
    assert "paper y=113" in out and "standing" in out
    out = subprocess.run([sys.executable, str(EXAMPLES / "paper_rounding.py"),
                          str(tmp_path / "study")], check=True, capture_output=True,
                         text=True).stdout
    assert "sweep y = 50..113" in out
    assert (tmp_path / "study" / "workspace.png").exists()
