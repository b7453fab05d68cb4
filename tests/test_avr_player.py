"""The AVR library player on an ATmega2560 in simavr, commanded on UART0.

Everything asserted about the running player comes from a C harness against libsimavr
(tests/simavr_harness.c): the cycle of every port change and of every byte sent on TX,
with command bytes given to UART0 at chosen cycles. Expected values come from the export's
own CSV of pulses in µs (``<name>_avr-player.csv``), its manifest and the Arduino core's
pin table.
"""

from __future__ import annotations

import csv
import json
import os
import re
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest
from conftest import EXAMPLES, PAPER_ROBOT, need, route_path, slow_library

from firmware_export.cli.main import main

FRAME = 320_000                     # 20 ms at 16 MHz
CYCLES_PER_US = 16
HEADERS = Path("/usr/include/simavr/sim_avr.h")
MEGA_VARIANT = Path("/usr/share/arduino/hardware/arduino/avr/variants/mega/pins_arduino.h")
LIBRARY = EXAMPLES / "library" / "moves.yaml"


def _need_file(path: Path, package: str) -> None:
    if not path.exists():
        if os.environ.get("CI"):
            pytest.fail(f"{path} is required in CI (.ci/run installs {package})")
        pytest.skip(f"{path} not installed ({package})")


@pytest.fixture(scope="module")
def harness(tmp_path_factory):
    gcc = need("gcc")
    need("simavr")
    _need_file(HEADERS, "libsimavr-dev")
    exe = tmp_path_factory.mktemp("harness") / "simavr_harness"
    subprocess.run([gcc, "-O2", "-Wall", "-Wextra", "-Werror", f"-I{HEADERS.parent}", "-o",
                    str(exe), str(Path(__file__).with_name("simavr_harness.c")), "-lsimavr",
                    "-lelf"], check=True, capture_output=True, timeout=300)
    return exe


@pytest.fixture(scope="module")
def library_player(tmp_path_factory):
    need("avr-gcc")
    out = tmp_path_factory.mktemp("avr") / "moves"
    assert main(["export", str(LIBRARY), "-o", str(out), "--target", "avr-player"]) == 0
    return out


class Run:
    """One simavr run: port changes, TX bytes, and per channel its pulses."""

    def __init__(self, folder: Path, log: str):
        self.manifest = json.loads((folder / "manifest.json").read_text())
        self.log = log
        pins = self.manifest["player"]["pins"]
        self.labels = list(pins)
        where = {(p["port"][1], int(p["port"][2])): k for k, p in enumerate(pins.values())}
        self.tx: list[tuple[int, int]] = []
        rises: list[list[int]] = [[] for _ in pins]
        falls: list[list[int]] = [[] for _ in pins]
        level = {}
        for line in log.splitlines():
            kind, *rest = line.split()
            if kind == "T":
                self.tx.append((int(rest[0]), int(rest[1])))
                continue
            if kind != "P":
                continue
            cycle, port, value = int(rest[0]), rest[1], int(rest[2])
            for bit in range(8):
                k = where.get((port, bit))
                if k is None:
                    continue
                high = bool(value >> bit & 1)
                if high != level.get(k, False):
                    (rises if high else falls)[k].append(cycle)
                level[k] = high
        n = min(min(len(r) for r in rises), min(len(f) for f in falls))
        self.rise = np.array([r[:n] for r in rises]).T          # (frames, channels)
        self.fall = np.array([f[:n] for f in falls]).T
        self.width = self.fall - self.rise
        self.first_rise = int(self.rise[0, 0])

    def names(self) -> list[str]:
        return [self.manifest["segments"][s]["name"] for _, s in self.tx]


