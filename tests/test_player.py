"""The PIC18 player, run in gpsim: pulses decoded from the simulator's log of pin writes.

Everything asserted here comes from gpsim's log (each write to LATA/LATB/LATC with its
cycle count) and the exported frames.bin, never from the player's source or variables.
One cycle is 62.5 ns at 64 MHz: a step of 4.6875 us is 75 cycles, 900 us is 14,400 and
a 20 ms frame 320,000.
"""

from __future__ import annotations

import json
import re
import subprocess

import numpy as np
import pytest
from conftest import EXAMPLES, need

from firmware_export.cli.main import main

LATCHES = {"lata": "A", "latb": "B", "latc": "C"}



@pytest.fixture(scope="module")
def player(tmp_path_factory):
    need("gpasm")
    out = tmp_path_factory.mktemp("player") / "tripod"
    assert main(["export", str(EXAMPLES / "gaits" / "tripod.yaml"), "-o", str(out),
                 "--target", "pic18-player"]) == 0
    return out


def run_gpsim(folder, cycles, stop_at=None):
    """Run player_26k22 in gpsim for ``cycles``; RC5 driven low from ``stop_at``."""
    gpsim = need("gpsim")
    script = []
    if stop_at is not None:
        script += ["stimulus asynchronous_stimulus", "initial_state 1", "start_cycle 0",
                   f"{{ {stop_at}, 0 }}", "name stopstim", "end", "node nstop",
                   "attach nstop stopstim portc5"]
    else:  # the stop input held high: never stop
        script += ["stimulus asynchronous_stimulus", "initial_state 1", "start_cycle 0",
                   f"{{ {cycles * 2}, 1 }}", "name highstim", "end", "node nstop",
                   "attach nstop highstim portc5"]
    script += ["log on run.log", "log w 0xf89", "log w 0xf8a", "log w 0xf8b",
               f"break c {cycles}", "run", "quit"]
    (folder / "run.stc").write_text("\n".join(script) + "\n")
    subprocess.run([gpsim, "-i", "-s", "player_26k22.cod", "-c", "run.stc"], cwd=folder,
                   capture_output=True, text=True, timeout=600, check=True)
    return (folder / "run.log").read_text()


def pulses(log, pins):
    """Per channel (manifest column order): lists of rise and fall cycles."""
    index = {}
    for col, pin in enumerate(pins):
        index.setdefault(pin[1], []).append((col, int(pin[2])))
    rises = [[] for _ in pins]
    falls = [[] for _ in pins]
    state = {"A": 0, "B": 0, "C": 0}
    cycle = None
    for line in log.splitlines():
        m = re.match(r"^0x([0-9A-Fa-f]+) p18f", line)
        if m:
            cycle = int(m.group(1), 16)
            continue
        m = re.search(r"Wrote: 0x([0-9A-Fa-f]+) to (lat[abc])\(", line)
        if not m:
            continue
        port = LATCHES[m.group(2)]
        new, old = int(m.group(1), 16) & 0xFF, state[port]
        for col, bit in index.get(port, []):
            if new >> bit & 1 and not old >> bit & 1:
                rises[col].append(cycle)
            elif old >> bit & 1 and not new >> bit & 1:
                falls[col].append(cycle)
        state[port] = new
    n = min(min(map(len, falls)), min(map(len, rises)))
    return np.array([r[:n] for r in rises]).T, np.array([f[:n] for f in falls]).T


def decoded(folder, cycles, stop_at=None):
    manifest = json.loads((folder / "manifest.json").read_text())
    pins = list(manifest["player"]["pins"].values())
    rise, fall = pulses(run_gpsim(folder, cycles, stop_at), pins)
    width = fall - rise
    steps = np.round((width - 14_400) / 75).astype(int)
    table = np.frombuffer((folder / "frames.bin").read_bytes(), dtype=np.uint8)
    return manifest, rise, width, steps, table.reshape(-1, 18)


