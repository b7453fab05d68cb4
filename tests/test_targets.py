"""Export targets behind one protocol: a new controller is one module, and the registry's
names are the modules'."""

from __future__ import annotations

import importlib
import json
import sys
import textwrap

import numpy as np
import pytest
import yaml
from conftest import EXAMPLES, PAPER_ROBOT

from firmware_export import targets as registry
from firmware_export.cli.main import main
from firmware_export.targets.base import Target

#: A whole controller in one module: a board with a grid of ``step_us`` (from the robot
#: file's ``controllers.fakeboard``), a text file of its values, streamed by a host.
FAKE_MODULE = '''
"""A fake servo board: pulses on a grid of step_us, one text line per frame."""

from firmware_export.codegen.avr.avr_tables import values
from firmware_export.memory import streamed_memory
from firmware_export.targets import register
from firmware_export.targets.base import Target, covering_grid
from gaits.infra.fields import StrictModel


class FakeSpec(StrictModel):
    step_us: float = 2.0


class FakeBoard(Target):
    name = "fakeboard"
    summary = "a fake board for the tests"
    config_key = "fakeboard"
    config_model = FakeSpec
    streamed = True

    def grid(self, robot, config):
        return covering_grid(robot, self.name, config.step_us, "fake_unit")

    def memory(self, job, files, reserve_bytes):
        return streamed_memory(self.name, files, "board.txt")

    def render(self, job):
        rows = values(job.table, job.grid.unit_offset)
        text = "".join(" ".join(str(int(v)) for v in row) + "\\n" for row in rows)
        return {"board.txt": text.encode()}


TARGET = register(FakeBoard())
'''


@pytest.fixture
def fake_target(tmp_path, monkeypatch):
    """Import the one-module fake controller (registered only for this test)."""
    monkeypatch.setattr(registry, "_REGISTERED", {})
    folder = tmp_path / "plugin"
    folder.mkdir()
    (folder / "fake_board_target.py").write_text(textwrap.dedent(FAKE_MODULE))
    monkeypatch.syspath_prepend(str(folder))
    sys.modules.pop("fake_board_target", None)
    module = importlib.import_module("fake_board_target")
    yield module.TARGET
    sys.modules.pop("fake_board_target", None)


def _spec_on(tmp_path, robot_data):
    robot = tmp_path / "robot.yaml"
    robot.write_text(yaml.safe_dump(robot_data, sort_keys=False))
    spec = tmp_path / "tripod.yaml"
    spec.write_text((EXAMPLES / "gaits" / "tripod.yaml").read_text()
                    .replace("../robots/paper-hexapod.yaml", str(robot)))
    return spec


@pytest.mark.parametrize("step_us", [2.0, 2.5])
def test_a_new_controller_in_one_module_exports_the_tripod(tmp_path, fake_target, step_us):
    data = yaml.safe_load(PAPER_ROBOT.read_text())
    data["controllers"] = {"fakeboard": {"step_us": step_us}}
    spec = _spec_on(tmp_path, data)
    out = tmp_path / "out"
    assert main(["export", str(spec), "-o", str(out), "--target", "fakeboard"]) == 0
    manifest = json.loads((out / "manifest.json").read_text())
    grid = manifest["target_tables"]["fakeboard"]["grid"]
    assert grid["step_us"] == step_us and grid["unit"] == "fake_unit"
    # The board's values, read back as pulses, against the planned angles' own pulses
    # (the servo calibration by hand): every value within one grid step.
    rows = np.loadtxt(out / "board.txt", dtype=np.int64, ndmin=2)
    pulses = rows * step_us
    csv = np.loadtxt(out / "frames.csv", delimiter=",", skiprows=1)
    assert rows.shape == (csv.shape[0], 18)
    servo = manifest["servo_order"]
    primary = csv[:, 2:] * manifest["pulse_model"]["step_us"] \
        + manifest["pulse_model"]["pulse_min_us"]
    assert np.max(np.abs(pulses - primary)) < step_us + 4.6875
    assert all(s["channel"] == k for k, s in enumerate(servo))
    assert manifest["memory"]["fakeboard"]["table_bytes"] == (out / "board.txt").stat().st_size
    assert main(["check", str(out), "--robot", str(tmp_path / "robot.yaml")]) == 0


