"""The PIC18 library player in gpsim, commanded on RC7: everything asserted comes from
gpsim's log (writes to LATA/LATB/LATC and to TXREG1, each with its cycle), the manifest and
frames.bin.

RC7 is driven with edges timed in instruction cycles: the shipped divisor (SPBRG 68, BRGH 1)
makes a bit 4 x (68 + 1) = 276 cycles on silicon (57,971 baud at 64 MHz), and gpsim 0.31's
EUSART receives such cycle-timed bits exactly as silicon does (measured: 0x66 sent with
276-cycle bits reads 0x66; with 414-cycle bits, 1.5x, it reads 0x1C). See README, "The PIC18
player".
"""

from __future__ import annotations

import json
import re
import subprocess

import numpy as np
import pytest
from conftest import EXAMPLES, need, route_path, slow_library
from test_player import pulses

from firmware_export.cli.main import main

FRAME = 320_000
BIT = 276                 # one bit at SPBRG 68, BRGH 1: 4 x (68 + 1) cycles
FIRST = 400_000           # about when frame 0 rises (after start-up and 5 Timer2 flags)


@pytest.fixture(scope="module")
def library_player(tmp_path_factory):
    need("gpasm")
    out = tmp_path_factory.mktemp("library") / "moves"
    assert main(["export", str(EXAMPLES / "library" / "moves.yaml"), "-o", str(out),
                 "--target", "pic18-player"]) == 0
    return out


def _byte_edges(cycle, byte, stop_bit=1):
    """RC7 edges of one 8N1 byte (LSB first) starting at ``cycle``."""
    bits = [0] + [(byte >> i) & 1 for i in range(8)] + [stop_bit]
    edges = [(cycle + k * BIT, b) for k, b in enumerate(bits)]
    if stop_bit == 0:
        edges.append((cycle + 10 * BIT, 1))   # back to idle after the bad stop bit
    return edges


def run(folder, frames, sends=(), stop_from=None, watch=()):
    """Run player_26k22 for ``frames`` frames; ``sends``: (frame, byte[, stop bit]) on RC7.

    ``watch``: more register addresses whose writes gpsim logs."""
    gpsim = need("gpsim")
    cycles = FIRST + frames * FRAME
    rx = []
    for send in sends:
        frame, byte = send[0], send[1]
        rx += _byte_edges(FIRST + int(frame * FRAME), byte, *send[2:])
    rx.append((cycles * 2, 1))
    stop = [(FIRST + int(stop_from * FRAME), 0)] if stop_from is not None else []
    stop.append((cycles * 2, 0 if stop_from is not None else 1))
    script = []
    for name, pin, edges in (("stopstim", "portc5", stop), ("rxstim", "portc7", rx)):
        script += ["stimulus asynchronous_stimulus", "initial_state 1", "start_cycle 0",
                   " ".join(f"{{ {c}, {v} }}" for c, v in sorted(edges)), f"name {name}",
                   "end", f"node n{name}", f"attach n{name} {name} {pin}"]
    script += ["log on run.log", "log w 0xf89", "log w 0xf8a", "log w 0xf8b", "log w 0xfad",
               *(f"log w {a:#x}" for a in watch),
               f"break c {cycles}", "run", "quit"]
    (folder / "run.stc").write_text("\n".join(script) + "\n")
    subprocess.run([gpsim, "-i", "-s", "player_26k22.cod", "-c", "run.stc"], cwd=folder,
                   capture_output=True, text=True, timeout=1200, check=True)
    return (folder / "run.log").read_text()


def writes(log, register):
    """(cycle, value) of every write gpsim logged to ``register`` (its name in the log)."""
    out, cycle = [], None
    pattern = re.compile(rf"Wrote: 0x([0-9A-Fa-f]+) to {register}\(")
    for line in log.splitlines():
        m = re.match(r"^0x([0-9A-Fa-f]+) p18f", line)
        if m:
            cycle = int(m.group(1), 16)
        m = pattern.search(line)
        if m:
            out.append((cycle, int(m.group(1), 16)))
    return out


def tx_bytes(log):
    """(cycle, byte) of every write to TXREG1."""
    return writes(log, "txreg1")


def played(folder, log):
    """Per frame: rise cycle (column 0), widths and steps, from the pin writes."""
    manifest = json.loads((folder / "manifest.json").read_text())
    pins = list(manifest["player"]["pins"].values())
    rise, fall = pulses(log, pins)
    width = fall - rise
    return manifest, rise, width, np.round((width - 14_400) / 75).astype(int)


def expected_frames(manifest, rise, tx):
    """The table frame each played frame should be, from the reported segments alone."""
    segs = manifest["segments"]
    out = []
    for j, r in enumerate(rise[:, 0]):
        started = [(c, s) for c, s in tx if c < r]
        if not started:
            out.append(0)                    # power-up: the first frame held
            continue
        c, s = started[-1]
        j0 = int(np.searchsorted(rise[:, 0], c))
        seg = segs[s]
        out.append(seg["first_frame"] + min(j - j0, seg["frames"] - 1))
    return np.array(out)


