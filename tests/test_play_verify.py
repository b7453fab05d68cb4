"""``play`` verifies an export before its first byte, and ``check`` refuses an
inconsistent one as unreadable (exit 2).

Tampered copies of real exports, each tampered the way an edit or a careful forger
would (hashes and checksum recomputed where that is what the case is about): the
emulator on the port must receive no byte, and the error is one line, exit 2.
"""

from __future__ import annotations

import hashlib
import json
import re
import shutil
import subprocess
import sys
import time
from pathlib import Path

import pytest
import yaml
from conftest import EXAMPLES, PAPER_ROBOT, paper_robot_data

from firmware_export.bench.emulators import MaestroEmulator, Ssc32Emulator
from firmware_export.cli.main import main
from firmware_export.routes import MAX_SEGMENTS, routes_for
from firmware_export.table import SegmentRow, crc16_ccitt

#: Each of these tests takes over a second (left out by make test-fast).
pytestmark = pytest.mark.slow

TRIPOD = EXAMPLES / "gaits" / "tripod.yaml"


@pytest.fixture(scope="module")
def walk(tmp_path_factory):
    out = tmp_path_factory.mktemp("walk") / "tripod"
    assert main(["export", str(TRIPOD), "-o", str(out), "--target", "ssc32", "--target",
                 "maestro"]) == 0
    return out


def _copy(src: Path, dst: Path) -> Path:
    shutil.copytree(src, dst)
    return dst


def _manifest(folder: Path) -> dict:
    return json.loads((folder / "manifest.json").read_text())


def _write_manifest(folder: Path, m: dict) -> None:
    (folder / "manifest.json").write_text(json.dumps(m, indent=1))


def _rehash(folder: Path, name: str) -> None:
    """What a careful forger does after editing ``name``: its hash (and the checksum for
    frames.bin) recomputed in the manifest."""
    m = _manifest(folder)
    data = (folder / name).read_bytes()
    m["files"][name] = hashlib.sha256(data).hexdigest()
    if name == "frames.bin":
        m["checksum"]["value"] = f"0x{crc16_ccitt(data):04X}"
    _write_manifest(folder, m)


def _play(folder: Path, protocol: str = "ssc32", robot: Path = PAPER_ROBOT):
    emu_type = Ssc32Emulator if protocol == "ssc32" else MaestroEmulator
    with emu_type() as emu:
        r = subprocess.run([sys.executable, "-m", "firmware_export.cli.main", "play",
                            str(folder), "--port", emu.port, "--protocol", protocol,
                            "--robot", str(robot), "--cycles", "1"],
                           capture_output=True, text=True, timeout=120)
        time.sleep(0.2)
        received = bytes(emu.raw)
    return r, received


def _refused(r, received, *words):
    assert r.returncode == 2, (r.returncode, r.stderr[-1500:])
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("hexaplan: error: "), r.stderr
    assert "Traceback" not in r.stderr
    for w in words:
        assert w in lines[0], lines[0]
    assert received == b"", f"{len(received)} bytes were sent"


def _stream(folder: Path, ext: str) -> Path:
    return next(folder.glob(f"*{ext}"))


def _edit_ssc32(folder: Path, edit) -> None:
    path = _stream(folder, ".ssc32.txt")
    lines = path.read_bytes().split(b"\r")[:-1]
    path.write_bytes(b"".join(edit(k, line) + b"\r" for k, line in enumerate(lines)))


@pytest.mark.parametrize("rehash", [False, True])
def test_a_pulse_outside_the_servo_range_is_never_sent(walk, tmp_path, rehash):
    folder = _copy(walk, tmp_path / "x")
    _edit_ssc32(folder, lambda k, line: re.sub(rb"#0P\d+", b"#0P2499", line) if k == 5
                else line)
    if rehash:
        _rehash(folder, _stream(folder, ".ssc32.txt").name)
    r, received = _play(folder)
    if rehash:
        _refused(r, received, ".ssc32.txt: frame 5: channel 0 gets 2499 us")
    else:
        _refused(r, received, "is not the file the export wrote")


@pytest.mark.parametrize("case", ["every pulse 500", "an injected channel", "no T",
                                  "a frame's T", "channel order"])
def test_a_stream_that_is_not_the_exports_frames_is_never_sent(walk, tmp_path, case):
    folder = _copy(walk, tmp_path / "x")
    if case == "every pulse 500":
        _edit_ssc32(folder, lambda k, line: re.sub(rb"P\d+", b"P500", line))
    elif case == "an injected channel":
        _edit_ssc32(folder, lambda k, line: line.replace(b"T20", b"#31P1500T20"))
    elif case == "no T":
        _edit_ssc32(folder, lambda k, line: line.replace(b"T20", b""))
    elif case == "a frame's T":
        _edit_ssc32(folder, lambda k, line: line.replace(b"T20", b"T40") if k == 3 else line)
    else:
        _edit_ssc32(folder, lambda k, line: re.sub(rb"#0P(\d+)#1P(\d+)", rb"#1P\2#0P\1",
                                                    line))
    _rehash(folder, _stream(folder, ".ssc32.txt").name)
    r, received = _play(folder)
    _refused(r, received, ".ssc32.txt: frame ")