def test_player_assembles_for_both_parts_without_warnings(player):
    gpasm = need("gpasm")
    for stem in ("player", "player_26k22"):
        run = subprocess.run([gpasm, "-o", "check.hex", f"{stem}.asm"], cwd=player,
                             capture_output=True, text=True)
        assert run.returncode == 0 and not (run.stdout + run.stderr).strip(), run.stdout
        assert (player / f"{stem}.hex").read_bytes() == (player / "check.hex").read_bytes()
    manifest = json.loads((player / "manifest.json").read_text())
    mem = manifest["memory"]["pic18-player"]
    assert mem["capacity_bytes"] == 65536 and mem["table_bytes"] < 65536
    assert mem["table_bytes"] - mem["reserve_bytes"] == (player / "frames.bin").stat().st_size


def test_pulses_frames_and_sequence_are_exact_through_the_loop(player):
    frames = 170
    manifest, rise, width, steps, table = decoded(player, frames * 320_000 + 1000)
    assert rise.shape[0] >= 165
    # Every pulse: 900 us + step x 4.6875 us, to one instruction cycle.
    assert np.max(np.abs(width - (14_400 + 75 * steps))) <= 1
    # All channels rise within one step; frames start 20 ms apart (+-1 us = 16 cycles),
    # and on average exactly (no drift).
    assert np.max(rise.max(axis=1) - rise.min(axis=1)) < 75
    starts = rise.min(axis=1)
    assert np.max(np.abs(np.diff(starts) - 320_000)) <= 16
    assert abs((starts[-1] - starts[0]) / (len(starts) - 1) - 320_000) < 1
    # The sequence played: frame 0 held, the start, the loop, and the loop again.
    seg = manifest["player"]["segments"]
    stand = manifest["player"]["stand_frames"]
    lo, hi = seg["loop"]
    expected = [0] * (stand + 1) + list(range(1, hi + 1))
    while len(expected) < len(steps):
        expected += list(range(lo, hi + 1))
    expected = expected[:len(steps)]
    assert len(steps) > stand + 1 + hi + 10, "ran past the loop's wrap"
    np.testing.assert_array_equal(steps, table[expected])