def run(harness, folder: Path, frames: int, sends=(), watch=()) -> Run:
    """Run player.elf for ``frames`` frames after the first; ``sends``: (frame, byte).

    ``watch``: program addresses (bytes) whose execution the harness logs ("W cycle addr")."""
    first = 350_000                                   # frame 0 rises near cycle 344,000
    (folder / "inputs.txt").write_text("".join(f"{first + int(f * FRAME)} {b}\n"
                                               for f, b in sends))
    env = {**os.environ, "HARNESS_WATCH": ",".join(f"{a:x}" for a in watch)}
    subprocess.run([str(harness), "player.elf", str(first + frames * FRAME), "inputs.txt",
                    "run.log"], cwd=folder, check=True, capture_output=True, timeout=900,
                   env=env)
    return Run(folder, (folder / "run.log").read_text())


def target_values(folder: Path, target: str, unit: str) -> np.ndarray:
    """(frames, channels) the export's CSV of ``target``'s values (columns ``*_<unit>``)."""
    (path,) = folder.glob(f"*_{target}.csv")
    with open(path) as f:
        rows = list(csv.reader(f))
    assert rows[0][2].endswith(f"_{unit}")
    return np.array([[int(v) for v in r[2:]] for r in rows[1:]])


def pulses_us(folder: Path) -> np.ndarray:
    """(frames, channels) the export's CSV of the player's pulses [µs]."""
    return target_values(folder, "avr-player", "us")


def frames_from_reports(starts: np.ndarray, tx: list[tuple[int, int]],
                        segments: list[dict]) -> np.ndarray:
    """The table frame each played frame (starting at ``starts``) should be, from the
    reported segments alone (before any report: the first frame, held)."""
    out = []
    for j, start in enumerate(starts):
        started = [(c, s) for c, s in tx if c < start]
        if not started:
            out.append(0)
            continue
        c, s = started[-1]
        j0 = int(np.searchsorted(starts, c))
        out.append(segments[s]["first_frame"] + min(j - j0, segments[s]["frames"] - 1))
    return np.array(out)


def expected_frames(r: Run) -> np.ndarray:
    """The table frame each played frame should be, from the reported segments alone."""
    return frames_from_reports(r.rise[:, 0], r.tx, r.manifest["segments"])


def check_play(folder: Path, r: Run) -> None:
    """Frames 20 ms apart without drift, widths the CSV's, segments a path of the graph."""
    period = np.diff(r.rise[:, 0])
    assert np.all(np.abs(period - FRAME) <= 16), (period.min(), period.max())
    drift = r.rise[-1, 0] - r.rise[0, 0] - FRAME * (len(r.rise) - 1)
    assert abs(drift) <= 16, drift
    assert np.all(np.abs(np.diff(r.rise, axis=0) - FRAME) <= 16)    # every channel
    want = pulses_us(folder)[expected_frames(r)] * CYCLES_PER_US
    err = np.abs(r.width - want)
    assert err.max() <= CYCLES_PER_US, (err.max(), np.unravel_index(err.argmax(), err.shape))
    assert err.max() == 0                        # on the grid to the cycle
    segs = r.manifest["segments"]
    order = [s for _, s in r.tx]
    for a, b in zip(order, order[1:], strict=False):
        assert b in segs[a]["next_index"], (segs[a]["name"], segs[b]["name"])