@pytest.mark.parametrize("case", ["a byte short", "a 14-bit target past 7 bits",
                                  "a target 60 us off"])
def test_a_maestro_stream_that_is_not_the_exports_is_never_sent(walk, tmp_path, case):
    folder = _copy(walk, tmp_path / "x")
    path = _stream(folder, ".maestro.bin")
    data = bytearray(path.read_bytes())
    if case == "a byte short":
        del data[100]
    elif case == "a 14-bit target past 7 bits":
        data[4] |= 0x80
    else:
        q = data[3] | (data[4] << 7)
        q += 240
        data[3], data[4] = q & 0x7F, (q >> 7) & 0x7F
    path.write_bytes(bytes(data))
    _rehash(folder, path.name)
    r, received = _play(folder, "maestro")
    _refused(r, received, ".maestro.bin")


@pytest.mark.parametrize("case", ["missing frames", "frames a string", "period 0",
                                  "period 1e9", "negative period", "targets missing",
                                  "segments empty", "next_index past the table",
                                  "a segment past the frames", "from missing",
                                  "repeated key", "loop start after its end",
                                  "loop not the loop segment"])
def test_a_malformed_manifest_is_one_line_and_sends_nothing(walk, tmp_path, case):
    folder = _copy(walk, tmp_path / "x")
    m = _manifest(folder)
    text = None
    if case == "missing frames":
        del m["frames"]
    elif case == "frames a string":
        m["frames"] = str(m["frames"])
    elif case == "period 0":
        m["frame_period_us"] = 0
    elif case == "period 1e9":
        m["frame_period_us"] = 1_000_000_000
    elif case == "negative period":
        m["frame_period_us"] = -20000
    elif case == "targets missing":
        del m["targets"]
    elif case == "segments empty":
        m["segments"] = []
    elif case == "next_index past the table":
        m["segments"][0]["next_index"] = [7]
    elif case == "a segment past the frames":
        m["segments"][-1]["first_frame"] = m["frames"]
    elif case == "from missing":
        del m["segments"][1]["from"]
    elif case == "repeated key":
        text = json.dumps(m).replace('"checksum": {', '"checksum": {"value": "0x0000"}, '
                                     '"checksum": {', 1)
    elif case == "loop start after its end":
        m["loop_start_frame"] = m["loop_end_frame"] + 1
    else:
        m["loop_end_frame"] -= 1
    if text is None:
        _write_manifest(folder, m)
    else:
        (folder / "manifest.json").write_text(text)
    r, received = _play(folder)
    _refused(r, received, "manifest.json")
    # check says the same: unreadable (exit 2), not servo findings (exit 1)
    c = subprocess.run([sys.executable, "-m", "firmware_export.cli.main", "check",
                        str(folder), "--robot", str(PAPER_ROBOT)], capture_output=True,
                       text=True, timeout=120)
    assert c.returncode == 2, (c.returncode, c.stdout, c.stderr)
    if case == "negative period":
        assert "baud" not in r.stderr


@pytest.mark.parametrize("name", ["../../etc/hostname", "/etc/hostname", "sub/x.txt", ".."])
def test_listed_files_outside_the_folder_are_never_read(walk, tmp_path, name):
    folder = _copy(walk, tmp_path / "x")
    m = _manifest(folder)
    m["files"][name] = "0" * 64
    _write_manifest(folder, m)
    r, received = _play(folder)
    _refused(r, received, "plain file names of the folder")


def _robot_file(tmp_path: Path, edit) -> Path:
    data = paper_robot_data()
    edit(data)
    path = tmp_path / "robot.yaml"
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return path


@pytest.mark.parametrize("case", ["a trim", "a direction", "a 40 ms period", "a limit"])
def test_an_export_for_another_calibration_or_period_is_refused(walk, tmp_path, case):
    def edit(data):
        joint = data["legs"]["LM"]["joints"]["femur"]
        if case == "a trim":
            joint["trim_us"] = 12.0
        elif case == "a direction":
            joint["direction"] = -1
        elif case == "a 40 ms period":
            data["servo"]["period_ms"] = 40.0
        else:
            joint["max_deg"] = 50.0
    r, received = _play(walk, robot=_robot_file(tmp_path, edit))
    _refused(r, received, "manifest.json")


