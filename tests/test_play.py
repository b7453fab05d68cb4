"""``hexaplan play`` against emulators of the controllers' protocols on pseudo-terminals:
what the emulator decodes is checked against the export's own files."""

from __future__ import annotations

import json
import re
import signal
import statistics
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from conftest import EXAMPLES, PAPER_ROBOT, OnATerminal

from firmware_export.bench.emulators import (
    LibraryPlayerEmulator,
    MaestroEmulator,
    PtyEmulator,
    Ssc32Emulator,
)
from firmware_export.cli.main import main

#: Each of these tests takes over a second (left out by make test-fast).
pytestmark = pytest.mark.slow

TRIPOD = EXAMPLES / "gaits" / "tripod.yaml"
LIBRARY = EXAMPLES / "library" / "moves.yaml"


def hexaplan(*args):
    """The command line; ``play`` of an export folder names the robot it is verified
    against (it is refused without), unless the test gives one."""
    words = [*map(str, args)]
    if words[0] == "play" and Path(words[1]).is_dir() and "--robot" not in words:
        words += ["--robot", str(PAPER_ROBOT)]
    return [sys.executable, "-m", "firmware_export.cli.main", *words]


@pytest.fixture(scope="module")
def walk_export(tmp_path_factory):
    out = tmp_path_factory.mktemp("walk") / "tripod"
    assert main(["export", str(TRIPOD), "-o", str(out), "--target", "ssc32", "--target",
                 "maestro"]) == 0
    return out


@pytest.fixture(scope="module")
def library_export(tmp_path_factory):
    out = tmp_path_factory.mktemp("library") / "moves"
    assert main(["export", str(LIBRARY), "-o", str(out), "--target", "ssc32"]) == 0
    return out


def test_the_ssc32_receives_exactly_the_export_paced_at_the_frame_period(walk_export):
    with Ssc32Emulator() as emu:
        r = subprocess.run(hexaplan("play", walk_export, "--port", emu.port, "--protocol",
                                    "ssc32", "--robot", PAPER_ROBOT),
                           capture_output=True, text=True, timeout=120)
        time.sleep(0.2)
    assert r.returncode == 0, r.stderr
    assert bytes(emu.raw) == (walk_export / "tripod.ssc32.txt").read_bytes()
    times = np.array([c[0] for c in emu.commands])
    gaps = np.diff(times)
    n = len(emu.commands)
    assert abs(statistics.median(gaps) - 0.020) < 0.002            # loose: a loaded CI host
    assert abs((times[-1] - times[0]) - (n - 1) * 0.020) < 0.03 * (n - 1) * 0.020
    assert "frames/s" in r.stdout and "worst lateness" in r.stdout
    # decoded pulses: the export's own whole-us values, channel by channel
    csv = np.loadtxt(walk_export / "tripod_ssc32.csv", delimiter=",", skiprows=1)[:, 2:]
    manifest = json.loads((walk_export / "manifest.json").read_text())
    channels = [s["channel"] for s in manifest["servo_order"]]
    decoded = np.array([[c[1][ch] for ch in channels] for c in emu.commands])
    np.testing.assert_array_equal(decoded, csv)
    assert {c[2] for c in emu.commands} == {20}