def test_the_avr_player_walks_the_tour_on_commands(harness, library_player):
    """forward, turn_left, crab_right (sent during a transition), wave_forward, stop, with an
    unknown byte and a command replaced before it took effect."""
    manifest = json.loads((library_player / "manifest.json").read_text())
    cmd = manifest["player"]["commands"]
    frames = {s["name"]: s["frames"] for s in manifest["segments"]}
    stand = manifest["player"]["stand_frames"]
    f_at = stand + 5
    t_at = f_at + 1 + frames["start:forward"] + frames["loop:forward"] + 10
    in_transition = t_at + frames["loop:forward"] + 20
    bw_at = in_transition + 400
    stop_at = bw_at + 400
    total = stop_at + 300
    sends = [(f_at - 3, ord("#")),                   # no such command: ignored
             (f_at, ord(cmd["forward"])),
             (t_at, ord(cmd["turn_left"])),
             (in_transition, ord(cmd["crab_right"])),
             # replaced in the same frame: both bytes inside frame bw_at, so no segment
             # boundary (at a frame's start) can fall between them
             (bw_at + 0.3, ord(cmd["backward"])),
             (bw_at + 0.5, ord(cmd["wave_forward"])),
             (stop_at, ord(cmd["stand"]))]
    r = run(harness, library_player, total, sends)
    check_play(library_player, r)
    seq = r.names()
    assert seq[0] == "hold:stand"
    # held at power-up for stand_frames frames, then hold:stand reported
    assert r.tx[0][0] - r.first_rise == pytest.approx(stand * FRAME, abs=FRAME)
    start_at = next(c for c, s in r.tx if manifest["segments"][s]["name"] == "start:forward")
    assert start_at > r.first_rise + f_at * FRAME        # not started by the '#'
    for frame, goal in ((f_at, "forward"), (t_at, "turn_left"), (in_transition, "crab_right"),
                        (bw_at + 0.5, "wave_forward"), (stop_at, "stand")):
        at = 350_000 + frame * FRAME
        before = [(c, s) for c, s in r.tx if c < at]
        start = manifest["segments"][before[-1][1]]["name"]
        path = route_path(manifest, start, goal)
        after = [manifest["segments"][s]["name"] for c, s in r.tx if c >= at]
        assert path and after[:len(path)] == path, (goal, after[:len(path)], path)
        bound = sum(frames[n] for n in [start, *path[:-1]])
        reached = next(c for c, s in r.tx if c >= at
                       and manifest["segments"][s]["name"] == path[-1])
        assert reached - at <= (bound + 1) * FRAME
    assert "loop:backward" not in seq and "forward->backward" not in seq
    assert "forward->turn_left" in seq and "turn_left->crab_right" in seq
    # crab_right to wave_forward by the routes' fastest way (its transition, or its stop and
    # the wave's start when those are shorter: the loop above checked it is the route's)
    assert "loop:wave_forward" in seq and "stop:wave_forward" in seq
    assert seq[-1] == "hold:stand"
    # after the stop: the standing pose held to the end
    held = r.width[r.rise[:, 0] > r.tx[-1][0] + FRAME]
    assert held.shape[0] > 10 and np.all(held == held[0])
    by = {s["name"]: s for s in manifest["segments"]}
    stand_row = by[manifest["player"]["goals"]["stand"]]
    assert np.array_equal(held[0], pulses_us(library_player)[stand_row["first_frame"]] * 16)


def test_a_sequence_plays_its_chain_once_and_holds(harness, tmp_path):
    need("avr-gcc")
    out = tmp_path / "tour"
    assert main(["export", str(LIBRARY), "--sequence", "tour", "-o", str(out), "--target",
                 "avr-player"]) == 0
    manifest = json.loads((out / "manifest.json").read_text())
    r = run(harness, out, manifest["player"]["stand_frames"] + manifest["frames"] + 30)
    check_play(out, r)
    assert [s for _, s in r.tx] == list(range(len(manifest["segments"])))
    assert np.all(r.width[-20:] == pulses_us(out)[-1] * 16)


def test_a_pin_map_drives_those_port_pins(harness, tmp_path):
    """Pins on ports A, L (written with sts) and F; the manifest names both numbers."""
    need("avr-gcc")
    pins = [22, 23, 24, 25, 26, 27, 28, 29, 49, 48, 47, 46, 45, 44, 43, 42, 55, 54]
    text = PAPER_ROBOT.read_text()
    labels = [f"{leg}_{j}" for leg in ("LF", "LM", "LR", "RF", "RM", "RR")
              for j in ("coxa", "femur", "tibia")]
    text = text.replace("controllers:\n", "controllers:\n  avr_player:\n    pins: {"
                        + ", ".join(f"{lab}: {p}" for lab, p in zip(labels, pins, strict=True))
                        + "}\n", 1)
    robot = tmp_path / "robot.yaml"
    robot.write_text(text)
    lib = tmp_path / "lib.yaml"
    lib.write_text(LIBRARY.read_text().replace("robot: ../robots/paper-hexapod.yaml",
                                               f"robot: {robot}").replace(
        "../envelopes/", f"{EXAMPLES / 'envelopes'}/"))
    assert f"robot: {robot}" in lib.read_text()
    out = tmp_path / "out"
    assert main(["export", str(lib), "--sequence", "tour", "-o", str(out), "--target",
                 "avr-player"]) == 0
    manifest = json.loads((out / "manifest.json").read_text())
    got = manifest["player"]["pins"]
    assert got["LF_coxa"] == {"arduino": 22, "port": "PA0"}
    assert got["LR_tibia"] == {"arduino": 49, "port": "PL0"}
    assert got["RR_coxa"] == {"arduino": 42, "port": "PL7"}
    assert got["RR_femur"] == {"arduino": 55, "port": "PF1"}
    assert got["RR_tibia"] == {"arduino": 54, "port": "PF0"}
    r = run(harness, out, 60)
    check_play(out, r)