def test_frames_beyond_the_limits_are_never_sent_though_every_hash_agrees(walk, tmp_path):
    """frames.bin, its checksum and its hash all rewritten: one servo jumps 40 steps in
    one frame (past its speed limit); the stream is left as it was."""
    folder = _copy(walk, tmp_path / "x")
    data = bytearray((folder / "frames.bin").read_bytes())
    m = _manifest(folder)
    row = m["channels"] * m["pulse_model"]["bytes_per_step"]
    data[10 * row] = min(255, data[10 * row] + 40)
    (folder / "frames.bin").write_bytes(bytes(data))
    _rehash(folder, "frames.bin")
    r, received = _play(folder)
    _refused(r, received, "expected every frame within the robot's limits")
    c = subprocess.run([sys.executable, "-m", "firmware_export.cli.main", "check",
                        str(folder), "--robot", str(PAPER_ROBOT)], capture_output=True,
                       text=True, timeout=120)
    assert c.returncode == 1 and "violations" in c.stdout


def test_a_folder_is_verified_against_a_robot_it_must_be_given(walk):
    r = subprocess.run([sys.executable, "-m", "firmware_export.cli.main", "play", str(walk),
                        "--port", "/dev/null", "--protocol", "ssc32"], capture_output=True,
                       text=True, timeout=60)
    assert r.returncode == 2 and "expected --robot ROBOT.yaml" in r.stderr


def test_the_players_route_limit_is_the_players_alone():
    """A table of 300 segments (more than a one-byte route table names) has routes for a
    host that streams it; a library player's table is refused with the figures."""
    loops, steps = 20, 14                 # 20 loops, each joined to the next by 14 steps
    rows = [SegmentRow("hold:stand", "hold", "stand", "stand", 0, 1, (0, 1))]
    for i in range(loops):
        at = len(rows)
        rows.append(SegmentRow(f"loop:m{i}", "loop", f"m{i}", f"m{i}", at, 1, (at, at + 1)))
        for k in range(steps):
            last = k == steps - 1
            nxt = ((at + steps + 1) % (loops * (steps + 1) + 1) or 1) if last else at + k + 2
            rows.append(SegmentRow(f"m{i}->m{i + 1}.{k}", "transition", f"m{i}",
                                   f"m{(i + 1) % loops}", at + k + 1, 1, (nxt,)))
    rows_t = tuple(rows)
    assert len(rows_t) == 301
    streamed = routes_for(rows_t, "big", None, None)
    assert len(streamed.goals) == loops + 1 and len(streamed.table) == 301
    # the route from m0's loop towards m3 takes the steps to m1 (no other way there)
    m0 = 1
    assert rows_t[streamed.table[m0][streamed.goals.index("m3")]].name == "m0->m1.0"
    with pytest.raises(Exception, match=f"301 segments; expected 1 to {MAX_SEGMENTS}"):
        routes_for(rows_t, "big", None, MAX_SEGMENTS)
    assert len(rows_t) > MAX_SEGMENTS


@pytest.fixture(scope="module")
def small_library(tmp_path_factory):
    """A one-move library exported for the SSC-32 (holds, the move, the pose blends)."""
    tmp = tmp_path_factory.mktemp("lib")
    lib = tmp / "one.yaml"
    lib.write_text(yaml.safe_dump({
        "name": "one", "robot": str(PAPER_ROBOT), "stand": {}, "rest": {"height_mm": 55.0},
        "defaults": {"pattern": {"type": "tripod"}, "cycle": {"time_s": "fastest"},
                     "swing": {"step_height_mm": 30.0}},
        "moves": {"forward": {"body": {"stride": {"x_mm": 60.0}}}},
        "transitions": {"pairs": []}}, sort_keys=False))
    out = tmp / "out"
    assert main(["export", str(lib), "-o", str(out), "--target", "ssc32"]) == 0
    return out


@pytest.mark.parametrize("case", ["a loop inside a segment", "a loop from frame 3",
                                  "a gap between segments", "a hold that moves"])
def test_a_librarys_inconsistent_table_is_unreadable(small_library, tmp_path, case):
    folder = _copy(small_library, tmp_path / "x")
    m = _manifest(folder)
    segs = m["segments"]
    if case == "a loop inside a segment":
        loop = next(s for s in segs if s["kind"] == "loop")
        m["loop_start_frame"], m["loop_end_frame"] = loop["first_frame"], \
            loop["first_frame"] + loop["frames"] // 2
    elif case == "a loop from frame 3":
        m["loop_start_frame"] = 3
    elif case == "a gap between segments":
        segs[2]["first_frame"] += 1
        segs[2]["frames"] -= 1
    else:
        hold = next(s for s in segs if s["kind"] == "hold")
        start = next(s for s in segs if s["kind"] == "start")
        hold["first_frame"], hold["frames"] = start["first_frame"], start["frames"]
    _write_manifest(folder, m)
    c = subprocess.run([sys.executable, "-m", "firmware_export.cli.main", "check",
                        str(folder), "--robot", str(PAPER_ROBOT)], capture_output=True,
                       text=True, timeout=120)
    assert c.returncode == 2, (c.stdout, c.stderr)
    assert len(c.stderr.strip().splitlines()) == 1 and "manifest.json" in c.stderr
    r, received = _play(folder)
    _refused(r, received, "manifest.json")
