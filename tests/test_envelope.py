"""``hexaplan envelope`` and libraries that cite one.

The envelope's entries are re-planned from hand-written specs (the stance from the robot
file's mounts by hand); the forward entry is held to ``tune``'s result for the bundled
tripod; a library's fixed-cycle moves are tried just inside and just outside a
hand-made envelope.
"""

import json
import math

import numpy as np
import pytest
import yaml

from firmware_export.cli.main import main
from firmware_export.tuning import TuneSettings, tune
from planner.model.robot import load_robot
from planner.speed_envelope import robot_digest
from tests.conftest import EXAMPLES, PAPER_ROBOT
from tests.test_tune import exported

#: Each of these tests takes over a second, or shares a fixture that does (an envelope, a tune).
pytestmark = pytest.mark.slow

ROBOT_DATA = yaml.safe_load(PAPER_ROBOT.read_text())


@pytest.fixture(scope="module")
def quarter_envelope(tmp_path_factory):
    """The paper robot's tripod envelope at 0, 90, 180, 270 deg and turning."""
    out = tmp_path_factory.mktemp("envelope") / "env"
    assert main(["envelope", str(PAPER_ROBOT), "--pattern", "tripod", "--heading-step-deg",
                 "90", "-o", str(out), "--quiet"]) == 0
    return out, json.loads((out / "envelope.json").read_text())


@pytest.mark.slow
def test_envelope_has_every_heading_and_the_turn(quarter_envelope):
    out, env = quarter_envelope
    assert [h["heading_deg"] for h in env["headings"]] == [0, 90, 180, 270]
    for h in [*env["headings"], env["turn"]]:
        assert h["speed"] > 0 and h["binding"]
        assert h["speed"] == pytest.approx(h["stride"] / h["cycle_time_s"], rel=1e-6)
    forward, left, _, right = env["headings"]
    assert forward["speed"] > 100 and left["speed"] > 50 and right["speed"] > 50
    png = (out / "envelope.png").read_bytes()
    assert png.startswith(b"\x89PNG") and len(png) > 20_000


@pytest.mark.slow
def test_forward_entry_agrees_with_tune(quarter_envelope):
    _, env = quarter_envelope
    result = tune(EXAMPLES / "gaits" / "tripod.yaml", TuneSettings())
    assert env["headings"][0]["speed"] == pytest.approx(result.best.speed, rel=0.03)


def _hand_spec(tmp_path, values, heading_deg):
    """A spec of an envelope entry, its stance computed here from the robot's mounts."""
    r = values["stance_radius_mm"]
    stance = {}
    for name, leg in ROBOT_DATA["legs"].items():
        m = leg["mount"]
        a = math.radians(m["yaw_deg"])
        stance[name] = {"x_mm": m["x_mm"] + r * math.cos(a), "y_mm": m["y_mm"] + r * math.sin(a)}
    h = math.radians(heading_deg)
    s = values["stride_mm"]
    spec = {"name": "entry", "robot": str(PAPER_ROBOT),
            "pattern": {"type": "tripod", "duty_factor": values["duty_factor"]},
            "body": {"stride": {"x_mm": s * math.cos(h), "y_mm": s * math.sin(h)},
                     "height_mm": values["body_height_mm"]},
            "stance": stance, "cycle": {"time_s": "fastest", "count": 4},
            "swing": {"step_height_mm": values["step_height_mm"]},
            "require_static_stability": True}
    path = tmp_path / "entry.yaml"
    path.write_text(yaml.safe_dump(spec))
    return path


def test_every_entry_replans_to_its_speed(quarter_envelope, tmp_path):
    """The searches' exports gallop down the acceleration-share ladder from a hint; an
    entry is what ``export`` itself (the walk down the ladder) makes of its values."""
    _, env = quarter_envelope
    for entry in env["headings"]:
        speed, plan = exported(_hand_spec(tmp_path, entry["values"], entry["heading_deg"]))
        assert speed == pytest.approx(entry["speed"], rel=1e-3), entry["heading_deg"]
        assert plan.walk.feet.min_margin_mm >= env["min_stability_margin_mm"]


def test_the_mirror_image_heading_is_proven_on_its_own(quarter_envelope, tmp_path):
    """180 deg is the front-back mirror image of 0 deg for the tripod (each group keeps its
    legs), so it is not searched: the forward optimum is planned and exported there, and
    the mirrored walk is the same walk, at the same speed."""
    _, env = quarter_envelope
    forward, _, backward, _ = env["headings"]
    assert env["search"]["mirrored_headings"] == 1
    assert backward["values"] == forward["values"]
    assert backward["speed"] == pytest.approx(forward["speed"], rel=1e-9)
    speed, plan = exported(_hand_spec(tmp_path, backward["values"], 180.0))
    assert speed == pytest.approx(backward["speed"], rel=1e-3)
    assert plan.walk.feet.min_margin_mm >= env["min_stability_margin_mm"]


def test_bounds_of_an_envelope_run(capsys):
    assert main(["envelope", str(PAPER_ROBOT), "--pattern", "tripod",
                 "--heading-step-deg", "7"]) == 2
    assert "a divisor of 360" in capsys.readouterr().err
    assert main(["envelope", str(PAPER_ROBOT), "--pattern", "tripod", "--budget", "5000"]) == 2
    err = capsys.readouterr().err
    assert "24 headings and the turn at 5000 candidate plans each" in err, err
    assert "are up to 134464; expected at most 40000 in all" in err, err
    assert main(["envelope", str(PAPER_ROBOT), "--pattern", "tripod", "--budget", "20"]) == 2
    assert "--budget: got 20; expected at least 91" in capsys.readouterr().err