def test_the_maestro_decodes_the_exported_quarter_us_targets(walk_export):
    with MaestroEmulator() as emu:
        r = subprocess.run(hexaplan("play", walk_export, "--port", emu.port, "--protocol",
                                    "maestro"), capture_output=True, text=True, timeout=120)
        time.sleep(0.2)
    assert r.returncode == 0, r.stderr
    csv = np.loadtxt(walk_export / "tripod_maestro.csv", delimiter=",", skiprows=1)[:, 2:]
    manifest = json.loads((walk_export / "manifest.json").read_text())
    channels = [s["channel"] for s in manifest["servo_order"]]
    decoded = np.array([[c[1][ch] for ch in channels] for c in emu.commands])
    np.testing.assert_array_equal(decoded, csv)


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM, signal.SIGHUP])
def test_a_stop_signal_mid_walk_plays_the_stop_segment_then_exits_0(walk_export, sig):
    manifest = json.loads((walk_export / "manifest.json").read_text())
    stop = next(s for s in manifest["segments"] if s["kind"] == "stop")
    with Ssc32Emulator() as emu:
        proc = subprocess.Popen(hexaplan("play", walk_export, "--port", emu.port,
                                         "--protocol", "ssc32", "--cycles", "50"),
                                stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        while "playing loop" not in (proc.stdout.readline() or "playing loop"):
            pass                                          # frames are being sent
        time.sleep(1.5)                                   # well inside the 50 loops
        proc.send_signal(sig)
        out, err = proc.communicate(timeout=60)
        time.sleep(0.2)
    assert proc.returncode == 0, err
    assert f"stopping ({sig.name})" in out and out.count("playing stop:tripod") == 1
    frames = (walk_export / "tripod.ssc32.txt").read_bytes().split(b"\r")[:-1]
    want = frames[stop["first_frame"]:stop["first_frame"] + stop["frames"]]
    got = bytes(emu.raw).split(b"\r")[:-1]
    assert got[-len(want):] == want                      # the whole stop segment, last
    assert len(got) < 50 * 44                            # and not the 50 loops


def test_a_port_that_vanishes_is_one_line_and_exit_1(walk_export):
    emu = Ssc32Emulator().__enter__()
    proc = subprocess.Popen(hexaplan("play", walk_export, "--port", emu.port, "--protocol",
                                     "ssc32", "--cycles", "50"),
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 60
    while len(emu.commands) < 5 and time.monotonic() < deadline:   # playing (on any load)
        time.sleep(0.05)
    assert len(emu.commands) >= 5, "play never streamed"
    emu.close()
    out, err = proc.communicate(timeout=60)
    assert proc.returncode == 1, (out, err)
    assert len(err.strip().splitlines()) == 1 and "Traceback" not in err, err


def test_a_port_that_cannot_be_opened_is_one_line_and_exit_2(walk_export, tmp_path):
    r = subprocess.run(hexaplan("play", walk_export, "--port", tmp_path / "ttyNONE",
                                "--protocol", "ssc32"), capture_output=True, text=True,
                       timeout=60)
    assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1, r.stderr
    assert "cannot open the serial port" in r.stderr


def test_an_export_for_another_controller_or_robot_is_refused(walk_export, tmp_path):
    only_pic = tmp_path / "pic"
    assert main(["export", str(TRIPOD), "-o", str(only_pic)]) == 0
    r = subprocess.run(hexaplan("play", only_pic, "--port", "/dev/null", "--protocol",
                                "ssc32"), capture_output=True, text=True, timeout=60)
    assert r.returncode == 2 and "expected an export for the ssc32 target" in r.stderr
    other = tmp_path / "other.yaml"
    other.write_text(PAPER_ROBOT.read_text().replace("name: paper-hexapod", "name: other"))
    r = subprocess.run(hexaplan("play", walk_export, "--port", "/dev/null", "--protocol",
                                "ssc32", "--robot", other), capture_output=True, text=True,
                       timeout=60)
    assert r.returncode == 2 and "an export for another robot" in r.stderr


def test_a_baud_too_slow_for_the_frames_is_refused(walk_export):
    r = subprocess.run(hexaplan("play", walk_export, "--port", "/dev/null", "--protocol",
                                "ssc32", "--baud", "9600"), capture_output=True, text=True,
                       timeout=60)
    assert r.returncode == 2 and "--baud: got 9600" in r.stderr and "expected at least" in \
        r.stderr


def _segments_of(stream, manifest, frames):
    """Cut the received frames into whole segments of the export (in the order played)."""
    segs = manifest["segments"]
    out, k = [], 0
    while k < len(stream):
        match = [i for i, s in enumerate(segs)
                 if stream[k:k + s["frames"]] == frames[s["first_frame"]:s["first_frame"]
                                                        + s["frames"]]]
        assert match, f"frame {k} starts no segment"
        best = max(match, key=lambda i: segs[i]["frames"])
        out.append(best)
        k += segs[best]["frames"]
    return out


def test_a_library_in_moves_mode_switches_at_segment_boundaries(library_export):
    manifest = json.loads((library_export / "manifest.json").read_text())
    frames = (library_export / "moves.ssc32.txt").read_bytes().split(b"\r")[:-1]
    with Ssc32Emulator() as emu:
        r = subprocess.run(hexaplan("play", library_export, "--port", emu.port, "--protocol",
                                    "ssc32", "--moves", "forward,turn_left,crab_right"),
                           capture_output=True, text=True, timeout=300)
        time.sleep(0.2)
    assert r.returncode == 0, r.stderr
    got = bytes(emu.raw).split(b"\r")[:-1]
    order = _segments_of(got, manifest, frames)
    names = [manifest["segments"][i]["name"] for i in order]
    for a, b in zip(order, order[1:], strict=False):
        assert b in manifest["segments"][a]["next_index"], (names[order.index(a)], b)
    loops = [n for n in names if n.startswith("loop:")]
    assert list(dict.fromkeys(loops)) == ["loop:forward", "loop:turn_left", "loop:crab_right"]
    assert "forward->turn_left" in names and "turn_left->crab_right" in names
    assert names[0] == "hold:stand" and names[-1] == "hold:stand"
    assert "stop:crab_right" in names
    # each change of goal is shown with its route and how long it takes, in frames as sent
    m = re.search(r"to turn_left: ([0-9.]+) s from now \(loop:forward -> forward->turn_left\)",
                  r.stdout)
    assert m, r.stdout
    seg = {s["name"]: s for s in manifest["segments"]}
    want = (seg["loop:forward"]["frames"] + seg["forward->turn_left"]["frames"]) * 0.02
    assert float(m.group(1)) == pytest.approx(want, abs=0.005)


def test_play_sends_the_player_its_documented_command_bytes(tmp_path):
    out = tmp_path / "player"
    assert main(["export", str(LIBRARY), "-o", str(out), "--target", "pic18-player"]) == 0
    manifest = json.loads((out / "manifest.json").read_text())
    commands = manifest["player"]["commands"]
    with LibraryPlayerEmulator(manifest) as fake:
        r = subprocess.run(hexaplan("play", out, "--port", fake.port, "--protocol",
                                    "pic18-player", "--moves", "forward,turn_left"),
                           capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    assert bytes(fake.received) == (commands["forward"] + commands["turn_left"]
                                    + commands["stand"]).encode()
    assert "player: loop:turn_left" in r.stdout and "player: hold:stand" in r.stdout


def test_a_gait_spec_is_planned_and_exported_first_and_plays_as_its_export(walk_export):
    with Ssc32Emulator() as emu:
        r = subprocess.run(hexaplan("play", TRIPOD, "--port", emu.port, "--protocol", "ssc32"),
                           capture_output=True, text=True, timeout=180)
        time.sleep(0.2)
    assert r.returncode == 0, r.stderr
    assert bytes(emu.raw) == (walk_export / "tripod.ssc32.txt").read_bytes()


def test_a_second_sigint_stops_at_once_and_releases_the_servos(walk_export):
    manifest = json.loads((walk_export / "manifest.json").read_text())
    channels = [s["channel"] for s in manifest["servo_order"]]
    with Ssc32Emulator() as emu:
        proc = subprocess.Popen(hexaplan("play", walk_export, "--port", emu.port,
                                         "--protocol", "ssc32", "--cycles", "50"),
                                stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        # into the loop (the start and a cycle sent), however long the start-up took: two
        # signals 0.1 s apart while it still loads would come as one
        loop = next(s for s in manifest["segments"] if s["kind"] == "loop")
        deadline = time.monotonic() + 60
        while len(emu.commands) < loop["first_frame"] + loop["frames"] and \
                time.monotonic() < deadline:
            time.sleep(0.05)
        proc.send_signal(signal.SIGINT)
        time.sleep(0.1)
        proc.send_signal(signal.SIGINT)
        out, err = proc.communicate(timeout=60)
        time.sleep(0.2)
    assert proc.returncode == 0, err
    assert "released" in out
    assert emu.commands[-1][1] == {c: 0 for c in channels}      # every pulse off


def test_keys_pick_moves_through_a_terminal(library_export):
    with Ssc32Emulator() as emu:
        term = OnATerminal(hexaplan("play", library_export, "--port", emu.port, "--protocol",
                                    "ssc32"))
        term.type(b"", 0.5)
        term.type(b"f", 4.0)            # forward (the library's command key)
        term.type(b"q")                 # stand, then quit
        code, out, err = term.finish()
        time.sleep(0.2)
    assert code == 0, err
    assert "'f' forward" in out
    played = [ln.split()[1] for ln in out.splitlines() if ln.startswith("playing ")]
    assert "start:forward" in played and "loop:forward" in played
    assert played[-2:] == ["stop:forward", "hold:stand"]


def test_a_library_sequence_plays_its_chain(tmp_path):
    out = tmp_path / "tour"
    assert main(["export", str(LIBRARY), "--sequence", "tour", "-o", str(out), "--target",
                 "ssc32"]) == 0
    with Ssc32Emulator() as emu:
        r = subprocess.run(hexaplan("play", out, "--port", emu.port, "--protocol", "ssc32"),
                           capture_output=True, text=True, timeout=180)
        time.sleep(0.2)
    assert r.returncode == 0, r.stderr
    assert bytes(emu.raw) == (out / "moves_tour.ssc32.txt").read_bytes()


def test_an_unknown_move_is_refused_before_the_port_is_opened(library_export, tmp_path):
    r = subprocess.run(hexaplan("play", library_export, "--port", tmp_path / "ttyNONE",
                                "--protocol", "ssc32", "--moves", "forward,moonwalk"),
                       capture_output=True, text=True, timeout=60)
    assert r.returncode == 2 and "--moves: got 'moonwalk'; expected one of" in r.stderr
    assert "cannot open" not in r.stderr


@pytest.mark.parametrize("where", ["write", "flush", "in_waiting"])
def test_a_termios_error_of_a_vanished_port_is_a_lost_port(where):
    """pyserial's flush calls tcdrain, which raises termios.error (not an OSError) when
    the other end of a pty has gone: that too is a lost port (exit 1, one line)."""
    import termios

    from firmware_export.live.serial_link import Link, PortLostError

    class Gone:
        def __getattr__(self, name):
            if name == where:
                raise termios.error(5, "Input/output error")
            return lambda *a: 0

        def write(self, data):
            if where == "write":
                raise termios.error(5, "Input/output error")

        def flush(self):
            if where == "flush":
                raise termios.error(5, "Input/output error")

    link = Link(Gone(), "/dev/pts/99")
    with pytest.raises(PortLostError, match="/dev/pts/99: the port failed"):
        if where == "in_waiting":
            link.read_available()
        else:
            link.write(b"#0P1500\r")


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGHUP])
def test_a_stop_signal_while_keys_are_read_restores_the_terminal(library_export, sig):
    """Playing from the keys of a terminal: the signal plays on to standing and leaves the
    terminal as it found it (echo and line mode back)."""
    import termios

    with Ssc32Emulator() as emu:
        term = OnATerminal(hexaplan("play", library_export, "--port", emu.port, "--protocol",
                                    "ssc32"))
        before = term.initial
        term.type(b"", 0.5)
        term.type(b"f", 2.0)
        assert not termios.tcgetattr(term.slave)[3] & termios.ECHO   # keys read one by one
        term.proc.send_signal(sig)
        after_proc = term.proc.wait(timeout=120)
        after = termios.tcgetattr(term.slave)
        code, out, err = term.finish()
    assert code == after_proc == 0, err
    assert after == before
    played = [ln.split()[1] for ln in out.splitlines() if ln.startswith("playing ")]
    assert played[-2:] == ["stop:forward", "hold:stand"]


def test_a_terminal_that_goes_away_stands_the_robot_and_is_one_line(library_export):
    with Ssc32Emulator() as emu:
        term = OnATerminal(hexaplan("play", library_export, "--port", emu.port, "--protocol",
                                    "ssc32"))
        term.type(b"", 0.5)
        term.type(b"f", 2.0)
        term.hang_up()
        code, out, err = term.finish()
    assert code == 1, (out[-500:], err)
    assert len(err.strip().splitlines()) == 1 and "the terminal went away" in err, err
    played = [ln.split()[1] for ln in out.splitlines() if ln.startswith("playing ")]
    assert played[-1] == "hold:stand"


@pytest.fixture(scope="module")
def player_export(tmp_path_factory):
    out = tmp_path_factory.mktemp("player") / "player"
    assert main(["export", str(LIBRARY), "-o", str(out), "--target", "pic18-player"]) == 0
    return out


def test_keys_command_a_player_through_a_terminal(player_export):
    """Key mode on a player protocol: each key its command byte, 'q' the stand command."""

    manifest = json.loads((player_export / "manifest.json").read_text())
    commands = manifest["player"]["commands"]
    with LibraryPlayerEmulator(manifest) as fake:
        term = OnATerminal(hexaplan("play", player_export, "--port", fake.port,
                                    "--protocol", "pic18-player"))
        first = term.first
        term.type(b"", 0.5)
        term.type(commands["forward"].encode(), 1.0)
        term.type(b"q")
        code, out, err = term.finish(60)
    assert code == 0, err
    assert first.startswith("keys: ") and f"{commands['forward']!r} forward" in first
    assert bytes(fake.received) == (commands["forward"] + commands["stand"]).encode()
    assert "player: loop:forward" in out and out.rstrip().endswith("player: hold:stand")


def test_a_silent_player_is_one_line_naming_baud_and_wiring_within_seconds(player_export):
    with PtyEmulator() as silent:                   # receives, never reports
        t0 = time.monotonic()
        r = subprocess.run(hexaplan("play", player_export, "--port", silent.port,
                                    "--protocol", "pic18-player", "--moves", "forward"),
                           capture_output=True, text=True, timeout=60)
        took = time.monotonic() - t0
    assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1, r.stderr
    assert "reported nothing within 2 s" in r.stderr and "57600 baud" in r.stderr
    assert "TX and RX" in r.stderr
    assert took < 15


def test_a_player_at_rest_is_not_waited_on(player_export):
    """Commanded to stand while it stands, a player reports nothing: not an error."""
    manifest = json.loads((player_export / "manifest.json").read_text())
    with LibraryPlayerEmulator(manifest) as fake:
        t0 = time.monotonic()
        r = subprocess.run(hexaplan("play", player_export, "--port", fake.port,
                                    "--protocol", "pic18-player", "--moves", "stand"),
                           capture_output=True, text=True, timeout=60)
        took = time.monotonic() - t0
    assert r.returncode == 0, r.stderr
    assert "at rest in hold:stand already" in r.stdout and took < 15


@pytest.mark.parametrize(("args", "words"), [
    (["--moves", ""], "--moves: got ''; expected one move at least"),
    (["--moves", ","], "--moves: got ','; expected one move at least"),
    (["--cycles", "3"], "--cycles: got 3 for a library"),
    (["--sequence", "tour"], "--sequence: got 'tour' for the export folder"),
    ([], "no moves to play; expected --moves"),
])
def test_flags_that_do_not_apply_and_nothing_to_play_are_refused(library_export, args,
                                                                  words):
    r = subprocess.run(hexaplan("play", library_export, "--port", "/dev/null", "--protocol",
                                "ssc32", *args), capture_output=True, text=True, timeout=60,
                       stdin=subprocess.DEVNULL)
    assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1, r.stderr
    assert words in r.stderr, r.stderr


def test_flags_that_do_not_apply_to_a_spec_or_a_player_are_refused(player_export):
    r = subprocess.run(hexaplan("play", TRIPOD, "--port", "/dev/null", "--protocol", "ssc32",
                                "--sequence", "tour"), capture_output=True, text=True,
                       timeout=60)
    assert r.returncode == 2 and "--sequence: got 'tour' for the gait spec" in r.stderr
    r = subprocess.run(hexaplan("play", LIBRARY, "--port", "/dev/null", "--protocol", "ssc32",
                                "--cycles", "2"), capture_output=True, text=True, timeout=60)
    assert r.returncode == 2 and "--cycles: got 2 for the motion library" in r.stderr
    r = subprocess.run(hexaplan("play", player_export, "--port", "/dev/null", "--protocol",
                                "pic18-player", "--moves", "forward", "--baud", "115200"),
                       capture_output=True, text=True, timeout=60)
    assert r.returncode == 2 and "--baud: got 115200; expected 57600" in r.stderr


def test_routes_take_the_quickest_way_standing_included(library_export):
    """Every route from a loop to a goal costs the least frames of any way through the
    segment graph (found here by trying every simple path), standing included: backward
    from turn_left goes through stop, stand and start, not round the other moves."""
    from firmware_export.routes import route_time, routes_for
    from firmware_export.table import SegmentRow

    manifest = json.loads((library_export / "manifest.json").read_text())
    rows = tuple(SegmentRow(s["name"], s["kind"], s["from"], s["to"], s["first_frame"],
                            s["frames"], tuple(s["next_index"])) for s in manifest["segments"])
    routes = routes_for(rows, "moves", None, None)
    index = {r.name: i for i, r in enumerate(rows)}

    def cheapest(at: int, target: int) -> int:
        best = [10 ** 9]

        def walk(seg: int, cost: int, seen: frozenset[int]) -> None:
            for nxt in rows[seg].next:
                if nxt == target:
                    best[0] = min(best[0], cost)
                elif nxt not in seen and cost + rows[nxt].frames < best[0]:
                    walk(nxt, cost + rows[nxt].frames, seen | {nxt})
        walk(at, 0, frozenset({at}))
        return best[0]

    for loop in (n for n in index if n.startswith("loop:")):
        for goal in routes.goals:
            target = routes.goal_segments[routes.goals.index(goal)]
            if target == index[loop]:
                continue
            frames, _ = route_time(routes, rows, index[loop], goal)
            assert frames == cheapest(index[loop], target), (loop, goal)
    _, way = route_time(routes, rows, index["loop:turn_left"], "backward")
    assert way == ["stop:turn_left", "hold:stand", "start:backward"]