def check_play(folder, log, table):
    manifest, rise, width, steps = played(folder, log)
    tx = tx_bytes(log)
    segs = manifest["segments"]
    # pulse exactness: every width 900 us + step x 4.6875 us to a cycle, frames 20 ms apart
    assert np.max(np.abs(width - (14_400 + 75 * steps))) <= 1
    period = np.diff(rise[:, 0])
    assert np.all(np.abs(period - FRAME) <= 2), (period.min(), period.max())
    assert np.max(rise - rise[:, :1]) < 75        # all channels rise within one step
    # the reported segments form a path in the segment graph
    order = [s for _, s in tx]
    for a, b in zip(order, order[1:], strict=False):
        assert b in segs[a]["next_index"], (segs[a]["name"], segs[b]["name"])
    # every played frame is the reported segments' frames, in order
    want = expected_frames(manifest, rise, tx)
    np.testing.assert_array_equal(steps, table[want])
    return manifest, rise, tx


def names(manifest, tx):
    return [manifest["segments"][s]["name"] for _, s in tx]


def _table(folder):
    return np.frombuffer((folder / "frames.bin").read_bytes(), dtype=np.uint8).reshape(-1, 18)


def test_the_library_player_walks_the_tour_on_commands(library_player):
    """forward, turn_left, crab_right, wave_forward, stop, with an unknown byte, a framing
    error, a command during a transition and two commands in one frame."""
    manifest = json.loads((library_player / "manifest.json").read_text())
    cmd = manifest["player"]["commands"]
    by = {s["name"]: s for s in manifest["segments"]}
    frames = {n: s["frames"] for n, s in by.items()}
    stand = manifest["player"]["stand_frames"]
    f_at = stand + 5
    t_at = f_at + 1 + frames["start:forward"] + frames["loop:forward"] + 10
    in_transition = t_at + frames["loop:forward"] + 20       # inside forward->turn_left
    bw_at = in_transition + 400                                # inside loop:crab_right, late
    stop_at = bw_at + 400
    total = stop_at + 300
    sends = [(f_at - 3, 0x33, 0),   # framing error, before any command: dropped (gpsim
             #                            reads it as 0x33 << 1 = 0x66, the forward command)
             (f_at, ord(cmd["forward"])),
             (f_at + 20, ord("#")),                            # no such command
             (t_at, ord(cmd["turn_left"])),
             (in_transition, ord(cmd["crab_right"])),
             # replaced in the same frame: both bytes 6 ms into frame bw_at, so no segment
             # boundary (at a frame's start) falls between them
             (bw_at + 0.3, ord(cmd["backward"])),
             (bw_at + 0.3 + 11 * BIT / FRAME, ord(cmd["wave_forward"])),
             (stop_at, ord(cmd["stand"]))]
    log = run(library_player, total, sends)
    manifest, rise, tx = check_play(library_player, log, _table(library_player))
    seq = names(manifest, tx)
    assert seq[0] == "hold:stand"
    start_at = next(c for c, s in tx if manifest["segments"][s]["name"] == "start:forward")
    assert start_at > FIRST + f_at * FRAME          # not started by the bad byte before 'f'
    # each command, from the segment playing when it arrived, follows the manifest's route
    # to its goal, and the goal's loop starts within that route's frames
    for frame, goal in ((f_at, "forward"), (t_at, "turn_left"), (in_transition, "crab_right"),
                        (bw_at + 0.4, "wave_forward"), (stop_at, "stand")):
        at = FIRST + frame * FRAME
        before = [(c, s) for c, s in tx if c < at]
        start = manifest["segments"][before[-1][1]]["name"]
        path = route_path(manifest, start, goal)
        after = [manifest["segments"][s]["name"] for c, s in tx if c >= at]
        if path:
            assert after[:len(path)] == path, (goal, after[:len(path)], path)
            bound = sum(frames[n] for n in [start, *path[:-1]])
            reached = next(c for c, s in tx if c >= at
                           and manifest["segments"][s]["name"] == path[-1])
            assert reached - at <= (bound + 1) * FRAME
    assert seq.count("loop:backward") == 0 and "forward->backward" not in seq  # 'b' replaced
    assert "forward->turn_left" in seq and "turn_left->crab_right" in seq
    # crab_right to wave_forward by the routes' fastest way (its transition, or its stop and
    # the wave's start when those are shorter: the loop above checked it is the route's)
    assert "loop:wave_forward" in seq and seq[-1] == "hold:stand"
    assert "stop:wave_forward" in seq
    # after the stop: the standing pose held to the end
    _, rise2, _, steps = played(library_player, log)
    last_tx = tx[-1][0]
    held = steps[rise2[:, 0] > last_tx + FRAME]
    assert held.shape[0] > 10 and np.all(held == held[0])
    assert np.array_equal(held[0], _table(library_player)[by["hold:stand"]["first_frame"]])


