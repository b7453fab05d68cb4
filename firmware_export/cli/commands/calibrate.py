"""``hexaplan calibrate``: set each servo's trim and direction with the robot connected."""

from __future__ import annotations

import argparse

__all__ = ["run"]


def run(args: argparse.Namespace) -> int:
    """Run ``hexaplan calibrate``; returns the exit code."""
    from firmware_export.cli.commands.play import BAUDS
    from firmware_export.live.calibrate import Calibration, hold
    from firmware_export.live.keys import KeyReader
    from firmware_export.live.serial_link import open_link
    from planner.ik.joint_path import standing_angles
    from planner.model.robot import load_robot

    robot = load_robot(args.robot)
    cal = Calibration(robot, args.robot, args.protocol, standing_angles(robot))
    link = open_link(args.port, args.baud or BAUDS[args.protocol])

    def say(line: str) -> None:
        print(line, flush=True)

    try:
        hold(link, cal)
        say("keys: n/p next/previous joint, +/- trim 1 us, ]/[ trim 10 us, d direction test, "
            "r reverse direction, w write and quit, q quit")
        say(cal.status())
        with KeyReader() as keys:
            while True:
                try:
                    typed = keys.poll(0.1)
                except EOFError:
                    say("input closed: quit without writing")
                    return 0
                for ch in typed:
                    action = cal.key(ch, link.write, say)
                    if action == "write":
                        for line in cal.write():
                            say(line)
                        return 0
                    if action == "quit":
                        say("quit without writing")
                        return 0
    except KeyboardInterrupt:
        say("interrupted: quit without writing")
        return 0
    finally:
        link.close()