def test_the_pin_map_is_the_arduino_mega_variant():
    """Every Mega pin's port and bit as the Arduino core's variants/mega/pins_arduino.h."""
    from firmware_export.codegen.avr.avr_pins import MEGA_PINS

    _need_file(MEGA_VARIANT, "arduino-core-avr")
    text = MEGA_VARIANT.read_text()
    ports = re.search(r"digital_pin_to_port_PGM\[\] = \{(.*?)\};", text, re.S).group(1)
    bits = re.search(r"digital_pin_to_bit_mask_PGM\[\] = \{(.*?)\};", text, re.S).group(1)
    strip = re.compile(r"//[^\n]*")
    port_list = re.findall(r"\bP([A-L])\b", strip.sub("", ports))
    bit_list = [int(b) for b in re.findall(r"_BV\(\s*(\d)\s*\)", strip.sub("", bits))]
    assert len(port_list) == len(bit_list) == 70
    assert {n: (p, b) for n, (p, b) in enumerate(zip(port_list, bit_list, strict=True))} \
        == MEGA_PINS


@pytest.mark.slow
@pytest.mark.parametrize(("pins", "message"), [
    ({"LF_coxa": 0}, "LF_coxa: got pin 0: it is USART0 RX"),
    ({"LF_coxa": 70}, "LF_coxa: got pin 70; expected an Arduino Mega pin"),
    ({"LF_femur": 22}, "each pin once (22 for LF_coxa and LF_femur)"),
    ({"LF_coxa": True}, "pins.LF_coxa"),
    ("five ports", "the pins use ports A, B, C, D, E, 15 cycles a 1 µs tick to write; "
                   "expected at most 12"),
    ("four with L", "the pins use ports A, C, D, L, 13 cycles"),
])
def test_bad_pin_maps_are_refused_at_their_line(tmp_path, capsys, pins, message):
    numbers = dict(zip([f"{leg}_{j}" for leg in ("LF", "LM", "LR", "RF", "RM", "RR")
                        for j in ("coxa", "femur", "tibia")], range(22, 40), strict=True))
    if pins == "five ports":
        numbers.update(RM_tibia=38, RR_femur=10, RR_tibia=2)   # PD7, PB4, PE4
    elif pins == "four with L":
        numbers.update(RR_tibia=49)                      # PL0 in place of PG2
    else:
        numbers.update(pins)
    body = ", ".join(f"{k}: {'true' if v is True else v}" for k, v in numbers.items())
    robot = tmp_path / "robot.yaml"
    robot.write_text(PAPER_ROBOT.read_text().replace(
        "controllers:\n", f"controllers:\n  avr_player:\n    pins: {{{body}}}\n", 1))
    lib = tmp_path / "lib.yaml"
    lib.write_text(LIBRARY.read_text().replace("robot: ../robots/paper-hexapod.yaml",
                                               f"robot: {robot}").replace(
        "../envelopes/", f"{EXAMPLES / 'envelopes'}/"))
    capsys.readouterr()
    code = main(["export", str(lib), "--sequence", "tour", "-o", str(tmp_path / "o"),
                 "--target", "avr-player"])
    err = capsys.readouterr().err
    assert code == 2 and message in err, err
    assert re.search(r"robot\.yaml:\d+:\d+: controllers\.avr_player\.pins", err), err
    assert len(err.strip().splitlines()) == 1 and not (tmp_path / "o").exists()