def test_rc5_stops_at_the_next_boundary_whatever_is_commanded(library_player):
    manifest = json.loads((library_player / "manifest.json").read_text())
    cmd = manifest["player"]["commands"]
    frames = {s["name"]: s["frames"] for s in manifest["segments"]}
    stand = manifest["player"]["stand_frames"]
    f_at = stand + 5
    low = f_at + 1 + frames["start:forward"] + 20               # inside loop:forward
    total = low + frames["loop:forward"] + frames["stop:forward"] + 60
    sends = [(f_at, ord(cmd["forward"])), (low + 5, ord(cmd["forward"]))]
    log = run(library_player, total, sends, stop_from=low)
    manifest, rise, tx = check_play(library_player, log, _table(library_player))
    seq = names(manifest, tx)
    i = seq.index("loop:forward")
    assert seq[i:] == ["loop:forward", "stop:forward", "hold:stand"], seq


def test_a_library_that_does_not_fit_is_refused_with_the_figures(tmp_path, capsys):
    """Four moves of 20 s cycles, raw (``--no-compress``): 4 x (65 + 1000 + 65) + 1 frames,
    refused before rounding with the table's bytes (18 a frame, plus its segment rows,
    routes and command map) against the 63,488 bytes above the player's code."""
    lib = slow_library(tmp_path / "slow.yaml", "abcd", 20.0)
    capsys.readouterr()
    code = main(["export", str(lib), "-o", str(tmp_path / "out"), "--target", "pic18-player",
                 "--no-compress"])
    err = capsys.readouterr().err
    m = re.search(r"the (\d+)-frame table needs (\d+) bytes of flash; expected at most 63488 "
                  r"bytes, which hold (\d+) frames", err)
    assert code == 2 and m and "pic18-player" in err, err
    frames, need, fit = map(int, m.groups())
    segments, goals = 4 * 3 + 1, 4 + 1
    extra = 4 * segments + segments * goals + (segments * goals) % 2 + 128
    assert need == frames * 18 + extra and fit == (63488 - extra) // 18
    assert not (tmp_path / "out").exists()


def test_a_sequence_player_plays_its_chain_once_and_holds(tmp_path):
    need("gpasm")
    out = tmp_path / "tour"
    assert main(["export", str(EXAMPLES / "library" / "moves.yaml"), "--sequence", "tour",
                 "-o", str(out), "--target", "pic18-player"]) == 0
    manifest = json.loads((out / "manifest.json").read_text())
    total = manifest["player"]["stand_frames"] + manifest["frames"] + 30
    log = run(out, total)
    manifest, rise, tx = check_play(out, log, _table(out))
    assert [s for _, s in tx] == list(range(len(manifest["segments"])))
    _, _, _, steps = played(out, log)
    tail = steps[-20:]
    assert np.all(tail == _table(out)[-1])


def _small_library(tmp_path, commands):
    lib = tmp_path / "small.yaml"
    lib.write_text(f"name: small\nrobot: {EXAMPLES / 'robots' / 'paper-hexapod.yaml'}\n"
                   "defaults: {pattern: {type: tripod}, body: {height_mm: 90.0}, cycle: "
                   "{time_s: fastest}, swing: {step_height_mm: 30.0}}\nstand: {}\n"
                   "rest: {height_mm: 55.0}\nmoves:\n"
                   "  forward: {body: {stride: {x_mm: 60.0}}}\n"
                   "  fast: {body: {stride: {x_mm: 70.0}}}\n"
                   f"transitions: {{pairs: [[forward, fast]]}}\ncommands: {commands}\n")
    return lib


@pytest.mark.slow
def test_the_library_chooses_its_commands_and_the_rest_are_listed(tmp_path):
    lib = _small_library(tmp_path, "{forward: w, stand: x, rest: f}")
    out = tmp_path / "out"
    assert main(["export", str(lib), "-o", str(out), "--target", "pic18-player"]) == 0
    commands = json.loads((out / "manifest.json").read_text())["player"]["commands"]
    assert commands["forward"] == "w" and commands["stand"] == "x" and commands["rest"] == "f"
    assert len(set(commands.values())) == len(commands) == 4       # fast got its own
    assert set(commands) == {"forward", "fast", "stand", "rest"}


@pytest.mark.parametrize(("commands", "message"), [
    ("{forward: w, fast: w}", "commands.fast: got 'w'; expected one printable ASCII "
                              "character of its own, not forward's too"),
    ("{backward: b}", "commands.backward: unknown move 'backward'"),
    ("{forward: ww}", "commands.forward"),
    ("{forward: \"\\t\"}", "commands.forward"),
])
def test_bad_commands_are_refused_at_their_line(tmp_path, capsys, commands, message):
    lib = _small_library(tmp_path, commands)
    capsys.readouterr()
    assert main(["validate", str(lib)]) == 2
    err = capsys.readouterr().err
    assert message in err and re.search(r"small\.yaml:\d+:\d+: commands", err), err