# --- a library citing an envelope -------------------------------------------------------

def _envelope(tmp_path, digest=None):
    rows = [(0, 50.0), (90, 30.0), (180, 40.0), (270, 30.0)]
    env = {"format_version": 1, "robot": "paper-hexapod",
           "robot_digest": digest or robot_digest(load_robot(PAPER_ROBOT)), "pattern": "tripod",
           "target": "pic18", "min_stability_margin_mm": 20.0,
           "speed_units": {"headings": "mm/s", "turn": "deg/s"},
           "headings": [{"heading_deg": h, "speed": v, "stride": v, "cycle_time_s": 1.0,
                         "binding": f"LF femur acceleration at {h}", "values": {}}
                        for h, v in rows],
           "turn": {"heading_deg": None, "speed": 10.0, "stride": 10.0, "cycle_time_s": 1.0,
                    "binding": "RM coxa speed", "values": {}},
           "search": {"budget": 100, "seed": 0, "heading_step_deg": 90}}
    path = tmp_path / "env.json"
    path.write_text(json.dumps(env, indent=1))
    return path


def _library(tmp_path, move, envelope="env.json"):
    text = f"""name: lib
robot: {PAPER_ROBOT}
envelope: {envelope}
defaults:
  pattern: {{type: tripod}}
  swing: {{step_height_mm: 30.0}}
  require_static_stability: true
moves:
  fast: {{body: {{stride: {{x_mm: 60.0}}}}, cycle: {{time_s: fastest}}}}
  asked: {move}
"""
    path = tmp_path / "lib.yaml"
    path.write_text(text)
    return path


@pytest.mark.parametrize("move, ok, limit", [
    ("{body: {velocity: {x_mm_s: 49.5}}, cycle: {time_s: 1.0}}", True, None),
    ("{body: {velocity: {x_mm_s: 50.5}}, cycle: {time_s: 1.0}}", False,
     "expected at most 50.00 mm/s (env.json, heading 0 deg: bound by LF femur acceleration"),
    # 45 deg lies between 0 (50 mm/s) and 90 (30 mm/s): the slower bounds it
    ("{body: {velocity: {x_mm_s: 21.0, y_mm_s: 21.0}}, cycle: {time_s: 1.0}}", True, None),
    ("{body: {velocity: {x_mm_s: 21.5, y_mm_s: 21.5}}, cycle: {time_s: 1.0}}", False,
     "expected at most 30.00 mm/s (env.json, heading 90 deg"),
    ("{body: {stride: {yaw_deg: 9.5}}, cycle: {time_s: 1.0}}", True, None),
    ("{body: {stride: {yaw_deg: 10.5}}, cycle: {time_s: 1.0}}", False,
     "a yaw rate of 10.50 deg/s; expected at most 10.00 deg/s (env.json, turning on the "
     "spot: bound by RM coxa speed)"),
    # another pattern is not the envelope's: not compared
    ("{pattern: {type: wave}, body: {velocity: {x_mm_s: 55.0}}, cycle: {time_s: 2.0}}",
     True, None),
])
def test_fixed_cycle_moves_are_held_to_the_envelope(capsys, tmp_path, move, ok, limit):
    _envelope(tmp_path)
    lib = _library(tmp_path, move)
    code = main(["validate", str(lib)])
    err = capsys.readouterr().err
    if ok:
        assert code == 0, err
        return
    assert code == 2 and err.count("\n") == 1, err
    assert f"{lib}:10:" in err and "moves.asked.cycle.time_s: the move asks" in err, err
    assert limit in err, err


def test_an_envelope_of_other_figures_or_no_file_is_refused(capsys, tmp_path):
    _envelope(tmp_path, digest="0" * 64)
    lib = _library(tmp_path, "{body: {stride: {x_mm: 40.0}}, cycle: {time_s: fastest}}")
    assert main(["validate", str(lib)]) == 2
    err = capsys.readouterr().err
    assert "env.json:4:" in err and "robot_digest" in err and "run hexaplan envelope" in err
    lib = _library(tmp_path, "{body: {stride: {x_mm: 40.0}}, cycle: {time_s: fastest}}",
                   envelope="missing.json")
    assert main(["validate", str(lib)]) == 2
    err = capsys.readouterr().err
    assert f"{lib}:3:" in err and "envelope: got 'missing.json'" in err, err
    bad = _envelope(tmp_path)
    bad.write_text(bad.read_text().replace('"speed": 50.0', '"speed": "fast"'))
    lib = _library(tmp_path, "{body: {stride: {x_mm: 40.0}}, cycle: {time_s: fastest}}")
    assert main(["validate", str(lib)]) == 2
    err = capsys.readouterr().err
    assert "env.json:" in err and "headings.0.speed" in err, err


@pytest.mark.slow
def test_bundled_library_cites_the_bundled_envelope():
    lib = yaml.safe_load((EXAMPLES / "library" / "moves.yaml").read_text())
    env_path = (EXAMPLES / "library" / lib["envelope"]).resolve()
    env = json.loads(env_path.read_text())
    assert env["robot_digest"] == robot_digest(load_robot(PAPER_ROBOT))
    assert [h["heading_deg"] for h in env["headings"]] == list(np.arange(0, 360, 15))
    result = tune(EXAMPLES / "gaits" / "tripod.yaml", TuneSettings())
    assert env["headings"][0]["speed"] == pytest.approx(result.best.speed, rel=0.03)