def test_stop_command_mid_loop_plays_the_stop_at_the_next_boundary(player):
    manifest = json.loads((player / "manifest.json").read_text())
    seg = manifest["player"]["segments"]
    stand = manifest["player"]["stand_frames"]
    lo, hi = seg["loop"]
    first, last = seg["stop"]
    m = hi - lo + 1
    second_loop = stand + 1 + hi                       # played index of its first frame
    stop_at = (second_loop + m // 2) * 320_000         # mid-way through the second loop
    total = second_loop + m + (last - first + 1) + 10
    _, _, width, steps, table = decoded(player, total * 320_000 + 1000, stop_at)
    assert np.max(np.abs(width - (14_400 + 75 * steps))) <= 1
    expected = ([0] * (stand + 1) + list(range(1, hi + 1)) + list(range(lo, hi + 1))
                + list(range(first, last + 1)))
    expected += [last] * (len(steps) - len(expected))
    np.testing.assert_array_equal(steps, table[expected[:len(steps)]])


def _export_with_robot(tmp_path, robot_text, capsys):
    """Export the tripod for the player on a robot file of ``robot_text``: (code, stderr)."""
    robot = tmp_path / "robot.yaml"
    robot.write_text(robot_text)
    spec = tmp_path / "tripod.yaml"
    spec.write_text((EXAMPLES / "gaits" / "tripod.yaml").read_text()
                    .replace("../robots/paper-hexapod.yaml", str(robot)))
    capsys.readouterr()
    code = main(["export", str(spec), "-o", str(tmp_path / "out"), "--target", "pic18-player"])
    return code, capsys.readouterr().err


PINS = dict(zip([f"{leg}_{j}" for leg in ("LF", "LM", "LR", "RF", "RM", "RR")
                 for j in ("coxa", "femur", "tibia")],
                [f"RA{k}" for k in range(8)] + [f"RB{k}" for k in range(8)] + ["RC0", "RC1"],
                strict=True))


def _with_pins(pins):
    import yaml
    from conftest import paper_robot_data

    data = paper_robot_data()
    data["controllers"] = {"pic18_player": {"pins": pins}}
    return yaml.safe_dump(data, sort_keys=False)


def test_pin_map_from_the_robot_file_reaches_the_player(tmp_path, capsys):
    """A full pin map of the robot file's player section is the manifest's and the code's."""
    code, err = _export_with_robot(tmp_path, _with_pins(PINS), capsys)
    assert code == 0, err
    manifest = json.loads((tmp_path / "out" / "manifest.json").read_text())
    assert manifest["player"]["pins"] == PINS
    asm = (tmp_path / "out" / "player.asm").read_text()
    channel = {j["leg"] + "_" + j["joint"]: j["channel"] for j in manifest["servo_order"]}
    for label, pin in PINS.items():
        assert f":{channel[label]} {pin}" in asm


@pytest.mark.parametrize(("change", "message"), [
    (lambda p: p.update(LM_coxa=p["LF_coxa"]),
     r"controllers\.pic18_player\.pins: .*each pin once \(RA0 for LF_coxa and LM_coxa\)"),
    (lambda p: p.pop("RR_tibia"),
     r"controllers\.pic18_player\.pins: .*every joint .*\(missing: RR_tibia\)"),
    (lambda p: p.update(LF_coxa="RC5"),
     r"controllers\.pic18_player\.pins: .*LF_coxa: RC5: one of RA0"),
    (lambda p: p.update(LF_coxa="RD1"), r"controllers\.pic18_player\.pins\.LF_coxa: got 'RD1'"),
    (lambda p: p.update(LF_knee="RC4"), r"controllers\.pic18_player\.pins\.LF_knee"),
])
def test_pin_map_errors_name_the_robot_file_line_and_key(tmp_path, capsys, change, message):
    pins = dict(PINS)
    change(pins)
    code, err = _export_with_robot(tmp_path, _with_pins(pins), capsys)
    assert code == 2 and len(err.strip().splitlines()) == 1, err
    assert re.search(rf"robot\.yaml:\d+:\d+: {message}", err), err
    assert not (tmp_path / "out").exists()


def test_a_pin_on_a_joint_is_refused_where_it_is_written(tmp_path, capsys):
    """Pins belong to the player's section, not to the planner's joints."""
    import yaml
    from conftest import paper_robot_data

    data = paper_robot_data()
    data["legs"]["LF"]["joints"]["coxa"]["pin"] = "RB5"
    code, err = _export_with_robot(tmp_path, yaml.safe_dump(data, sort_keys=False), capsys)
    assert code == 2
    assert re.search(r"robot\.yaml:\d+:\d+: legs\.LF\.joints\.coxa\.pin: unknown key", err)


def test_walk_without_start_or_stop_loops_from_the_first_frame(tmp_path):
    """No start transition and no stop segment: the player loops from frame 0 on."""
    need("gpasm")
    gpsim = need("gpsim")
    spec = tmp_path / "loop.yaml"
    spec.write_text((EXAMPLES / "gaits" / "tripod.yaml").read_text()
                    .replace("../robots/", str(EXAMPLES / "robots") + "/")
                    .replace("start_from_standing: true", "start_from_standing: false")
                    .replace("end_standing: true", "end_standing: false")
                    .replace("count: 4", "count: 1"))
    out = tmp_path / "out"
    assert main(["export", str(spec), "-o", str(out), "--target", "pic18-player"]) == 0
    manifest = json.loads((out / "manifest.json").read_text())
    seg = manifest["player"]["segments"]
    assert seg["loop"][0] == 0 and seg["stop"] is None
    assert gpsim
    frames = manifest["player"]["stand_frames"] + 1 + 2 * (seg["loop"][1] + 1) + 3
    _, _, width, steps, table = decoded(out, frames * 320_000 + 1000)
    assert np.max(np.abs(width - (14_400 + 75 * steps))) <= 1
    stand = manifest["player"]["stand_frames"]
    expected = [0] * stand
    while len(expected) < len(steps):
        expected += list(range(seg["loop"][1] + 1))
    np.testing.assert_array_equal(steps, table[expected[:len(steps)]])
