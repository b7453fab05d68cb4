"""One set of keys for every protocol: the library's ``commands`` (with defaults) are the
player's command bytes and ``play``'s keys alike; ``q`` is play's own; the defaults never
run out with a traceback."""

from __future__ import annotations

import json
import sys

import pytest
import yaml
from conftest import EXAMPLES, PAPER_ROBOT, OnATerminal

from firmware_export.bench.emulators import Ssc32Emulator
from firmware_export.cli.main import main
from firmware_export.routes import default_commands, routes_for
from firmware_export.table import SegmentRow
from gaits.infra.errors import HexaplanError

LIBRARY = EXAMPLES / "library" / "moves.yaml"


def _library(tmp_path, commands: dict, moves=None):
    data = {"name": "keys", "robot": str(PAPER_ROBOT), "stand": {},
            "defaults": {"pattern": {"type": "tripod"}, "cycle": {"time_s": "fastest"},
                         "swing": {"step_height_mm": 30.0}},
            "moves": moves or {"forward": {"body": {"stride": {"x_mm": 60.0}}},
                               "wave_forward": {"pattern": {"type": "wave"},
                                                "body": {"stride": {"x_mm": 40.0}}}},
            "transitions": {"pairs": []}, "commands": commands}
    path = tmp_path / "keys.yaml"
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return path


@pytest.fixture(scope="module")
def chosen(tmp_path_factory):
    """forward on 'w' (wave_forward's default letter) and stand on 'x'."""
    tmp = tmp_path_factory.mktemp("keys")
    lib = _library(tmp, {"forward": "w", "stand": "x"})
    exports = {}
    for target in ("ssc32", "pic18-player"):
        out = tmp / target
        assert main(["export", str(lib), "-o", str(out), "--target", target]) == 0
        exports[target] = json.loads((out / "manifest.json").read_text()), out
    return exports


@pytest.mark.slow
def test_the_librarys_commands_are_every_protocols(chosen):
    streamed, _ = chosen["ssc32"]
    player, _ = chosen["pic18-player"]
    assert streamed["commands"]["forward"] == "w" and streamed["commands"]["stand"] == "x"
    assert streamed["commands"]["wave_forward"] not in ("w", "x", "q")
    assert player["player"]["commands"] == streamed["commands"]


@pytest.mark.slow
def test_a_key_plays_the_librarys_move_over_the_ssc32(chosen):
    _, out = chosen["ssc32"]
    with Ssc32Emulator() as emu:
        term = OnATerminal([sys.executable, "-m", "firmware_export.cli.main", "play", str(out),
                            "--robot", str(PAPER_ROBOT), "--port", emu.port, "--protocol",
                            "ssc32"])
        first = term.first
        term.type(b"", 0.5)
        term.type(b"w", 3.0)
        term.type(b"q")
        code, rest, err = term.finish()
    assert code == 0, err
    assert "'w' forward" in first and "'x' stand" in first
    played = [ln.split()[1] for ln in rest.splitlines() if ln.startswith("playing ")]
    assert "loop:forward" in played and "loop:wave_forward" not in played


@pytest.mark.parametrize(("commands", "words"), [
    ({"forward": "q"}, "commands.forward"),
    ({"wave_forward": " "}, "commands.wave_forward"),
])
def test_plays_own_keys_are_not_a_moves(tmp_path, capsys, commands, words):
    lib = _library(tmp_path, commands)
    assert main(["validate", str(lib)]) == 2
    err = capsys.readouterr().err
    assert words in err and "q quits play, space is stand's" in err and ":" in err.split()[2]


def test_the_default_keys_skip_q_and_never_run_out():
    assert "q" not in default_commands(("stand", "quick", "quiet", "queue")).values()
    goals = ("stand", *(f"move{i:03d}" for i in range(200)))
    keys = default_commands(goals)
    assert len(set(keys.values())) == len(keys) == 95 - 1     # printable ASCII, less q
    assert all(" " <= c <= "~" and c != "q" for c in keys.values())


def test_a_player_needs_a_command_for_every_goal_a_stream_does_not():
    rows = [SegmentRow("hold:stand", "hold", "stand", "stand", 0, 1, (0, *range(1, 121)))]
    for i in range(120):
        rows.append(SegmentRow(f"loop:m{i}", "loop", f"m{i}", f"m{i}", i + 1, 1, (i + 1, 0)))
    streamed = routes_for(tuple(rows), "big", None, None, False)
    assert len(streamed.goals) == 121 and len(streamed.commands) == 95 - 1
    with pytest.raises(HexaplanError, match="121 moves and poses, 27 without a command"):
        routes_for(tuple(rows), "big", None, None, True)
