"""A library's ``drive`` section: its bank of moves from the speed envelope, and its checks.

Expected values come from the bundled envelope's JSON, read here: each bank walk is the
envelope's tuned walk at its heading with the stride of its fraction of the envelope's
speed, at the envelope's cycle.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import pytest
from conftest import EXAMPLES

from firmware_export.cli.main import main
from gaits.library.library_file import load_library
from planner.library.drive_bank import with_bank
from planner.library.library_paths import library_robot

ENVELOPE = EXAMPLES / "envelopes" / "paper-hexapod-tripod.json"


def drive_library(folder: Path, drive: str, extra: str = "", moves: str = "") -> Path:
    path = folder / "drive.yaml"
    path.write_text(f"name: drive\nrobot: {EXAMPLES / 'robots' / 'paper-hexapod.yaml'}\n"
                    f"envelope: {ENVELOPE}\n"
                    "defaults: {pattern: {type: tripod}, swing: {step_height_mm: 25.0}}\n"
                    f"stand: {{}}\n{extra}drive: {drive}\n{moves}")
    return path


def _entry(heading: int) -> dict:
    env = json.loads(ENVELOPE.read_text())
    (row,) = [h for h in env["headings"] if h["heading_deg"] == heading]
    return row


def test_the_bank_walks_are_the_envelopes_at_their_fraction_of_its_speed(tmp_path):
    lib = load_library(drive_library(tmp_path, "{headings: 4, speeds: [0.5, 0.8]}"))
    lib = with_bank(lib, library_robot(lib))
    assert lib.bank is not None and lib.drive is None
    names = {f"drive_{h:03d}_{k}" for h in (0, 90, 180, 270) for k in (1, 2)}
    assert set(lib.moves) == names
    for move in lib.bank.moves:
        row = _entry(move.heading_deg)
        spec = lib.moves[move.name]
        f = (0.5, 0.8)[move.level - 1]
        assert spec.cycle_time_s == pytest.approx(row["cycle_time_s"])
        dx, dy, dyaw = (float(v) for v in spec.twist_per_cycle)
        a = math.radians(move.heading_deg)
        stride = f * row["speed"] * row["cycle_time_s"]
        assert dx == pytest.approx(stride * math.cos(a), abs=2e-6)
        assert dy == pytest.approx(stride * math.sin(a), abs=2e-6)
        assert dyaw == 0.0
        assert move.speed_mm_s == pytest.approx(f * row["speed"], rel=1e-6)
        assert math.hypot(dx, dy) / spec.cycle_time_s <= f * row["speed"] + 1e-9
        assert spec.pattern.duty_factor == pytest.approx(row["values"]["duty_factor"])
        assert spec.step_height_mm == 25.0                     # the library's own


def test_the_bank_turns_are_the_envelopes_turn_each_way(tmp_path):
    lib = load_library(drive_library(tmp_path, "{headings: 2, speeds: [0.5], turns: [0.5]}"))
    lib = with_bank(lib, library_robot(lib))
    turn = json.loads(ENVELOPE.read_text())["turn"]
    for name, sign in (("spin_left_1", 1), ("spin_right_1", -1)):
        spec = lib.moves[name]
        dyaw = math.degrees(float(spec.twist_per_cycle[2]))
        assert dyaw == pytest.approx(sign * 0.5 * turn["speed"] * turn["cycle_time_s"],
                                     abs=1e-5)
        assert spec.cycle_time_s == pytest.approx(turn["cycle_time_s"])


def test_the_bank_transitions_join_neighbours(tmp_path):
    """Two headings (0, 180), two speeds, one turn level: written out by hand."""
    lib = load_library(drive_library(tmp_path, "{headings: 2, speeds: [0.5, 0.8], "
                                               "turns: [0.5]}"))
    lib = with_bank(lib, library_robot(lib))
    w = {(h, k): f"drive_{h:03d}_{k}" for h in (0, 180) for k in (1, 2)}
    want = {(w[0, 1], w[180, 1]), (w[180, 1], w[0, 1]), (w[0, 2], w[180, 2]),
            (w[180, 2], w[0, 2]),
            (w[0, 1], w[0, 2]), (w[0, 2], w[0, 1]), (w[180, 1], w[180, 2]),
            (w[180, 2], w[180, 1])}
    for spin in ("spin_left_1", "spin_right_1"):
        for h in (0, 180):
            want |= {(w[h, 1], spin), (spin, w[h, 1])}
    assert set(lib.pairs) == want and len(lib.pairs) == len(want)


@pytest.mark.parametrize(("drive", "key", "expected"), [
    ("{headings: 7, speeds: [0.5]}", "drive.headings", "a divisor of 360"),
    ("{headings: 8, speeds: [0.9, 0.5]}", "drive.speeds", "ascending fractions"),
    ("{headings: 8, speeds: [1.2]}", "drive.speeds.0", "got 1.2; expected a number <= 1"),
    ("{headings: 8, speeds: []}", "drive.speeds", "at least 1"),
    ("{headings: 8, speeds: [0.5], turns: [0.0]}", "drive.turns.0", "got 0.0; expected"),
    ("{headings: 8, speeds: [0.5], gears: 3}", "drive.gears", "unknown key"),
])
def test_a_bad_drive_section_is_refused_at_its_line(tmp_path, capsys, drive, key, expected):
    path = drive_library(tmp_path, drive)
    capsys.readouterr()
    assert main(["validate", str(path)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "Traceback" not in err
    assert "drive.yaml:6:" in err and key in err and expected in err, err


def test_a_drive_section_needs_an_envelope(tmp_path, capsys):
    path = tmp_path / "drive.yaml"
    path.write_text(f"name: d\nrobot: {EXAMPLES / 'robots' / 'paper-hexapod.yaml'}\n"
                    "stand: {}\ndrive: {headings: 4, speeds: [0.5]}\n")
    capsys.readouterr()
    assert main(["validate", str(path)]) == 2
    err = capsys.readouterr().err
    assert "drive.yaml:4:1: drive:" in err and "an envelope: FILE" in err


def test_a_move_named_like_a_bank_move_is_refused(tmp_path, capsys):
    path = drive_library(tmp_path, "{headings: 4, speeds: [0.5]}",
                         moves="moves:\n  drive_090_1: {body: {stride: {x_mm: 40.0}}, "
                               "cycle: {time_s: fastest}}\n")
    capsys.readouterr()
    assert main(["validate", str(path)]) == 2
    err = capsys.readouterr().err
    assert "drive_090_1" in err and "drive:" in err and len(err.strip().splitlines()) == 1


def test_validate_states_the_bank(tmp_path, capsys):
    path = drive_library(tmp_path, "{headings: 4, speeds: [0.5], turns: [0.5]}")
    capsys.readouterr()
    assert main(["validate", str(path)]) == 0
    out = capsys.readouterr().out
    row = _entry(90)
    assert "drive bank: 4 walks (4 headings every 90 deg x speeds 0.5" in out
    assert "2 turns on the spot; 24 transitions between neighbours" in out
    assert f"90 deg {0.5 * row['speed']:.1f} mm/s" in out
    assert "KB for pic18-player (fits" in out and "planning them takes about" in out


@pytest.mark.slow
def test_a_drive_library_exports_for_the_pic18_player(tmp_path, capsys):
    """The bank plans, every move and transition checked (check passes), each move has a
    command, the watchdog is 0.5 s by default, and the manifest says the bank."""
    path = drive_library(tmp_path, "{headings: 4, speeds: [0.5], turns: [0.5]}")
    out = tmp_path / "out"
    assert main(["export", str(path), "-o", str(out), "--target", "pic18-player",
                 "--quiet"]) == 0
    manifest = json.loads((out / "manifest.json").read_text())
    assert manifest["player"]["watchdog"]["s"] == 0.5
    bank = manifest["drive"]["moves"]
    assert set(bank) <= set(manifest["player"]["commands"])
    assert manifest["unplanned_pairs"] == []
    assert bank["drive_090_1"]["speed_mm_s"] == pytest.approx(0.5 * _entry(90)["speed"],
                                                              abs=1e-3)
    capsys.readouterr()
    assert main(["check", str(out), "--robot",
                 str(EXAMPLES / "robots" / "paper-hexapod.yaml")]) == 0


def test_a_drive_library_without_a_watchdog_says_so(tmp_path):
    path = drive_library(tmp_path, "{headings: 4, speeds: [0.5]}",
                         extra="link: {watchdog_s: null}\n")
    assert load_library(path).watchdog_s is None
    assert load_library(drive_library(tmp_path, "{headings: 4, speeds: [0.5]}")
                        ).watchdog_s == 0.5