def test_a_walk_is_refused_in_one_line(tmp_path, capsys):
    capsys.readouterr()
    code = main(["export", str(EXAMPLES / "gaits" / "tripod.yaml"), "-o", str(tmp_path / "o"),
                 "--target", "avr-player"])
    err = capsys.readouterr().err
    assert code == 2 and "got 'avr-player' for one walk" in err
    assert len(err.strip().splitlines()) == 1 and not (tmp_path / "o").exists()


@pytest.mark.slow
def test_a_library_too_large_for_the_flash_is_refused_with_the_figures(tmp_path, capsys):
    """Eight moves of 30 s cycles, raw (``--no-compress``): over 12,000 frames of 36 bytes,
    refused before anything is written, with the frames that fit the 253,952 bytes below
    the boot loader less the 4,096 kept for the code."""
    lib = slow_library(tmp_path / "slow.yaml", "abcdefgh", 30.0)
    capsys.readouterr()
    code = main(["export", str(lib), "-o", str(tmp_path / "out"), "--target", "avr-player",
                 "--no-compress"])
    err = capsys.readouterr().err
    m = re.search(r"avr-player \(ATmega2560\): the (\d+)-frame table needs (\d+) bytes of "
                  r"flash; expected at most 249856 bytes, which hold (\d+) frames", err)
    assert code == 2 and m, err
    frames, need_bytes, fit = map(int, m.groups())
    segments, goals = 8 * 3 + 1, 8 + 1
    extra = 4 * segments + segments * goals + 128
    assert need_bytes == frames * 36 + extra and fit == (249856 - extra) // 36
    assert not (tmp_path / "out").exists()


def test_check_verifies_the_player_folder(library_player, tmp_path, capsys):
    copy = tmp_path / "copy"
    shutil.copytree(library_player, copy)
    assert main(["check", str(copy), "--robot", str(PAPER_ROBOT)]) == 0
    (copy / "pulse.S").write_text((copy / "pulse.S").read_text().replace("nop", "nop\n nop", 1))
    capsys.readouterr()
    assert main(["check", str(copy), "--robot", str(PAPER_ROBOT)]) == 2
    assert "pulse.S" in capsys.readouterr().err


def test_play_commands_the_player_in_simavr_through_a_terminal(harness, library_player):
    """``hexaplan play --protocol avr-player`` on the pseudo-terminal of UART0 of the
    firmware running in simavr (at real time): forward, then turn_left, then stand."""
    import signal
    import sys

    sim = subprocess.Popen([str(harness), "player.elf", str(120 * 16_000_000), "-pty",
                            "pty.log"], cwd=library_player, stdout=subprocess.PIPE, text=True)
    try:
        port = sim.stdout.readline().split()[1]
        r = subprocess.run([sys.executable, "-m", "firmware_export.cli.main", "play",
                            str(library_player), "--port", port, "--protocol", "avr-player",
                            "--robot", str(PAPER_ROBOT),
                            "--moves", "forward,turn_left"], capture_output=True, text=True,
                           timeout=120)
    finally:
        sim.send_signal(signal.SIGTERM)
        sim.wait(timeout=30)
    assert r.returncode == 0, r.stderr
    assert "player: loop:turn_left" in r.stdout and "player: hold:stand" in r.stdout
    played = Run(library_player, (library_player / "pty.log").read_text())
    check_play(library_player, played)
    seq = played.names()
    assert seq[:3] == ["hold:stand", "start:forward", "loop:forward"], seq
    assert "forward->turn_left" in seq and seq[-1] == "hold:stand"
    reported = [line.split(": ", 1)[1] for line in r.stdout.splitlines()
                if line.startswith("player: ")]
    assert reported == seq[1:] or reported == seq, (reported, seq)