def test_its_robot_file_section_is_validated_with_its_line(tmp_path, fake_target, capsys):
    data = yaml.safe_load(PAPER_ROBOT.read_text())
    data["controllers"] = {"fakeboard": {"step_us": "fast"}}
    spec = _spec_on(tmp_path, data)
    capsys.readouterr()
    assert main(["export", str(spec), "-o", str(tmp_path / "out"), "--target", "fakeboard"]) == 2
    err = capsys.readouterr().err
    assert "robot.yaml:" in err and "controllers.fakeboard.step_us: got 'fast'" in err
    assert not (tmp_path / "out").exists()


def test_an_unknown_controller_section_is_refused(tmp_path, capsys):
    data = yaml.safe_load(PAPER_ROBOT.read_text())
    data["controllers"] = {"pca9686": {"addresses": [64]}}
    spec = _spec_on(tmp_path, data)
    assert main(["export", str(spec), "-o", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert "controllers.pca9686: unknown key" in err and "pca9685" in err


def test_every_target_module_defines_the_target_of_its_name():
    found = registry.all_targets()
    assert sorted(found) == sorted(registry.target_names())
    assert {"pic18", "pic18-player", "pca9685", "arduino", "ssc32", "maestro"} <= set(found)
    assert {"dynamixel1", "dynamixel2", "feetech", "lx16a"} <= set(found)
    for name, target in found.items():
        assert isinstance(target, Target) and target.name == name
        module = name.replace("-", "_")                 # the module of its name, or the
        package = "bus." if target.servo_unit == "count" else ""    # bus servos' package's
        assert importlib.import_module(
            f"firmware_export.targets.{package}{module}").TARGET is target


def test_an_unknown_target_names_the_known_ones():
    with pytest.raises(registry.UnknownTargetError, match=r"`targets`: got 'ssc33'; expected "
                                                          r"one of .*ssc32"):
        registry.get_target("ssc33")


def test_a_target_name_is_registered_once(fake_target):
    with pytest.raises(registry.HexaplanError, match="expected a new, non-empty name"):
        registry.register(fake_target)


def test_the_readme_target_example_exports_what_it_says(tmp_path, monkeypatch):
    """The README's one-module target, registered, writes its grid's values frame by frame."""
    import re

    from conftest import ROOT

    monkeypatch.setattr(registry, "_REGISTERED", {})
    section = (ROOT / "docs" / "export-targets.md").read_text().split("## Adding a target", 1)[1]
    code = re.search(r"```python\n(.*?)```", section, re.S).group(1)
    namespace: dict = {}
    exec(compile(code, "README.md", "exec"), namespace)  # noqa: S102 - the README's own code
    registry.register(namespace["TARGET"])
    out = tmp_path / "out"
    spec = EXAMPLES / "gaits" / "tripod.yaml"
    assert main(["export", str(spec), "-o", str(out), "--target", "myboard"]) == 0
    rows = np.loadtxt(out / "tripod.my.txt", dtype=np.int64, ndmin=2)
    theirs = np.loadtxt(out / "tripod_myboard.csv", delimiter=",", skiprows=1)[:, 2:]
    np.testing.assert_array_equal(rows, theirs)        # whole µs, as the grid says
    primary = np.loadtxt(out / "frames.csv", delimiter=",", skiprows=1)[:, 2:] * 4.6875 + 900
    assert np.max(np.abs(rows - primary)) < 1.0 + 4.6875


def test_a_target_on_the_robots_own_grid_takes_the_primary_rounding():
    """Exported as the robot on the SSC-32's 1 us grid (a drive switch), the SSC-32's table
    is the primary rounding, not a second one; on the robot's own 4.6875 us grid it is
    rounded again on the SSC-32's."""
    from firmware_export.target_run import on_target_grid, resolve_targets
    from planner.model.robot import load_robot

    robot = load_robot(PAPER_ROBOT)
    on_grid = on_target_grid(robot, "ssc32")
    assert {j.servo.step_us for j in on_grid.joints} == {1.0}
    assert robot.joints[0].servo.step_us == 4.6875
    from types import SimpleNamespace

    primary, asked = SimpleNamespace(problems=()), []

    def round_on(r):
        asked.append(r.joints[0].servo.step_us)
        return primary

    run = resolve_targets(("ssc32",), on_grid)
    out = run.tables(on_grid, round_on, "t", False, primary)  # type: ignore[arg-type]
    assert out["ssc32"].rounded is primary and asked == []
    run = resolve_targets(("ssc32",), robot)
    run.tables(robot, round_on, "t", False, SimpleNamespace())  # type: ignore[arg-type]
    assert asked == [1.0]
    assert on_target_grid(robot, "pic18") is robot       # plays the robot's own grid
