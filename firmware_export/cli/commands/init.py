"""``hexaplan init FOLDER [--preset NAME]``: a new robot to edit, that plans as written.

The folder gets ``robot.yaml`` (every key commented: what it means, how to measure it)
and ``tripod.yaml`` (a tripod walk for it), written together or not at all; an existing
path is refused, so nothing of the user's is ever replaced. ``docs/your-own-robot.md``
goes on from there.
"""

from __future__ import annotations

import argparse
import re

from gaits.infra.errors import HexaplanError

__all__ = ["run"]

ROBOT_FILE = "robot.yaml"
SPEC_FILE = "tripod.yaml"


def run(args: argparse.Namespace) -> int:
    """Run ``hexaplan init``; returns the exit code."""
    from gaits.infra.output_folder import new_folder
    from planner.model.presets import PRESETS, robot_file_text, tripod_spec_text

    name = args.folder.name
    if args.folder.suffix in (".yaml", ".yml"):
        raise HexaplanError(f"{args.folder}: got a file name; expected a new folder's path "
                            f"(init writes {ROBOT_FILE} and {SPEC_FILE} into it)")
    if not re.fullmatch(r"[A-Za-z0-9][A-Za-z0-9_.-]{0,63}", name):
        raise HexaplanError(f"{args.folder}: folder name {name!r}; expected letters, digits, "
                            "'_', '-' or '.' (it names the robot), at most 64")
    files = {ROBOT_FILE: robot_file_text(name, args.preset).encode(),
             SPEC_FILE: tripod_spec_text(name, args.preset, ROBOT_FILE).encode()}
    written = new_folder(args.folder, files)
    print(f"wrote {', '.join(map(str, written))}: {PRESETS[args.preset].summary}")
    print(f"next: hexaplan validate {written[0]}, then hexaplan plan {written[1]} -o "
          f"{args.folder / 'plan'}")
    return 0