@pytest.mark.parametrize(("span_us", "fits"), [(1790, True), (1791, False)])
def test_the_pulse_stream_must_fit_the_ram(span_us, fits):
    """A frame whose pulses span s µs needs s + 1 ticks and the rise: (s + 2) x 4 bytes on
    the default pins' four ports, against 8,192 - 1,024 = 7,168 bytes: 1,790 µs fits
    (7,168 bytes), 1,791 does not (7,172)."""
    from fractions import Fraction

    from firmware_export.table import FrameTable, SegmentRow
    from firmware_export.targets import get_target
    from firmware_export.targets.avr_player import AvrPlayerSpec
    from firmware_export.targets.base import Grid, TargetJob
    from gaits.infra.errors import HexaplanError

    steps = np.full((2, 18), 100, dtype=np.int64)
    steps[1, 5] += span_us
    rows = (SegmentRow("hold:stand", "hold", "stand", "stand", 0, 1, (0, 1)),
            SegmentRow("pose:x", "pose", "stand", "stand", 1, 1, (0,)))
    labels = tuple(f"{leg}_{j}" for leg in ("LF", "LM", "LR", "RF", "RM", "RR")
                   for j in ("coxa", "femur", "tibia"))
    table = FrameTable("wide", steps, tuple(range(18)), labels, 0, 1, 20000, Fraction(500),
                       Fraction(1), 2500, rows)
    job = TargetJob(table, Grid("avr-player", 500.0, 1.0, 2500, "us", 500), None,
                    AvrPlayerSpec(), "wide.yaml", "test", 0.02, None)
    target = get_target("avr-player")
    if fits:
        assert target.memory(job, None, 0).fits
    else:
        with pytest.raises(HexaplanError, match=r"a frame's pulses span 1791 µs, a 7172-byte "
                                                r"stream; expected at most 7168 bytes"):
            target.memory(job, None, 0)


@pytest.mark.slow
def test_two_players_in_one_export_are_refused(tmp_path, capsys):
    capsys.readouterr()
    code = main(["export", str(LIBRARY), "--sequence", "tour", "-o", str(tmp_path / "o"),
                 "--target", "pic18-player", "--target", "avr-player"])
    err = capsys.readouterr().err
    assert code == 2 and "got 'pic18-player' and 'avr-player': both describe the manifest's "\
        "'player' section" in err, err
    assert not (tmp_path / "o").exists()


ARDUINO_AVR = Path("/usr/share/arduino/hardware/arduino/avr")


def arduino_ide_build(ino: Path, elf: Path, mcu: str, board: str, variant: str,
                      build: Path) -> None:
    """``ino`` compiled as the Arduino IDE compiles a sketch (platform.txt's flags,
    Arduino.h first, C++, LTO, linked with the core's archive) into ``elf``."""
    build.mkdir()
    flags = [f"-mmcu={mcu}", "-DF_CPU=16000000L", "-DARDUINO=10819", f"-D{board}",
             "-DARDUINO_ARCH_AVR", f"-I{ARDUINO_AVR / 'cores' / 'arduino'}",
             f"-I{ARDUINO_AVR / 'variants' / variant}"]
    c_flags = ["-c", "-g", "-Os", "-w", "-std=gnu11", "-ffunction-sections", "-fdata-sections",
               "-flto", "-fno-fat-lto-objects"]
    cpp_flags = ["-c", "-g", "-Os", "-w", "-std=gnu++11", "-fpermissive", "-fno-exceptions",
                 "-ffunction-sections", "-fdata-sections", "-fno-threadsafe-statics",
                 "-Wno-error=narrowing", "-flto"]
    objects = []
    for src in sorted((ARDUINO_AVR / "cores" / "arduino").glob("*.c*")):
        obj = build / f"{src.name}.o"
        cmd = (["avr-gcc", *c_flags] if src.suffix == ".c" else ["avr-g++", *cpp_flags])
        r = subprocess.run([*cmd, *flags, str(src), "-o", str(obj)], capture_output=True)
        if r.returncode == 0:      # (Debian's avr-g++ 5.4 cannot build WString.cpp; unused)
            objects.append(str(obj))
    subprocess.run(["avr-gcc-ar", "rcs", str(build / "core.a"), *objects], check=True)
    sketch = build / "sketch.cpp"      # what the IDE's preprocessor makes of the .ino
    sketch.write_text(f'#include <Arduino.h>\n#line 1 "{ino.name}"\n' + ino.read_text())
    subprocess.run(["avr-g++", *cpp_flags, *flags, str(sketch), "-o", str(build / "sketch.o")],
                   check=True, capture_output=True)
    subprocess.run(["avr-gcc", "-w", "-Os", "-g", "-flto", "-fuse-linker-plugin",
                    "-Wl,--gc-sections", f"-mmcu={mcu}", "-o", str(elf),
                    str(build / "sketch.o"), str(build / "core.a"), "-lm"],
                   check=True, capture_output=True)


