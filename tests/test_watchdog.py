"""The library players' link watchdog, in gpsim and simavr: quiet too long, the robot stands.

A library with ``link: {watchdog_s: 0.5}``: each player counts 25 frames without a byte
received, then takes stand as its goal (at the next segment boundary it stops). Measured
from what the simulators log of the player's reports: keep-alive bytes (0x00, no command)
every 24 frames (480 ms) keep it walking; a gap of 26 frames (520 ms) stands it; after the
last byte it stops within 25 frames and a loop.
"""

from __future__ import annotations

import json
from pathlib import Path

import pytest
import test_avr_player as avr
import test_library_player as pic
import test_pca9685_player as uno
from conftest import EXAMPLES, need

from firmware_export.bench.emulators import LibraryPlayerEmulator
from firmware_export.cli.main import main

FRAME = 320_000
F_AT = 30                            # the forward command (after the 25-frame power-up hold)
harness = avr.harness


def _library(folder: Path, watchdog: str) -> Path:
    text = (EXAMPLES / "library" / "moves.yaml").read_text()
    text = text.replace("../robots/", f"{EXAMPLES}/robots/")
    text = text.replace("../envelopes/", f"{EXAMPLES}/envelopes/")
    text = text.replace("\ntransitions:", f"\nlink: {{watchdog_s: {watchdog}}}\ntransitions:", 1)
    path = folder / "wd.yaml"
    path.write_text(text)
    return path


@pytest.fixture(scope="module")
def library(tmp_path_factory):
    return _library(tmp_path_factory.mktemp("wd"), "0.5")


def _export(library: Path, folder: Path, target: str) -> dict:
    assert main(["export", str(library), "-o", str(folder), "--target", target,
                 "--quiet"]) == 0
    manifest = json.loads((folder / "manifest.json").read_text())
    assert manifest["player"]["watchdog"]["frames"] == 25
    assert manifest["player"]["watchdog"]["s"] == 0.5
    return manifest


def _sends(manifest: dict, spacing: int, until: int, gap: int | None) -> list:
    """forward, then keep-alives every ``spacing`` frames to ``until``; ``gap``: then one
    more keep-alive after that many frames of quiet."""
    sends = [(F_AT, ord(manifest["player"]["commands"]["forward"]))]
    at = F_AT
    while at + spacing <= until:
        at += spacing
        sends.append((at, 0))
    if gap is not None:
        sends.append((at + gap, 0))
    return sends


def _check(manifest: dict, tx_frames: list[tuple[float, str]], last_byte: float,
           fired_after: float | None) -> None:
    """The reports (frame, segment): walking until the watchdog fires, then stopping."""
    frames = {s["name"]: s["frames"] for s in manifest["segments"]}
    stops = [f for f, name in tx_frames if name == "stop:forward"]
    if fired_after is None:
        assert not stops or stops[0] > last_byte + 24, (stops, last_byte)
        assert stops, "the watchdog never stood the robot after the last byte"
        assert stops[0] <= last_byte + 25 + frames["loop:forward"] + 1
    else:
        assert stops and fired_after + 24 < stops[0] <= fired_after + 25 + \
            frames["loop:forward"] + 1, (stops, fired_after)
    assert tx_frames[-1][1] == "hold:stand"


@pytest.mark.parametrize("gap", [None, 26])
def test_the_pic18_players_watchdog(library, tmp_path, gap):
    """keep-alives every 24 frames: walking; then (gap None) nothing: it stands after 25
    frames; or (gap 26) a 26-frame gap: it stood, though a byte came after."""
    need("gpasm")
    manifest = _export(library, tmp_path / "pic", "pic18-player")
    sends = _sends(manifest, 24, F_AT + 200, gap)
    log = pic.run(tmp_path / "pic", F_AT + 200 + 40 + 150, sends)
    manifest, rise, tx = pic.check_play(tmp_path / "pic", log, pic._table(tmp_path / "pic"))
    first = pic.FIRST
    reports = [((c - first) / FRAME, manifest["segments"][s]["name"]) for c, s in tx]
    keep_end = max(f for f, b in sends if b == 0 and f <= F_AT + 200)
    _check(manifest, reports, sends[-1][0], keep_end if gap else None)


@pytest.mark.parametrize("gap", [None, 26])
def test_the_mega_players_watchdog(library, tmp_path, harness, gap):
    need("avr-gcc")
    out = tmp_path / "mega"
    manifest = _export(library, out, "avr-player")
    sends = _sends(manifest, 24, F_AT + 200, gap)
    r = avr.run(harness, out, F_AT + 200 + 40 + 150, sends)
    avr.check_play(out, r)
    reports = [((c - 350_000) / FRAME, manifest["segments"][s]["name"]) for c, s in r.tx]
    keep_end = max(f for f, b in sends if b == 0 and f <= F_AT + 200)
    _check(manifest, reports, sends[-1][0], keep_end if gap else None)


