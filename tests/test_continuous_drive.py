"""Continuous mode: commands between the bank's moves, planned ahead, on a streamed link.

End to end (the issue's script, into the SSC-32 emulator on a pty): the body's velocity
is computed from the pulses the emulator decoded with the test's own FK
(:mod:`body_velocity`); every frame received is checked against the robot's limits and
clearances as received. The steering's thresholds are tested from both sides on a bank
written here by hand. The stream's rules (a refused switch falls back to the bank; a
switch whose copy of the segment playing differs is never joined) are tested on real
exports with a fake planner and a link that records what is sent.
"""

from __future__ import annotations

import re
import subprocess
import sys
import time

import numpy as np
import pytest
from body_velocity import body_velocity, pulses_to_angles
from conftest import EXAMPLES, PAPER_ROBOT
from test_drive import _bank

from firmware_export.bench.emulators import Ssc32Emulator
from firmware_export.live.drive import Command
from firmware_export.live.drive_input import Reading
from firmware_export.live.drive_stream import SERVES_DEG, SERVES_SHARE, Grid, steer

GRID = Grid(lambda _h: 150.0, 40.0)


@pytest.mark.parametrize(("cmd", "goal"), [
    # the bank's 80 mm/s serves a command within 5 % of it: from 76.19 to 84.21 mm/s; the
    # grid is whole mm/s, so 77 and 84 are just inside, 76 and 85 just outside
    ((77.0, 0, 0), "drive_000_2"), ((76.0, 0, 0), "go_000_76"),
    ((84.0, 0, 0), "drive_000_2"), ((85.0, 0, 0), "go_000_85"),
    ((200.0, 0, 0), "go_000_150"),                                # clipped to the grid's top
    ((0, 0, 21.0), "spin_left_1"), ((0, 0, 22.0), "turn_left_22"),   # 20 +- 5 % of 21, 22
    ((0, 0, -60.0), "turn_right_40"),
    ((0, 0, 0), "stand"),
])
def test_a_command_takes_a_bank_move_that_serves_it_or_a_planned_one(cmd, goal):
    assert SERVES_SHARE == 0.05                  # the values above are derived for 5 %
    assert steer(_bank(), GRID, Command(*cmd), None)[0] == goal


def test_the_heading_threshold_from_both_sides():
    bank = _bank()
    inside = np.radians(SERVES_DEG - 0.6)       # rounds to 2 deg: served by 0 deg
    outside = np.radians(SERVES_DEG + 0.6)      # 3 deg: not
    assert steer(bank, GRID, Command(80 * np.cos(inside), 80 * np.sin(inside)), None)[0] \
        == "drive_000_2"
    assert steer(bank, GRID, Command(80 * np.cos(outside), 80 * np.sin(outside)), None)[0] \
        == "go_003_80"


def test_a_planned_move_is_kept_while_it_serves_the_command():
    bank = _bank()
    assert steer(bank, GRID, Command(101.0), "go_000_100")[0] == "go_000_100"
    assert steer(bank, GRID, Command(110.0), "go_000_100")[0] == "go_000_110"
    goal, note = steer(bank, GRID, Command(300.0), None)
    assert goal == "go_000_150" and "clipped to 150 mm/s" in note
    assert steer(bank, None, Command(100.0), None)[0] == "drive_000_2"    # no grid: bank only


