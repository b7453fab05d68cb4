"""The Uno library player (ATmega328P) in simavr, with PCA9685 models on its TWI bus.

The harness (tests/simavr_harness.c, HARNESS_MCU=atmega328p, HARNESS_PCA9685=40) logs every
register a PCA9685 model is written, with its cycle; everything asserted comes from that log,
the TX bytes, the export's CSV of counts and its manifest. The harness corrects two TWI
faults of Debian's simavr 1.6 (TWINT not cleared by writing 1; status 0x28 after SLA+W);
the firmware keeps the datasheet's behaviour.
"""

from __future__ import annotations

import json
import os
import re
import subprocess
from pathlib import Path

import numpy as np
import pytest
import test_avr_player as avr
from conftest import EXAMPLES, need, route_path

from firmware_export.cli.main import main

FRAME = 320_000
LIBRARY = EXAMPLES / "library" / "moves.yaml"
harness = avr.harness


@pytest.fixture(scope="module")
def uno(tmp_path_factory):
    need("avr-gcc")
    out = tmp_path_factory.mktemp("uno") / "moves"
    assert main(["export", str(LIBRARY), "-o", str(out), "--target", "pca9685-player",
                 "--quiet"]) == 0
    return out


def counts(folder: Path) -> np.ndarray:
    """(frames, channels) the export's CSV of the boards' OFF counts."""
    return avr.target_values(folder, "pca9685-player", "count")


