"""Bad motion-library files: one line naming file, line, column, key, value and what fits.

Every case runs ``plan`` and ``export``: exit code 2, one line on stderr, no traceback, no
output folder. The expected line and column (of the offending key, as for gait specs) are
found in the case's own text.
"""

from __future__ import annotations

import re

import pytest
from conftest import EXAMPLES

from firmware_export.cli.main import main

ROBOT = (EXAMPLES / "robots" / "paper-hexapod.yaml").resolve()

BASE = f"""name: lib
robot: {ROBOT}
defaults:
  pattern: {{type: tripod}}
  cycle: {{time_s: fastest}}
  swing: {{step_height_mm: 30.0}}
stand: {{}}
rest: {{height_mm: 55.0}}
moves:
  forward:
    body: {{stride: {{x_mm: 60.0}}}}
  turn:
    body: {{stride: {{yaw_deg: 12.0}}}}
transitions:
  pairs: [[forward, turn]]
sequences:
  walk:
    - {{move: forward, cycles: 2}}
    - {{move: turn, cycles: 1}}
"""


def position(text: str, needle: str) -> tuple[int, int]:
    """1-based line and column of ``needle`` in ``text``."""
    at = text.index(needle)
    line = text.count("\n", 0, at) + 1
    col = at - (text.rfind("\n", 0, at) + 1) + 1
    return line, col


CASES = [
    # (name, old, new, the offending key's text in the new text, key in the message)
    ("bool stride", "x_mm: 60.0", "x_mm: true", "x_mm: true", "moves.forward.body.stride.x_mm"),
    ("text in defaults", "step_height_mm: 30.0", "step_height_mm: '30'", "step_height_mm",
     "defaults.swing.step_height_mm"),
    ("count in a move", "    body: {stride: {x_mm: 60.0}}",
     "    body: {stride: {x_mm: 60.0}}\n    cycle: {count: 3}", "count: 3",
     "moves.forward.cycle.count"),
    ("stride out of range", "x_mm: 60.0", "x_mm: 5000.0", "x_mm: 5000",
     "moves.forward.body.stride.x_mm"),
    ("unknown pair move", "[[forward, turn]]", "[[forward, nowhere]]", "nowhere",
     "transitions.pairs.0.1"),
    ("pair to itself", "[[forward, turn]]", "[[forward, forward]]", "[forward, forward]",
     "transitions.pairs.0"),
    ("hold for a walk", "{move: forward, cycles: 2}", "{move: forward, hold_s: 2.0}",
     "hold_s", "sequences.walk.0.hold_s"),
    ("unknown sequence move", "{move: turn, cycles: 1}", "{move: dance, cycles: 1}",
     "move: dance", "sequences.walk.1.move"),
    ("reserved name", "  turn:\n", "  stand:\n", "stand:\n    body", "moves.stand"),
    ("pose out of range", "rest: {height_mm: 55.0}", "rest: {height_mm: 0.0}",
     "height_mm: 0.0", "rest.height_mm"),
    ("blend out of range", "  pairs: [[forward, turn]]",
     "  pairs: [[forward, turn]]\n  blend_cycles: 10.0", "blend_cycles",
     "transitions.blend_cycles"),
    ("typo at the top", "sequences:", "sequence:", "sequence:", "sequence"),
    ("cycles not whole", "{move: forward, cycles: 2}", "{move: forward, cycles: 2.5}",
     "cycles: 2.5", "sequences.walk.0.cycles"),
    ("lean too far", "  turn:\n    body: {stride: {yaw_deg: 12.0}}",
     "  turn:\n    body: {stride: {yaw_deg: 12.0}}\n  lean: {hold: {pose: {roll_deg: 90.0}}}",
     "roll_deg", "moves.lean.hold.pose.roll_deg"),
    # found while timing, with the two moves timed in parallel (one per core)
    ("cycle too short to time", "    body: {stride: {yaw_deg: 12.0}}",
     "    body: {stride: {yaw_deg: 12.0}}\n    cycle: {time_s: 0.2}", "time_s: 0.2",
     "moves.turn"),
]


