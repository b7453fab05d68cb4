"""``hexaplan drive``: steer the robot with velocity commands onto a drive bank's moves.

SOURCE is a library with a ``drive`` section, or its export folder (with ``--robot``). The
commands come from ``--input FILE.csv`` (``t_s,vx_mm_s,vy_mm_s,yaw_deg_s``) or the keys.
Each is mapped onto the bank (:mod:`firmware_export.live.drive`); a library player is sent
the move's command byte (and keep-alives), a streamed controller is sent its frames, the
move changing at a segment boundary. The display shows each command, the move chosen, its
speed and, from a player, each segment reported with the time since the command.
"""

from __future__ import annotations

import argparse
import signal
import sys
import time
from dataclasses import dataclass
from types import FrameType
from typing import Any

from firmware_export.cli.commands.play import STOP_SIGNALS, _verified
from firmware_export.live.protocols import BAUDS
from gaits.infra.errors import HexaplanError

__all__ = ["run"]


@dataclass
class _State:
    """What the run has: the goal and command now, the stop signals, the key reader."""

    goal: str
    cmd: Any = None
    stops: int = 0
    reader: Any = None


def run(args: argparse.Namespace) -> int:
    """Run ``hexaplan drive``; returns the exit code."""
    from firmware_export.live.drive import Bank, Command, CsvCommands, KeyCommands, read_drive_csv
    from firmware_export.live.keys import KeyReader
    from firmware_export.live.player_link import goal_player
    from firmware_export.live.protocols import PLAYERS
    from firmware_export.live.serial_link import PortLostError, open_link
    from firmware_export.live.session import Session
    from firmware_export.live.show import show_of
    from planner.model.robot import load_robot

    rows = read_drive_csv(args.input) if args.input != "keys" else None
    if rows is None and not sys.stdin.isatty():
        raise HexaplanError("--input: keys, and stdin is no terminal; expected a terminal to "
                            "type on, or --input FILE.csv")
    given = load_robot(args.robot) if args.robot else None
    verified, robot = _verified(args, given)
    drive = verified.manifest.get("drive")
    if not isinstance(drive, dict):
        raise HexaplanError(f"{args.source}: no drive bank; expected a library with a drive "
                            "section (or its export)")
    show = show_of(verified, args.target, robot, str(args.source))
    routes = show.routes
    stand = routes.goals[routes.stand_goal] if routes and routes.stand_goal is not None \
        else "stand"
    bank = Bank(drive, stand)
    link = open_link(args.port, args.baud or BAUDS[args.target])
    keys = KeyCommands()
    csv_input = CsvCommands(rows) if rows is not None else None
    state = _State(stand)
    start = time.monotonic()

    def say(line: str) -> None:
        print(line, flush=True)

    def command_now() -> Command | None:
        if csv_input is not None:
            return csv_input.at(time.monotonic() - start)
        keys.feed(state.reader.poll())
        return None if keys.quit else keys.cmd

    def next_goal() -> str | None:
        cmd = command_now()
        if cmd is None:
            return None
        choice = bank.choose(cmd, state.goal)
        if cmd != state.cmd or choice.goal != state.goal:
            v, yaw = bank.speed_of(choice.goal)
            say(f"command {cmd.text()} -> {choice.goal} ({v:.0f} mm/s, {yaw:+.0f} deg/s)"
                + (f"; {choice.note}" if choice.note else ""))
        state.cmd, state.goal = cmd, choice.goal
        return choice.goal

    saved = {s: signal.getsignal(s) for s in STOP_SIGNALS}

    def on_signal(_sig: int, _frame: FrameType | None) -> None:
        state.stops += 1

    try:
        for s in STOP_SIGNALS:
            signal.signal(s, on_signal)
        reader = KeyReader() if csv_input is None else None
        if reader is not None:
            state.reader = reader.__enter__()
            say("keys: arrows or WASD walk and strafe, Q/E turn, +/- speed, space stands, "
                "x stands and ends")
        try:
            if args.target in PLAYERS:
                goal_player(show, link, next_goal, say, lambda: state.stops > 0)
            else:
                session = Session(show, link, say)

                def between() -> None:
                    if state.stops > 1:
                        session.abort()
                    if session.stopping:
                        return
                    goal = next_goal() if not state.stops else None
                    if goal is None:
                        session.stop()
                    else:
                        session.command(goal)

                say(session.run(None, between).summary())
        finally:
            if reader is not None:
                reader.__exit__(None, None, None)
        return 0
    except PortLostError as err:
        print(f"hexaplan: error: {err}", file=sys.stderr, flush=True)
        return 1
    finally:
        link.close()
        for s, handler in saved.items():
            signal.signal(s, handler)