@pytest.mark.parametrize("gap", [None, 26])
def test_the_uno_players_watchdog(library, tmp_path, harness, gap):
    need("avr-gcc")
    out = tmp_path / "uno"
    manifest = _export(library, out, "pca9685-player")
    sends = _sends(manifest, 24, F_AT + 200, gap)
    r = uno.run(harness, out, F_AT + 200 + 40 + 150, sends)
    reports = [((c - 330_000) / FRAME, manifest["segments"][s]["name"]) for c, s in r.tx]
    keep_end = max(f for f, b in sends if b == 0 and f <= F_AT + 200)
    _check(manifest, reports, sends[-1][0], keep_end if gap else None)


def test_without_a_watchdog_the_player_walks_on(tmp_path):
    """The example library has none: forward, then silence, and it walks to the end."""
    need("gpasm")
    out = tmp_path / "plain"
    assert main(["export", str(EXAMPLES / "library" / "moves.yaml"), "-o", str(out),
                 "--target", "pic18-player", "--quiet"]) == 0
    manifest = json.loads((out / "manifest.json").read_text())
    assert manifest["player"]["watchdog"] is None
    log = pic.run(out, 300, [(F_AT, ord(manifest["player"]["commands"]["forward"]))])
    assert "stop:forward" not in pic.names(manifest, pic.tx_bytes(log))


@pytest.mark.parametrize(("value", "ok"), [("0.1", True), ("0.09", False), ("60", True),
                                           ("61", False), ("null", True), ("fast", False)])
def test_the_watchdog_time_is_checked_at_its_line(tmp_path, capsys, value, ok):
    lib = _library(tmp_path, value)
    capsys.readouterr()
    code = main(["validate", str(lib)])
    err = capsys.readouterr().err
    assert code == (0 if ok else 2), err
    if not ok:
        assert "wd.yaml:" in err and "link.watchdog_s" in err and len(err.splitlines()) == 1


def test_play_keeps_the_watchdog_quiet_on_a_real_time_player(library, tmp_path, harness):
    """``hexaplan play`` on the Mega player in simavr at real time (a pseudo-terminal):
    forward, then turn_left, played through though 0.5 s passes often without a command;
    the keep-alives (0x00) are what the player received between them."""
    import signal
    import subprocess
    import sys

    need("avr-gcc")
    out = tmp_path / "mega"
    _export(library, out, "avr-player")
    sim = subprocess.Popen([str(harness), "player.elf", str(120 * 16_000_000), "-pty",
                            "pty.log"], cwd=out, stdout=subprocess.PIPE, text=True)
    try:
        port = sim.stdout.readline().split()[1]
        r = subprocess.run([sys.executable, "-m", "firmware_export.cli.main", "play", str(out),
                            "--port", port, "--protocol", "avr-player", "--robot",
                            str(EXAMPLES / "robots" / "paper-hexapod.yaml"), "--moves",
                            "forward,turn_left"], capture_output=True, text=True, timeout=120)
    finally:
        sim.send_signal(signal.SIGTERM)
        sim.wait(timeout=30)
    assert r.returncode == 0, r.stderr
    played = avr.Run(out, (out / "pty.log").read_text())
    seq = played.names()
    assert seq[:3] == ["hold:stand", "start:forward", "loop:forward"], seq
    assert "forward->turn_left" in seq and "loop:turn_left" in seq
    assert seq.index("loop:turn_left") < len(seq) - 1       # then stopped by the stand


def test_play_sends_no_keepalive_without_a_watchdog(tmp_path):
    out = tmp_path / "plain"
    assert main(["export", str(EXAMPLES / "library" / "moves.yaml"), "-o", str(out),
                 "--target", "pic18-player", "--quiet"]) == 0
    manifest = json.loads((out / "manifest.json").read_text())
    import subprocess
    import sys

    with LibraryPlayerEmulator(manifest) as emu:
        r = subprocess.run([sys.executable, "-m", "firmware_export.cli.main", "play", str(out),
                            "--port", emu.port, "--protocol", "pic18-player", "--robot",
                            str(EXAMPLES / "robots" / "paper-hexapod.yaml"), "--moves",
                            "forward"], capture_output=True, text=True, timeout=120)
        received = bytes(emu.received)
    assert r.returncode == 0, r.stderr
    assert 0 not in received