@pytest.mark.parametrize("case", CASES, ids=[c[0] for c in CASES])
@pytest.mark.parametrize("command", ["plan", "export"])
def test_bad_library_is_one_line_with_its_place(tmp_path, capsys, case, command):
    _, old, new, needle, key = case
    assert old in BASE
    text = BASE.replace(old, new, 1)
    path = tmp_path / "lib.yaml"
    path.write_text(text)
    out = tmp_path / "out"
    assert main([command, str(path), "-o", str(out)]) == 2
    err = capsys.readouterr().err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in err, err
    assert text.count(needle) == 1, needle
    line, col = position(text, needle)
    assert f"{path}:{line}:{col}: {key}" in lines[0], (lines[0], line, col)
    assert not out.exists()


def test_unknown_sequence_names_the_sequences(tmp_path, capsys):
    path = tmp_path / "lib.yaml"
    path.write_text(BASE)
    assert main(["plan", str(path), "--sequence", "dance", "-o", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert "--sequence: got 'dance'; expected one of walk" in err


def test_sequence_of_a_gait_spec_is_refused(tmp_path, capsys):
    spec = EXAMPLES / "gaits" / "tripod.yaml"
    assert main(["plan", str(spec), "--sequence", "walk", "-o", str(tmp_path / "o")]) == 2
    assert "expected a motion library" in capsys.readouterr().err


def test_too_many_moves_is_refused_before_planning(tmp_path, capsys):
    moves = "".join(f"  m{i}:\n    body: {{stride: {{x_mm: 10.0}}}}\n" for i in range(257))
    text = BASE.replace("  forward:\n    body: {stride: {x_mm: 60.0}}\n", moves)
    path = tmp_path / "lib.yaml"
    path.write_text(text)
    assert main(["plan", str(path), "-o", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    line, col = position(text, "moves:")
    assert f"{path}:{line}:{col}: moves: " in err and "at most 256 items" in err


def test_all_pairs_of_too_many_moves_is_refused_before_planning(tmp_path, capsys):
    """33 walking moves (32 and ``turn``) make 33 * 32 = 1,056 ordered pairs: over the
    1,024 allowed."""
    moves = "".join(f"  m{i}:\n    body: {{stride: {{x_mm: {10.0 + i:.1f}}}}}\n"
                    for i in range(32))
    text = BASE.replace("  forward:\n    body: {stride: {x_mm: 60.0}}\n", moves)
    text = text.replace("pairs: [[forward, turn]]", "pairs: all")
    path = tmp_path / "lib.yaml"
    path.write_text(text)
    assert main(["plan", str(path), "-o", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    line, col = position(text, "pairs: all")
    assert f"{path}:{line}:{col}: transitions.pairs: " in err, err
    assert "1056 ordered pairs of 33 walking moves" in err and "at most 1024" in err
    assert not (tmp_path / "o").exists()


def test_unreachable_move_names_the_library_and_move(tmp_path, capsys):
    text = BASE.replace("x_mm: 60.0", "x_mm: 400.0")
    path = tmp_path / "lib.yaml"
    path.write_text(text)
    assert main(["plan", str(path), "-o", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    # at the line of the key that puts the foot out of reach (the move's stride)
    m = re.search(rf"{re.escape(str(path))}:(\d+):\d+: moves\.forward: leg ", err[0])
    assert len(err) == 1 and m, err
    assert "x_mm: 400.0" in text.splitlines()[int(m.group(1)) - 1]
    assert "body.stride reaches too far" in err[0]


def test_library_validate_and_schema(tmp_path, capsys):
    path = tmp_path / "lib.yaml"
    path.write_text(BASE)
    assert main(["validate", str(path)]) == 0
    out = capsys.readouterr().out
    assert "2 walking moves (forward, turn)" in out and "sequence walk: forward x2, turn x1" \
        in out
    assert main(["schema", "library"]) == 0
    assert '"hexaplan motion library"' in capsys.readouterr().out


def test_flags_that_do_not_fit_the_input_are_refused(tmp_path, capsys):
    path = tmp_path / "lib.yaml"
    path.write_text(BASE)
    assert main(["plan", str(path), "--nearest-reachable", "-o", str(tmp_path / "a")]) == 2
    assert "--nearest-reachable:" in capsys.readouterr().err
    spec = EXAMPLES / "gaits" / "tripod.yaml"
    assert main(["plan", str(spec), "--jobs", "2", "-o", str(tmp_path / "b")]) == 2
    assert "--jobs: got 2" in capsys.readouterr().err
    assert not (tmp_path / "a").exists() and not (tmp_path / "b").exists()
