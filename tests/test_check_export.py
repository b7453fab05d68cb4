"""``check`` of an export folder verifies it before trusting it: any inconsistency is exit 2
(unreadable), one line, never a traceback and never a report of servo violations."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys

import pytest
from conftest import EXAMPLES, PAPER_ROBOT

from firmware_export.cli.main import main

LIBRARY = EXAMPLES / "library" / "moves.yaml"
TRIPOD = EXAMPLES / "gaits" / "tripod.yaml"


@pytest.fixture(scope="module")
def exports(tmp_path_factory):
    """A library export (three of the example's moves, three transitions, a pose) and a
    walk export, made once."""
    root = tmp_path_factory.mktemp("exports")
    text = LIBRARY.read_text()
    head, _, _ = text.partition("\nmoves:")
    small = root / "small.yaml"
    small.write_text(head.replace("../", f"{EXAMPLES}/") + """
moves:
  forward: {body: {stride: {x_mm: 60.0}}}
  backward: {body: {stride: {x_mm: -60.0}}}
  turn_left: {body: {stride: {yaw_deg: 12.0}}}
transitions:
  pairs: [[forward, turn_left], [forward, backward], [backward, forward]]
""")
    assert main(["export", str(small), "-o", str(root / "library"), "--target", "pic18",
                 "--target", "ssc32"]) == 0
    assert main(["export", str(TRIPOD), "-o", str(root / "walk"), "--target", "pic18"]) == 0
    return root


def _copy(exports, which, tmp_path):
    out = tmp_path / which
    shutil.copytree(exports / which, out)
    return out


def _edit(folder, change):
    path = folder / "manifest.json"
    manifest = json.loads(path.read_text())
    change(manifest)
    path.write_text(json.dumps(manifest, indent=2))


def _check(folder, capsys):
    capsys.readouterr()
    code = main(["check", str(folder), "--robot", str(PAPER_ROBOT)])
    out = capsys.readouterr()
    return code, out.out + out.err


def _seg(name):
    def find(m):
        return next(s for s in m["segments"] if s["name"] == name)
    return find


def _orphan(manifest):
    """Cut every link into one segment whose predecessors all have other successors."""
    segs = manifest["segments"]
    for k in range(1, len(segs)):
        into = [s for s in segs if k in s["next_index"]]
        if into and all(len(s["next_index"]) > 1 for s in into):
            for s in into:
                s["next_index"].remove(k)
            return
    raise AssertionError("no segment to cut off")


LIBRARY_CASES = {
    "table cut short": (lambda m: m["segments"].pop(), "segment"),
    "segments overlap": (lambda m: m["segments"][3].update(first_frame=m["segments"][3]
                                                            ["first_frame"] - 1),
                         "segments.3.first_frame"),
    "a gap between segments": (lambda m: m["segments"][3].update(
        first_frame=m["segments"][3]["first_frame"] + 1), "segments.3.first_frame"),
    "a segment without successors": (lambda m: m["segments"][2].update(next_index=[]),
                                     "segments.2.next_index"),
    "a loop labelled a hold": (lambda m: _seg("loop:forward")(m).update(
        kind="hold", name="hold:forward"), ".kind"),
    "a loop of kind hold": (lambda m: _seg("loop:forward")(m).update(kind="hold"), ".kind"),
    "a hold of kind loop": (lambda m: _seg("hold:stand")(m).update(kind="loop"), ".kind"),
    "an unknown move": (lambda m: m["segments"][3].update(to="moonwalk"), "segments.3.to"),
    "an unreachable segment": (lambda m: _orphan(m), "segments."),
}


@pytest.mark.slow
@pytest.mark.parametrize("case", sorted(LIBRARY_CASES))
def test_a_broken_segment_table_is_unreadable(exports, tmp_path, capsys, case):
    change, key = LIBRARY_CASES[case]
    folder = _copy(exports, "library", tmp_path)
    _edit(folder, change)
    code, text = _check(folder, capsys)
    assert code == 2, text
    assert len(text.strip().splitlines()) == 1 and "Traceback" not in text
    assert "manifest.json" in text and key in text, text


def test_the_unbroken_exports_pass(exports, tmp_path, capsys):
    for which in ("library", "walk"):
        code, text = _check(_copy(exports, which, tmp_path), capsys)
        assert code == 0, text


ROBOT_CASES = {
    "direction flipped": (lambda m: m["servo_order"][4].update(
        direction=-m["servo_order"][4]["direction"]), "servo_order.4.direction"),
    "channels swapped": (lambda m: (m["servo_order"][0].update(channel=1),
                                    m["servo_order"][1].update(channel=0)),
                         "servo_order.1.channel"),
    "a channel moved": (lambda m: m["servo_order"][5].update(channel=40),
                        "servo_order.6.channel"),
    "another centre": (lambda m: m["servo_order"][7].update(center_us=1520.0),
                       "servo_order.7.center_us"),
    "another deg per us": (lambda m: m["servo_order"][2].update(deg_per_us=0.09),
                           "servo_order.2.deg_per_us"),
    "another trim": (lambda m: m["servo_order"][9].update(trim_us=3.0), "servo_order.9.trim_us"),
    "another zero": (lambda m: m["servo_order"][3].update(zero_deg=1.0),
                     "servo_order.3.zero_deg"),
    "another step": (lambda m: m["pulse_model"].update(step_us=5.0), "pulse_model.step_us"),
    "another pulse start": (lambda m: m["pulse_model"].update(pulse_min_us=901.0),
                            "pulse_model.pulse_min_us"),
    "another robot": (lambda m: m.update(robot="other-hexapod"), "robot"),
    "another format": (lambda m: m.update(format_version=1), "format_version"),
    "servo order of another robot": (lambda m: m["servo_order"].reverse(), "servo_order.0"),
}


@pytest.mark.parametrize("case", sorted(ROBOT_CASES))
def test_a_manifest_for_another_robot_is_refused(exports, tmp_path, capsys, case):
    change, key = ROBOT_CASES[case]
    folder = _copy(exports, "walk", tmp_path)
    _edit(folder, change)
    code, text = _check(folder, capsys)
    assert code == 2 and len(text.strip().splitlines()) == 1, text
    assert key in text, text


@pytest.mark.parametrize("name", ["tripod.h", "tripod.inc", "frames.csv"])
def test_a_file_whose_hash_no_longer_matches_is_refused(exports, tmp_path, capsys, name):
    folder = _copy(exports, "walk", tmp_path)
    with open(folder / name, "ab") as fh:
        fh.write(b"/* edited */\n")
    code, text = _check(folder, capsys)
    assert code == 2 and f"files.{name}" in text and "not the file the export wrote" in text


def test_a_missing_listed_file_is_refused(exports, tmp_path, capsys):
    folder = _copy(exports, "library", tmp_path)
    (folder / "moves.ssc32.txt").unlink()
    code, text = _check(folder, capsys)
    assert code == 2 and "moves.ssc32.txt" in text and "file not found" in text


@pytest.mark.parametrize("text", ["[" * 100_000 + "]" * 100_000,
                                  '{"frames": ' + "9" * 5000 + "}",
                                  '{"frames": NaN}', '{"a": 1e999999}'])
def test_a_hostile_manifest_is_one_line(exports, tmp_path, capsys, text):
    folder = _copy(exports, "walk", tmp_path)
    (folder / "manifest.json").write_text(text)
    code, out = _check(folder, capsys)
    assert code == 2 and len(out.strip().splitlines()) == 1 and "Traceback" not in out, out


@pytest.mark.parametrize("name", ["frames.bin", "manifest.json", "tripod.h"])
def test_a_fifo_in_place_of_a_file_does_not_block(exports, tmp_path, name):
    folder = _copy(exports, "walk", tmp_path)
    (folder / name).unlink()
    os.mkfifo(folder / name)
    out = subprocess.run([sys.executable, "-m", "firmware_export.cli.main", "check",
                          str(folder), "--robot", str(PAPER_ROBOT)], capture_output=True,
                         text=True, timeout=120)
    assert out.returncode == 2, out.stderr
    assert "FIFO" in out.stderr and len(out.stderr.strip().splitlines()) == 1
