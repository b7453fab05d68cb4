"""The parsers of the commands that make robot files: ``init``, ``import-urdf``, ``export-urdf``.

Each runs in its module of :mod:`firmware_export.cli.commands` (``init``, ``urdf``).
"""

from __future__ import annotations

import argparse

from firmware_export.cli.arg_types import Parser, file_path, folder_path, leg_map, number_pair
from planner.model.presets import PRESETS

__all__ = ["add_robot_commands"]


def add_robot_commands(sub: argparse._SubParsersAction[Parser]) -> None:
    """Add ``init``, ``import-urdf`` and ``export-urdf`` to the subcommands ``sub``."""
    p = sub.add_parser("init", help="a new robot folder to edit: a commented robot file and "
                                    "a tripod spec that plan as written")
    p.add_argument("folder", type=folder_path, help="the folder to create (it names the robot)")
    p.add_argument("--preset", choices=tuple(PRESETS), default="paper",
                   help="the build to start from: " + "; ".join(
                       f"{k}: {v.summary}" for k, v in PRESETS.items()) + " (default paper)")
    p.set_defaults(handler="init")

    p = sub.add_parser("import-urdf", help="a robot file from a URDF (legs found, fitted and "
                                           "proved by FK; each value's source commented)")
    p.add_argument("urdf", type=file_path, help="the URDF file")
    p.add_argument("-o", "--output", type=file_path, required=True,
                   help="the robot file to write (a new path: nothing is replaced)")
    p.add_argument("--servo", choices=tuple(PRESETS), required=True,
                   help="the servo preset whose figures a URDF lacks (its pulse model, "
                        "acceleration, and any velocity or effort limit not given): "
                        + ", ".join(PRESETS))
    p.add_argument("--legs", type=leg_map, metavar="MAP",
                   help="each leg's foot link, LF=link,LM=link,LR=link,RF=link,RM=link,"
                        "RR=link (default: the leaf links below three moving joints, named "
                        "by position)")
    p.add_argument("--forward", choices=("+x", "+y", "-x", "-y"), default="+x",
                   help="the root link's axis that is the robot's front (default +x, as "
                        "ROS's REP 103 has it)")
    p.add_argument("--standing-mm", type=number_pair(1, 3000, "mm"), metavar="REACH,HEIGHT",
                   help="the standing foot: reach out from the coxa axis and height below the "
                        "hip [mm] (default: the LF foot with its femur and tibia mid-range)")
    p.set_defaults(handler="urdf")

    p = sub.add_parser("export-urdf", help="a URDF of a robot file, for RViz, MuJoCo and ROS 2")
    p.add_argument("robot", type=file_path, help="robot YAML file")
    p.add_argument("-o", "--output", type=file_path, required=True,
                   help="the URDF file to write (a new path: nothing is replaced)")
    p.set_defaults(handler="urdf")