def _reach(vel: np.ndarray, t0: float, t1: float, want: tuple[float, float, float],
           cycle_s: float) -> float:
    """Cycles from ``t0`` until the body's mean velocity over a cycle is within 10 % of
    ``want``'s speed (or yaw rate) and 10 deg of its heading, and stays so until ``t1``."""
    frame_s = 0.02
    n = int(round(cycle_s / frame_s))

    def ok(a: int) -> bool:
        got = np.nanmean(vel[a:a + n], axis=0)
        if want[2]:
            return abs(got[2] - want[2]) <= 0.1 * abs(want[2]) and np.hypot(*got[:2]) < 5.0
        speed, heading = np.hypot(got[0], got[1]), np.degrees(np.arctan2(got[1], got[0]))
        w = np.hypot(want[0], want[1])
        off = abs((heading - np.degrees(np.arctan2(want[1], want[0])) + 180) % 360 - 180)
        return abs(speed - w) <= 0.1 * w and off <= 10.0

    last = int(t1 / frame_s) - n
    for a in range(int(t0 / frame_s), last):
        if all(ok(b) for b in range(a, last, max(n // 4, 1))):
            return (a * frame_s - t0) / cycle_s
    return float("inf")


@pytest.mark.slow
def test_the_issues_script_into_an_ssc32(tmp_path):
    """Forward 100 mm/s, 45 deg at 80, a 20 deg/s turn, 37 deg at 93 (continuous), then
    release: each reached and held by the body's velocity from the pulses; standing after
    the release; every frame within the servo limits and the clearances."""
    from firmware_export.frame_limits import frame_findings
    from planner.model.robot import load_robot

    plan = [(0.0, (100.0, 0.0, 0.0)), (9.0, (56.57, 56.57, 0.0)), (18.0, (0.0, 0.0, 20.0)),
            (27.0, (74.27, 55.97, 0.0)), (36.0, (0.0, 0.0, 0.0))]
    cmds = tmp_path / "cmds.csv"
    cmds.write_text("t_s,vx_mm_s,vy_mm_s,yaw_deg_s\n" + "".join(
        f"{t},{c[0]},{c[1]},{c[2]}\n" for t, c in plan) + "42,0,0,0\n")
    with Ssc32Emulator() as emu:
        started = time.monotonic()
        r = subprocess.run([sys.executable, "-m", "firmware_export.cli.main", "drive",
                            str(EXAMPLES / "library" / "drive.yaml"), "--port", emu.port,
                            "--target", "ssc32", "--input", str(cmds)], capture_output=True,
                           text=True, timeout=600)
        commands = [c for c in emu.commands if c[1]]
    del started
    assert r.returncode == 0, r.stderr
    out = r.stdout
    for name in ("go_000_100", "drive_045_1", "turn_left_20", "go_037_93"):
        assert f"playing loop:{name}" in out, out
    assert "refused" not in out, out
    # the emulator's first command is the stand: the stream's time 0
    vel = body_velocity(commands, PAPER_ROBOT)
    cycle_s, loop = 1.1, 55
    reached = [_reach(vel, t, t_next, want, cycle_s) for (t, want), (t_next, _) in
               zip(plan[:-1], plan[1:], strict=True)]
    latency = [int(f) for f, _ in re.findall(r"latency (\d+) frames to (\S+)", out)]
    planned = dict(re.findall(r"-> (\S+) ready \(planned in ([\d.]+) s\)", out))
    print("reached (cycles after each command):", [round(x, 2) for x in reached],
          "latency (frames):", latency, "planned (s):", planned)
    assert len(latency) == len(plan), out
    for k, (x, goal) in enumerate(zip(reached, ("go_000_100", "drive_045_1", "turn_left_20",
                                                "go_037_93"), strict=True)):
        # the motion starts once planned, at the loop's end (the first, from standing,
        # may wait for the worker's start-up too) ...
        if k:
            wait = float(planned.get(goal, 0.0)) / 0.02 + loop
            assert latency[k] <= wait + 5, (k, latency, planned)
        # ... and its velocity is reached within its transition (or start) and a cycle
        assert x <= latency[k] / loop + TRANSITION_CYCLES, (k, reached, latency)
    stood = _stood(vel, plan[-1][0], cycle_s)
    settled = _settled(commands, plan[-1][0], cycle_s)
    print("stood, settled (cycles after the release):", round(stood, 2), round(settled, 2))
    # the release waited latency[-1] frames for the loop's end; one just after a seam
    # waits a whole loop: the worst case adds the difference
    last = _period(commands, int(plan[-1][0] / 0.02))
    worst = stood + (last - latency[-1]) / last
    assert 0 < stood <= worst <= STAND_CYCLES, (stood, worst, latency)
    assert stood < settled <= worst + SETTLE_CYCLES, (stood, settled)
    robot = load_robot(PAPER_ROBOT)
    found = frame_findings(pulses_to_angles(commands, PAPER_ROBOT), robot)
    assert found.ok, found.lines[:3]


#: A command's velocity is reached within this many cycles of its motion's first frame
#: (a transition is its blend, 0.8 cycles, a start from standing 1.5 cycles; then a
#: cycle's mean). Measured here, alone on 2 cores: 0.76 to 1.69 cycles after each command
#: warm, 1.05 to 1.89 cold (1.25 from standing, its start 1.0 after its first frame), the
#: latency 7 to 79 frames with the planning (0.1 to 0.54 s) in it: the issue's 2 cycles
#: (docs/drive.md).
TRANSITION_CYCLES = 1.2
#: A release stands (the body at rest over its feet) within the rest of the loop playing
#: (up to a cycle: a stop starts at the loop's seam) and the stop's ramp (the body at rest
#: 0.73 cycles after the stop's first frame); no planning: the issue's 2 cycles, in the
#: worst case too.
STAND_CYCLES = 2.0
#: Then the feet step from the walk's own stance (the envelope tunes it per heading) to
#: the library's stand in place, the body still: the last servo moves 0.85 cycles after
#: the body comes to rest (measured), so within this of the worst case's rest.
SETTLE_CYCLES = 0.85
#: The body is at rest from the frame after which its place (integrated from its velocity
#: by the pulses) stays within this of where it ends [mm, and deg of yaw]: above the
#: noise of the SSC-32's 1 us pulses on the stance feet (0.06 mm measured), far below a
#: step of the slowest walk in a frame (0.6 mm at 30 mm/s).
STILL_MM = 0.3


def _stood(vel: np.ndarray, t0: float, cycle_s: float) -> float:
    """Cycles from ``t0`` until the body is at rest: its place over the ground, integrated
    from ``vel`` ((frames - 1, 3), NaN where fewer than three feet are down: not at rest),
    stays within :data:`STILL_MM` of where it ends."""
    place = np.cumsum(np.nan_to_num(vel, nan=1e9) * 0.02, axis=0)
    off = np.abs(place - place[-1]).max(axis=1)
    moving = np.flatnonzero(np.isnan(vel).any(axis=1) | (off > STILL_MM))
    return ((moving[-1] + 1) * 0.02 - t0) / cycle_s


def _period(commands: list, end: int) -> int:
    """Frames of the loop the pulses repeat over the 3 s before frame ``end``."""
    pulses = np.array([[c[1][k] for k in sorted(c[1])] for c in commands[:end]], dtype=float)
    window = pulses[-150:]
    for p in range(20, 100):
        if np.array_equal(window[p:], window[:-p]):
            return p
    raise AssertionError("no loop in the 3 s before the release")


def _settled(commands: list, t0: float, cycle_s: float) -> float:
    """Cycles from ``t0`` to the last frame in which any pulse changed."""
    pulses = np.array([[c[1][k] for k in sorted(c[1])] for c in commands], dtype=float)
    changed = np.flatnonzero(np.abs(np.diff(pulses, axis=0)).max(axis=1) > 0)
    return ((changed[-1] + 1) * 0.02 - t0) / cycle_s


class _Link:
    """A link that records what is sent."""

    name = "test link"

    def __init__(self) -> None:
        self.sent: list[bytes] = []

    def write(self, data: bytes) -> None:
        self.sent.append(data)

    def read_available(self) -> bytes:
        return b""

    def close(self) -> None:
        pass


class _Plans:
    """A planner whose switches are given by the test (None: not ready yet)."""

    def __init__(self, switches: dict, ready_after: int = 0) -> None:
        self.switches, self.ready_after, self.asked = switches, ready_after, []

    def get(self, playing, new):
        self.asked.append((playing, new))
        if len(self.asked) <= self.ready_after:
            return None
        return self.switches.get((playing, new))


@pytest.fixture(scope="module")
def bank_and_switch(tmp_path_factory):
    """A 4-heading bank exported for the SSC-32 (its show) and one real switch, drive_000_1
    to go_020_60, planned, exported and read back by the worker's function."""
    from test_drive_bank import drive_library

    from firmware_export.cli.commands.play import _exported
    from firmware_export.live.drive import Bank
    from firmware_export.live.plan_ahead import plan_switch
    from firmware_export.live.show import show_of
    from firmware_export.verified_export import verify_export

    folder = tmp_path_factory.mktemp("bank")
    lib = drive_library(folder, "{headings: 4, speeds: [0.5], top: 0.8}")

    class _Args:
        sequence = None
        no_cache = False

    files, robot = _exported(_Args(), lib, "ssc32")
    verified = verify_export(files, robot)
    show = show_of(verified, "ssc32", robot)
    share = float(verified.manifest["acceleration_share"])
    sw = plan_switch(str(lib), "drive_000_1", "go_020_60", share, "ssc32")
    assert sw.show is not None, sw.reason
    return show, Bank(verified.manifest["drive"]), sw


def _drive(show, bank, plans, script, monkeypatch, frames: int):
    """Stream ``script`` (time [s] -> Command) for at most ``frames`` frames, unpaced."""
    import firmware_export.live.drive_stream as ds

    class _Fast(ds.Pacer):
        def next(self) -> None:
            self.frames += 1

    monkeypatch.setattr(ds, "Pacer", _Fast)
    link, lines = _Link(), []
    clock = {"t": 0.0}

    def poll(now: float) -> Reading:
        clock["t"] += 0.02
        return Reading(script(clock["t"]) if clock["t"] < frames * 0.02 else None)

    stream = ds.DriveStream(show, bank, link, lines.append, poll,
                            lambda c, cur: steer(bank, Grid(lambda _h: 150.0, 0.0), c, cur),
                            plans)
    stream.run(lambda: clock["t"])
    return link, lines


def _forward_then_20_deg(bank, at_s: float):
    """The bank's forward walk until ``at_s``, then 60 mm/s at 20 deg (go_020_60)."""
    def script(t: float) -> Command:
        if t < at_s:
            return Command(bank.moves["drive_000_1"]["speed_mm_s"])
        return Command(60 * np.cos(np.radians(20)), 60 * np.sin(np.radians(20)))
    return script


def _segments(lines):
    return [ln.split()[1] for ln in lines if ln.startswith("playing ")]


@pytest.mark.slow
def test_a_switch_exports_only_what_it_can_play(bank_and_switch):
    """From drive_000_1 to go_020_60: the stand, the loop playing (to be compared with the
    bank's, frame for frame: it is), the transition, the new loop and its stop; not the
    playing move's start or stop, nor the new move's start."""
    show, _bank, sw = bank_and_switch
    names = {r.name for r in sw.show.rows}
    assert names == {"hold:stand", "loop:drive_000_1", "drive_000_1->go_020_60",
                     "loop:go_020_60", "stop:go_020_60"}
    mine, theirs = (s.rows[s.segment("loop:drive_000_1")] for s in (sw.show, show))
    assert sw.show.frames[mine.first:mine.first + mine.frames] == \
        show.frames[theirs.first:theirs.first + theirs.frames]


@pytest.mark.slow
def test_a_ready_switch_is_joined_at_the_loops_end(bank_and_switch, monkeypatch):
    show, bank, sw = bank_and_switch
    plans = _Plans({("drive_000_1", "go_020_60"): sw}, ready_after=3)

    script = _forward_then_20_deg(bank, 4.0)
    link, lines = _drive(show, bank, plans, script, monkeypatch, 700)
    segs = _segments(lines)
    k = segs.index("drive_000_1->go_020_60")
    assert segs[k - 1] == "loop:drive_000_1" and segs[k + 1] == "loop:go_020_60", segs
    assert segs[-1] == "hold:stand" and "stop:go_020_60" in segs
    # what was sent is the bank's frames, then the switch's, each byte for byte
    row = sw.show.rows[sw.show.segment("drive_000_1->go_020_60")]
    part = list(sw.show.frames[row.first:row.first + row.frames])
    at = next(i for i in range(len(link.sent)) if link.sent[i:i + row.frames] == part)
    loop = show.rows[show.segment("loop:drive_000_1")]
    assert link.sent[at - loop.frames:at] == list(
        show.frames[loop.first:loop.first + loop.frames])


@pytest.mark.slow
def test_a_refused_switch_falls_back_to_the_bank(bank_and_switch, monkeypatch):
    from firmware_export.live.plan_ahead import Switch

    show, bank, _sw = bank_and_switch
    plans = _Plans({("drive_000_1", "go_020_60"): Switch("drive_000_1", "go_020_60", None,
                                                         0.1, "a check failed")})

    script = _forward_then_20_deg(bank, 3.0)
    _link, lines = _drive(show, bank, plans, script, monkeypatch, 500)
    assert any("refused: a check failed" in ln for ln in lines), lines
    assert "go_020_60" not in " ".join(_segments(lines))
    assert all(s in {r.name for r in show.rows} for s in _segments(lines))


@pytest.mark.slow
def test_a_switch_timed_otherwise_is_never_joined(bank_and_switch, monkeypatch):
    """Sabotage: the switch's copy of loop:drive_000_1 differs in one frame; the stream
    refuses to join it (its junction was checked against another loop)."""
    from dataclasses import replace

    show, bank, sw = bank_and_switch
    row = sw.show.rows[sw.show.segment("loop:drive_000_1")]
    frames = list(sw.show.frames)
    frames[row.first + 3] = frames[row.first + 4]
    bad = replace(sw, show=replace(sw.show, frames=tuple(frames)))
    plans = _Plans({("drive_000_1", "go_020_60"): bad})

    script = _forward_then_20_deg(bank, 3.0)
    link, lines = _drive(show, bank, plans, script, monkeypatch, 500)
    assert any("timed otherwise" in ln for ln in lines), lines
    assert "drive_000_1->go_020_60" not in _segments(lines)
    sent = set(link.sent)
    assert sent <= set(show.frames), "a frame not of the bank's export was sent"


def _maestro_frames(commands: list) -> list:
    """The Maestro's decoded packets merged into frames of every channel, in µs."""
    frames, current = [], {}
    for t, vals in commands:
        if any(ch in current for ch in vals):
            frames.append((t, {ch: q / 4.0 for ch, q in current.items()}))
            current = {}
        current.update(vals)
    if current:
        frames.append((0.0, {ch: q / 4.0 for ch, q in current.items()}))
    return frames


@pytest.mark.slow
def test_continuous_mode_on_a_maestro(tmp_path):
    """100 mm/s forward (no bank move has it) into the Maestro emulator: planned, played,
    reached; then standing; every frame within the limits."""
    from firmware_export.bench.emulators import MaestroEmulator
    from firmware_export.frame_limits import frame_findings
    from planner.model.robot import load_robot

    cmds = tmp_path / "cmds.csv"
    cmds.write_text("t_s,vx_mm_s,vy_mm_s,yaw_deg_s\n0,100,0,0\n9,0,0,0\n14,0,0,0\n")
    with MaestroEmulator() as emu:
        r = subprocess.run([sys.executable, "-m", "firmware_export.cli.main", "drive",
                            str(EXAMPLES / "library" / "drive.yaml"), "--port", emu.port,
                            "--target", "maestro", "--input", str(cmds)],
                           capture_output=True, text=True, timeout=600)
        frames = _maestro_frames(list(emu.commands))
    assert r.returncode == 0, r.stderr
    assert "playing loop:go_000_100" in r.stdout and "refused" not in r.stdout, r.stdout
    vel = body_velocity(frames, PAPER_ROBOT)
    latency = int(re.findall(r"latency (\d+) frames to go_000_100", r.stdout)[0])
    assert _reach(vel, 0.0, 9.0, (100.0, 0.0, 0.0), 1.1) <= latency / 55 + TRANSITION_CYCLES
    found = frame_findings(pulses_to_angles(frames, PAPER_ROBOT), load_robot(PAPER_ROBOT))
    assert found.ok, found.lines[:3]


def test_a_longer_cycle_keeps_the_speed_where_acceleration_binds():
    """By hand: 1.0522^2 / 1.04 = 1.0645 s, up to whole 20 ms frames 1.08 s; a shortest
    cycle just above the asked one (even by round-off) still gives a frame more; exactly on
    a frame stays."""
    from planner.errors import CycleTooShortError
    from planner.library.drive_switch import longer_cycle

    assert longer_cycle(CycleTooShortError("", 1.04, 1.0522), 0.02) == pytest.approx(1.08)
    assert longer_cycle(CycleTooShortError("", 1.0, 1.0001), 0.02) == pytest.approx(1.02)
    # a shortest within round-off of the cycle: still a frame longer, never the same cycle
    assert longer_cycle(CycleTooShortError("", 1.0, 1.0 + 1e-12), 0.02) == pytest.approx(1.02)
    assert longer_cycle(CycleTooShortError("", 1.0, 1.06 ** 0.5), 0.02) == pytest.approx(1.06)
    assert longer_cycle(CycleTooShortError("", 1.0, 1.061 ** 0.5), 0.02) == pytest.approx(1.08)


@pytest.mark.slow
def test_a_command_whose_entrys_cycle_is_too_short_plans_at_its_speed(tmp_path, monkeypatch):
    """go_330_110 (0.7 of the envelope at 330 deg) takes the 330 deg entry's walk with the
    library's 25 mm step and at the bank's share (0.98): its 1.04 s cycle is short for that
    stride. Planned again with a longer cycle, it plays 110 mm/s at 330 deg, by the test's
    FK of the pulses sent."""
    import json

    import firmware_export.live.plan_ahead as pa

    monkeypatch.setenv("HEXAPLAN_CACHE_DIR", str(tmp_path / "cache"))
    monkeypatch.setattr(pa, "_CACHE", {})
    env = json.loads((EXAMPLES / "envelopes" / "paper-hexapod-tripod.json").read_text())
    cycles = {h["heading_deg"]: h["cycle_time_s"] for h in env["headings"]}
    assert cycles[330.0] == pytest.approx(1.04)
    library = str(EXAMPLES / "library" / "drive.yaml")
    sw = pa.plan_switch(library, "drive_000_1", "go_330_110", 0.98, "ssc32")
    assert sw.show is not None, sw.reason
    row = sw.show.rows[sw.show.segment("loop:go_330_110")]
    assert row.frames * 0.02 > 1.04 + 1e-9
    sent = [(k * 0.02, {int(c): int(p) for c, p in re.findall(rb"#(\d+)P(\d+)", f)})
            for k, f in enumerate(sw.show.frames[row.first:row.first + row.frames] * 3)]
    vel = np.nanmean(body_velocity(sent, PAPER_ROBOT)[row.frames:2 * row.frames], axis=0)
    assert np.hypot(vel[0], vel[1]) == pytest.approx(110.0, rel=0.02)
    assert np.degrees(np.arctan2(vel[1], vel[0])) % 360 == pytest.approx(330.0, abs=1.0)
    monkeypatch.setattr(pa, "CYCLE_TRIES", 1)              # the entry's cycle alone
    monkeypatch.setattr(pa, "_CACHE", {})
    refused = pa.plan_switch(library, "drive_000_1", "go_330_110", 0.98, "ssc32")
    assert refused.show is None and "expected at least" in refused.reason