def test_the_sketch_builds_as_the_arduino_ide_builds_it_and_plays_the_same(harness, tmp_path):
    """player.ino compiled as the Arduino IDE compiles a Mega sketch (platform.txt's flags,
    Arduino.h first, C++, LTO, linked with the core's archive), run in simavr: every pulse
    is the CSV's to the cycle, frames 320,000 cycles apart, the sequence's chain reported."""
    need("avr-g++")
    _need_file(ARDUINO_AVR / "cores" / "arduino" / "Arduino.h", "arduino-core-avr")
    out = tmp_path / "tour"
    assert main(["export", str(LIBRARY), "--sequence", "tour", "-o", str(out), "--target",
                 "avr-player", "--quiet"]) == 0
    arduino_ide_build(out / "player.ino", out / "player.elf", "atmega2560",
                      "ARDUINO_AVR_MEGA2560", "mega", tmp_path / "build")
    manifest = json.loads((out / "manifest.json").read_text())
    r = run(harness, out, manifest["player"]["stand_frames"] + 120)
    check_play(out, r)
    assert [s for _, s in r.tx] == list(range(len(r.tx))) and len(r.tx) >= 3


def test_the_mega_figures_are_the_arduino_cores():
    """The flash budget is boards.txt's upload.maximum_size for the Mega 2560, and the
    avrdude line its upload protocol and speed."""
    from firmware_export.targets.avr_player import FLASH_BYTES, FLASH_COMMAND

    boards = ARDUINO_AVR / "boards.txt"
    _need_file(boards, "arduino-core-avr")
    got = dict(line.split("=", 1) for line in boards.read_text().splitlines()
               if line.startswith("mega.menu.cpu.atmega2560.upload."))
    assert int(got["mega.menu.cpu.atmega2560.upload.maximum_size"]) == FLASH_BYTES
    assert f"-c {got['mega.menu.cpu.atmega2560.upload.protocol']} " in FLASH_COMMAND
    assert f"-b {got['mega.menu.cpu.atmega2560.upload.speed']} " in FLASH_COMMAND


def test_the_sketchs_numeric_addresses_are_avr_libcs(tmp_path):
    """The one-file sketch writes ports by number: each is avr/io.h's for the ATmega2560
    (a C file of static assertions, compiled by avr-gcc)."""
    from firmware_export.codegen.avr.avr_pulse_asm import OCF1A_BIT, PORT_ADDRESSES, TIFR1_IO

    gcc = need("avr-gcc")
    lines = ["#include <avr/io.h>"]
    for port, addr in PORT_ADDRESSES.items():
        lines.append(f"_Static_assert(_SFR_MEM_ADDR(PORT{port}) == {addr}, \"PORT{port}\");")
    lines += [f"_Static_assert(_SFR_IO_ADDR(TIFR1) == {TIFR1_IO}, \"TIFR1\");",
              f"_Static_assert(OCF1A == {OCF1A_BIT}, \"OCF1A\");"]
    src = tmp_path / "addresses.c"
    src.write_text("\n".join(lines) + "\n")
    r = subprocess.run([gcc, "-mmcu=atmega2560", "-c", str(src), "-o", str(tmp_path / "a.o")],
                       capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