class Run:
    """The model's register writes and the TX bytes of one run."""

    def __init__(self, folder: Path, log: str):
        self.manifest = json.loads((folder / "manifest.json").read_text())
        self.tx = [(int(c), int(b)) for c, b in re.findall(r"^T (\d+) (\d+)$", log, re.M)]
        writes = [(int(c), int(a, 16), int(r), int(v))
                  for c, a, r, v in re.findall(r"^I (\d+) ([0-9a-f]+) (\d+) (\d+)$", log, re.M)]
        outputs = self.manifest["player"]["outputs"]
        self.column = {(o["board"], o["output"]): k for k, o in enumerate(outputs.values())}
        self.init = [w for w in writes if w[2] < 6 or w[2] >= 0xFA]
        leds = sorted((w for w in writes if 6 <= w[2] < 6 + 64), key=lambda w: w[0])
        # a frame: the 4 registers of each of the 18 outputs, in column order
        n = len(outputs)
        self.start, self.off, self.on = [], [], []
        for k in range(0, len(leds) - 4 * n + 1, 4 * n):
            block = leds[k:k + 4 * n]
            off = [0] * n
            on = [0] * n
            for j in range(0, 4 * n, 4):
                (c0, a, r0, v0), (_, _, _, v1), (_, _, _, v2), (_, _, _, v3) = block[j:j + 4]
                col = self.column[(a, (r0 - 6) // 4)]
                on[col] = v0 | v1 << 8
                off[col] = v2 | v3 << 8
            self.start.append(block[0][0])
            self.off.append(off)
            self.on.append(on)
        self.start = np.array(self.start)
        self.off = np.array(self.off)
        self.on = np.array(self.on)

    def names(self) -> list[str]:
        return [self.manifest["segments"][s]["name"] for _, s in self.tx]


def run(harness, folder: Path, frames: int, sends=(), boards: str | None = None) -> Run:
    """Run player.elf; ``boards``: the models' addresses (hex, comma-separated; None: the
    manifest's boards)."""
    first = 330_000
    if boards is None:
        manifest = json.loads((folder / "manifest.json").read_text())
        boards = ",".join(f"{a:x}" for a in manifest["player"]["boards"]["addresses"])
    (folder / "inputs.txt").write_text("".join(f"{first + int(f * FRAME)} {b}\n"
                                               for f, b in sends))
    env = {**os.environ, "HARNESS_MCU": "atmega328p", "HARNESS_PCA9685": boards}
    subprocess.run([str(harness), "player.elf", str(first + frames * FRAME), "inputs.txt",
                    "run.log"], cwd=folder, check=True, capture_output=True, timeout=900,
                   env=env)
    return Run(folder, (folder / "run.log").read_text())


def expected_frames(r: Run) -> np.ndarray:
    """The table frame each written frame should be, from the reported segments alone."""
    return avr.frames_from_reports(r.start, r.tx, r.manifest["segments"])


def test_the_boards_are_set_up_as_the_datasheet_says(harness, uno):
    r = run(harness, uno, 3)
    prescale = r.manifest["player"]["boards"]["prescale"]
    for board in r.manifest["player"]["boards"]["addresses"]:
        assert [(reg, v) for _, a, reg, v in r.init if a == board] == [
            (0, 0x10), (0xFE, prescale), (1, 0x04), (0, 0x20)]
    osc = r.manifest["player"]["boards"]["oscillator_hz"]
    assert prescale == round(osc / (4096 * 50)) - 1 == 121          # datasheet, 50 Hz


def test_the_uno_plays_the_library_through_three_switches(harness, uno):
    """Every frame's OFF counts are the CSV's for the reported segments, ON 0, one frame
    every 20 ms (Timer1: no drift), the reports a path along the manifest's routes."""
    manifest = json.loads((uno / "manifest.json").read_text())
    cmd = manifest["player"]["commands"]
    frames = {s["name"]: s["frames"] for s in manifest["segments"]}
    stand = manifest["player"]["stand_frames"]
    f_at = stand + 5
    t_at = f_at + frames["start:forward"] + frames["loop:forward"] + 10
    c_at = t_at + frames["forward->turn_left"] + frames["loop:turn_left"] + 10
    s_at = c_at + frames["turn_left->crab_right"] + frames["loop:crab_right"] + 10
    total = s_at + 200
    sends = [(f_at, ord(cmd["forward"])), (t_at, ord(cmd["turn_left"])),
             (c_at, ord(cmd["crab_right"])), (s_at, ord(cmd["stand"]))]
    r = run(harness, uno, total, sends)
    assert len(r.start) >= total - 2
    period = np.diff(r.start)
    assert np.all(np.abs(period - FRAME) <= 400), (period.min(), period.max())
    assert abs(r.start[-1] - r.start[0] - FRAME * (len(r.start) - 1)) <= 400
    assert np.all(r.on == 0)
    want = counts(uno)[expected_frames(r)]
    assert np.array_equal(r.off, want)
    segs = manifest["segments"]
    order = [s for _, s in r.tx]
    for a, b in zip(order, order[1:], strict=False):
        assert b in segs[a]["next_index"], (segs[a]["name"], segs[b]["name"])
    seq = r.names()
    for goal, at in (("forward", f_at), ("turn_left", t_at), ("crab_right", c_at),
                     ("stand", s_at)):
        cycle = 330_000 + at * FRAME
        before = [s for c, s in r.tx if c < cycle]
        path = route_path(manifest, segs[before[-1]]["name"], goal)
        after = [segs[s]["name"] for c, s in r.tx if c >= cycle]
        assert after[:len(path)] == path, (goal, after[:len(path)], path)
    assert seq[-1] == "hold:stand" and "forward->turn_left" in seq
    assert "turn_left->crab_right" in seq


def test_without_its_boards_the_player_keeps_time_and_reports(harness, uno):
    """No board answers (a model at 0x42 only): every transfer fails its status check and
    ends; the frames still come every 20 ms and the segments are still reported."""
    manifest = json.loads((uno / "manifest.json").read_text())
    cmd = manifest["player"]["commands"]
    r = run(harness, uno, 120, [(30, ord(cmd["forward"]))], boards="42")
    assert len(r.start) == 0 and not r.init           # 0x42 hears nothing for 0x40, 0x41
    names = r.names()
    assert names[:2] == ["hold:stand", "start:forward"], names
    starts = [c for c, s in r.tx if manifest["segments"][s]["name"] == "loop:forward"]
    first = next(c for c, s in r.tx if manifest["segments"][s]["name"] == "start:forward")
    frames = manifest["segments"][[s["name"] for s in manifest["segments"]].index(
        "start:forward")]["frames"]
    assert abs(starts[0] - first - frames * FRAME) <= 2000


@pytest.mark.slow
def test_a_library_too_large_for_the_uno_is_refused_with_the_figures(tmp_path, capsys):
    """A drive bank of 8 headings x 2 speeds plus turns: over 7,000 frames, about 62 KB
    compressed, against the ATmega328P's 32 KB."""
    from test_drive_bank import drive_library

    lib = drive_library(tmp_path, "{headings: 8, speeds: [0.3, 0.5], turns: [0.5]}")
    capsys.readouterr()
    code = main(["export", str(lib), "-o", str(tmp_path / "out"), "--target",
                 "pca9685-player", "--quiet"])
    err = capsys.readouterr().err
    m = re.search(r"pca9685-player \(ATmega328P\): the (\d+)-frame table needs (\d+) bytes "
                  r"of flash; expected at most (\d+) bytes, which hold (\d+) frames", err)
    assert code == 2 and m, err
    frames, need_bytes, budget, fit = map(int, m.groups())
    assert need_bytes > budget and fit < frames and budget <= 32256 and frames > 7000
    assert not (tmp_path / "out").exists()


def test_the_sketch_builds_as_the_arduino_ide_builds_it_for_the_uno(harness, uno, tmp_path):
    """player.ino compiled as the Arduino IDE compiles an Uno sketch (Arduino.h first, C++,
    LTO, the core's archive), run in simavr: the same register writes as player.c's."""
    need("avr-g++")
    avr._need_file(avr.ARDUINO_AVR / "cores" / "arduino" / "Arduino.h", "arduino-core-avr")
    ide = tmp_path / "ide"
    ide.mkdir()
    for name in ("manifest.json", *[p.name for p in uno.glob("*.csv")]):
        (ide / name).write_bytes((uno / name).read_bytes())
    avr.arduino_ide_build(uno / "player.ino", ide / "player.elf", "atmega328p",
                          "ARDUINO_AVR_UNO", "standard", tmp_path / "build")
    a = run(harness, uno, 80)
    b = run(harness, ide, 80)
    assert len(a.start) >= 78 and np.array_equal(a.off[:78], b.off[:78])
    assert np.array_equal(a.off, counts(uno)[expected_frames(a)])


def test_check_decodes_the_unos_table(uno, capsys):
    from conftest import PAPER_ROBOT

    capsys.readouterr()
    assert main(["check", str(uno), "--robot", str(PAPER_ROBOT)]) == 0
    out = capsys.readouterr().out
    assert "compressed table" in out


def test_play_commands_the_uno_through_a_terminal(harness, uno):
    """``hexaplan play --protocol pca9685-player`` on the pseudo-terminal of the Uno's UART
    in simavr (at real time): forward, then turn_left, then stand; the boards' counts are
    the CSV's for the reported segments."""
    import signal
    import sys

    from conftest import PAPER_ROBOT

    env = {**os.environ, "HARNESS_MCU": "atmega328p", "HARNESS_PCA9685": "40,41"}
    sim = subprocess.Popen([str(harness), "player.elf", str(120 * 16_000_000), "-pty",
                            "pty.log"], cwd=uno, stdout=subprocess.PIPE, text=True, env=env)
    try:
        port = sim.stdout.readline().split()[1]
        r = subprocess.run([sys.executable, "-m", "firmware_export.cli.main", "play",
                            str(uno), "--port", port, "--protocol", "pca9685-player",
                            "--robot", str(PAPER_ROBOT), "--moves", "forward,turn_left"],
                           capture_output=True, text=True, timeout=120)
    finally:
        sim.send_signal(signal.SIGTERM)
        sim.wait(timeout=30)
    assert r.returncode == 0, r.stderr
    assert "player: loop:turn_left" in r.stdout and "player: hold:stand" in r.stdout
    played = Run(uno, (uno / "pty.log").read_text())
    assert played.names()[:3] == ["hold:stand", "start:forward", "loop:forward"]
    assert np.array_equal(played.off, counts(uno)[expected_frames(played)])
