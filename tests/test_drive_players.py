"""Drive banks on the library players, in simavr and gpsim: the bank fits, plays and stands.

The Mega (``avr-player``) and the PIC18F46K22 (``pic18-player``, its 64 KB with compressed
tables; the issue asked for 8 headings at one speed there) each get a bank of 8 headings x
2 speeds plus turns; the Uno + PCA9685 holds the bundled bank (8 headings at one speed plus
turns) in its 32 KB and refuses the larger one with the figures. Each is commanded
through three headings (the moves' command bytes on the RX pin at set frames, keep-alives
between) and then left silent. Measured from the simulators' logs of the pins and TX:
every frame as exported (exact to the cycle on the AVR, to the instruction on the PIC18),
the reported segments a path along the routes through the three headings, and after the
last byte the link watchdog (0.5 s = 25 frames) standing the robot: its stop reported
after 25 frames and within the loop that was playing.
"""

from __future__ import annotations

import json
import re
from pathlib import Path

import pytest
import test_avr_player as avr
import test_library_player as pic
from conftest import EXAMPLES, need
from test_drive_bank import drive_library

from firmware_export.cli.main import main

FRAME = 320_000
F_AT = 30                          # the first command (after the power-up hold)
harness = avr.harness
pytestmark = pytest.mark.slow


def _export(folder: Path, drive: str, target: str) -> dict:
    lib = drive_library(folder, drive)
    assert main(["export", str(lib), "-o", str(folder / target), "--target", target,
                 "--quiet"]) == 0
    return json.loads((folder / target / "manifest.json").read_text())


def _hex_end(path: Path, below: int = 1 << 32) -> int:
    """The end of the program an Intel HEX file holds (its highest address + 1), counting
    only what lies below ``below`` (a PIC18's ID and configuration words sit at 0x200000
    and 0x300000, past its program memory)."""
    base, end = 0, 0
    for line in path.read_text().split():
        n, addr, kind = int(line[1:3], 16), int(line[3:7], 16), int(line[7:9], 16)
        if kind == 4:
            base = int(line[9:13], 16) << 16
        elif kind == 2:
            base = int(line[9:13], 16) << 4
        elif kind == 0 and base + addr < below:
            end = max(end, base + addr + n)
    return end


def _sends(manifest: dict, goals: list[tuple[int, str]], until: int) -> list:
    """Each goal's command byte at its frame, keep-alives every 24 frames to ``until``."""
    cmd = manifest["player"]["commands"]
    sends = [(f, ord(cmd[g])) for f, g in goals]
    at = goals[0][0]
    while at + 24 <= until:
        at += 24
        if all(abs(at - f) > 1 for f, _ in goals):
            sends.append((at, 0))
    return sorted(sends)


def _check(manifest: dict, reports: list[tuple[float, str]], goals: list[str],
           last_byte: float) -> None:
    """The loops in the commanded order (a route may pass through standing: the routes take
    the fastest way); after the last byte, the stop within 25 frames and a loop; standing
    at the end."""
    names = [n for _, n in reports]
    loops = list(dict.fromkeys(n for n in names if n.startswith("loop:")))
    assert [f"loop:{g}" for g in goals] == [n for n in loops if n[5:] in goals], names
    frames = {s["name"]: s["frames"] for s in manifest["segments"]}
    stops = [(f, n) for f, n in reports if n.startswith("stop:") and f > last_byte]
    assert stops, names
    f, name = stops[0]
    assert name == f"stop:{goals[-1]}", " ".join(f"{f:.0f}:{n}" for f, n in reports)
    assert last_byte + 24 < f <= last_byte + 25 + frames[f"loop:{goals[-1]}"] + 1, (f, last_byte)
    assert names[-1] == "hold:stand"
    assert manifest["player"]["watchdog"] == {**manifest["player"]["watchdog"], "s": 0.5,
                                              "frames": 25}


def test_a_bank_of_8_headings_by_2_speeds_and_turns_plays_on_the_mega(tmp_path, harness):
    need("avr-gcc")
    m = _export(tmp_path, "{headings: 8, speeds: [0.3, 0.5], turns: [0.5]}", "avr-player")
    assert len(m["drive"]["moves"]) == 18
    assert m["player"]["table"]["raw_bytes"] > 253_952         # raw, it would not fit
    assert _hex_end(tmp_path / "avr-player" / "player.hex") <= 253_952   # 256 KB - boot
    goals = [(F_AT, "drive_000_1"), (F_AT + 400, "drive_045_1"), (F_AT + 800, "drive_090_2")]
    until = F_AT + 1100
    sends = _sends(m, goals, until)
    r = avr.run(harness, tmp_path / "avr-player", until + 25 + 400, sends)
    avr.check_play(tmp_path / "avr-player", r)
    reports = [((c - 350_000) / FRAME, m["segments"][s]["name"]) for c, s in r.tx]
    _check(m, reports, [g for _, g in goals], sends[-1][0])


def test_a_bank_of_8_headings_by_2_speeds_and_turns_plays_on_the_pic18_in_gpsim(tmp_path):
    need("gpasm")
    m = _export(tmp_path, "{headings: 8, speeds: [0.3, 0.5], turns: [0.5]}", "pic18-player")
    assert len(m["drive"]["moves"]) == 18 and m["player"]["table"]["format"] == "hxz1"
    assert _hex_end(tmp_path / "pic18-player" / "player.hex", 0x200000) <= 65_536
    out = tmp_path / "pic18-player"
    goals = [(F_AT, "drive_000_1"), (F_AT + 400, "drive_045_1"), (F_AT + 800, "drive_090_2")]
    until = F_AT + 1100
    sends = _sends(m, goals, until)
    log = pic.run(out, until + 25 + 300, sends)
    m, _rise, tx = pic.check_play(out, log, pic._table(out))
    reports = [((c - pic.FIRST) / FRAME, m["segments"][s]["name"]) for c, s in tx]
    _check(m, reports, [g for _, g in goals], sends[-1][0])


def test_the_bundled_bank_fits_the_uno_with_a_pca9685(tmp_path):
    """8 headings at one speed plus turns: its compressed tables and the player in the
    ATmega328P's 32 KB (less the boot loader's 512 bytes)."""
    need("avr-gcc")
    out = tmp_path / "uno"
    assert main(["export", str(EXAMPLES / "library" / "drive.yaml"), "-o", str(out),
                 "--target", "pca9685-player", "--quiet"]) == 0
    m = json.loads((out / "manifest.json").read_text())
    assert len(m["drive"]["moves"]) == 10
    assert _hex_end(out / "player.hex") <= 32_256


def test_a_bank_over_the_unos_flash_is_refused_with_the_figures(tmp_path, capsys):
    """8 headings x 2 speeds plus turns for the Uno + PCA9685: its compressed tables do not
    fit the ATmega328P's 32 KB beside the player; one line with the figures, exit 2,
    nothing written."""
    out = tmp_path / "uno"
    lib = drive_library(tmp_path, "{headings: 8, speeds: [0.3, 0.5], turns: [0.5]}")
    capsys.readouterr()
    code = main(["export", str(lib), "-o", str(out), "--target", "pca9685-player",
                 "--quiet"])
    err = capsys.readouterr().err.strip()
    assert code == 2 and len(err.splitlines()) == 1 and "Traceback" not in err, err
    assert "pca9685-player" in err and "ATmega328P" in err and "bytes" in err, err
    assert re.search(r"\d[\d,]* bytes", err) and "expected at most" in err, err
    assert not out.exists()
