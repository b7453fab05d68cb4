"""The ``hexaplan`` command line: parses arguments and runs a command.

Every HexaplanError becomes one line on stderr and exit code 2. The CLI lives in the last
stage of the data flow because it drives every stage; the commands are in
:mod:`firmware_export.cli.commands`.
"""

from __future__ import annotations

import argparse
import importlib
import os
import signal
import sys
from collections.abc import Sequence
from typing import NoReturn

from firmware_export.cli.arg_types import (
    Parser,
    file_path,
    folder_path,
    name_text,
    number,
    robot_after,
    whole,
)
from firmware_export.cli.flags import as_flags
from firmware_export.cli.interrupts import interrupted, interrupts_seen, watch_interrupts
from firmware_export.cli.live_parsers import add_live_commands
from firmware_export.cli.robot_parsers import add_robot_commands
from firmware_export.rounding.modes import SEQUENCE_ROUNDING
from firmware_export.targets import target_names
from gaits.infra.errors import HexaplanError
from gaits.infra.version import hexaplan_version
from gaits.infra.vocabulary import BUILT_IN_PATTERNS, FRAME_UNITS, LEG_NAMES

__all__ = ["main", "build_parser"]

DESCRIPTION = ("Plan hexapod gaits from YAML specs, check them against the servo limits and "
               "export them as firmware frame arrays.")


def _spec_command(sub: argparse._SubParsersAction[Parser], name: str,
                  help_text: str, handler: str, output: str | None,
                  progress: bool = True, whole_library: bool = True) -> Parser:
    """A subcommand taking a gait spec, an output folder and ``--progress``.

    ``output`` None makes ``-o`` required; a string makes it optional, with that help.
    ``whole_library`` False: a motion library needs ``--sequence`` (plot, simulate).
    """
    p = sub.add_parser(name, help=help_text)
    p.add_argument("spec", type=file_path, help="gait spec YAML, or a motion library YAML")
    if output is None:
        p.add_argument("-o", "--output", type=folder_path, required=True, help="output folder")
    else:
        p.add_argument("-o", "--output", type=folder_path, help=output)
    if progress:  # the commands that plan
        talk = p.add_mutually_exclusive_group()
        talk.add_argument("--progress", action="store_true",
                          help="report each stage and count on stderr (default: on a "
                               "terminal)")
        talk.add_argument("--quiet", action="store_true",
                          help="no progress on stderr, even on a terminal")
        p.add_argument("--no-cache", action="store_true",
                       help="plan a library without the cache of earlier runs' results "
                            "(in $XDG_CACHE_HOME/hexaplan, else ~/.cache/hexaplan)")
        p.add_argument("--nearest-reachable", action="store_true",
                       help="plan unreachable foot targets at the nearest reachable pose, "
                            "and list them and any clearance or torque finding, instead of "
                            "failing")
        p.add_argument("--sequence", metavar="NAME", type=name_text,
                       help="with a motion library: plan its sequence NAME as one walk "
                            + ("(without: every segment of the library)" if whole_library
                               else "(required for a library: it works on one sequence)"))
        p.add_argument("--jobs", type=whole(1, 256), metavar="N",
                       help="with a motion library: worker processes for its transitions "
                            "(default: one per core; the output is the same for any N)")
    p.set_defaults(handler=handler)
    return p


def _one_robot(parser: argparse.ArgumentParser, args: argparse.Namespace) -> None:
    """A robot given once, positional or as ``--robot``; required where the command needs it."""
    if not hasattr(args, "robot_flag"):
        return
    if args.robot is not None and args.robot_flag is not None:
        parser.error(f"the robot given twice ({args.robot} and --robot {args.robot_flag}); "
                     "expected one")
    args.robot = args.robot or args.robot_flag
    if args.robot is None and args.robot_required:
        parser.error(f"{args.command}: the robot YAML file is required (after "
                     f"{'the frames' if args.command == 'check' else 'the source'})")


def _tune_options(p: Parser) -> None:
    """The options ``tune`` and ``envelope`` share."""
    p.add_argument("--target", choices=target_names(), default="pic18",
                   help="the controller every candidate is rounded for (default pic18)")
    p.add_argument("--min-margin-mm", "--min-margin", dest="min_margin", metavar="MM",
                   type=number(0, 500, "mm"),
                   help="least static stability margin of a candidate (default: the smaller "
                        "of 20 mm and the spec's own; 20 mm for an envelope)")
    p.add_argument("--budget", type=whole(1, 5000), metavar="N",
                   help="most candidate plans (a tune's, default 200; each heading's of an "
                        "envelope, default 100)")
    p.add_argument("--seed", type=whole(0, 2**32 - 1), metavar="N",
                   help="the optimiser's seed (default: the spec's tune.seed, else 0)")
    p.add_argument("--jobs", type=whole(1, 256), metavar="N",
                   help="worker processes (default: one per core; the same result for any N)")
    p.add_argument("--no-cache", action="store_true",
                   help="plan every candidate again, without the planning cache")
    talk = p.add_mutually_exclusive_group()
    talk.add_argument("--progress", action="store_true",
                      help="report each stage and count on stderr (default: on a terminal)")
    talk.add_argument("--quiet", action="store_true", help="no progress on stderr")


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of every subcommand."""
    parser = Parser(prog="hexaplan", description=DESCRIPTION)
    parser.add_argument("--version", action="version", version=f"hexaplan {hexaplan_version()}")
    sub = parser.add_subparsers(dest="command", required=True)

    add_robot_commands(sub)

    p = sub.add_parser("ik", help="IK of one foot target with both methods")
    p.add_argument("robot", type=file_path, help="robot YAML file")
    p.add_argument("--leg", required=True, choices=LEG_NAMES, help="the leg")
    for axis in ("x", "y", "z"):
        p.add_argument(axis, type=number(-5000, 5000, "mm"), metavar=axis.upper(),
                       help=f"foot target {axis} [mm]")
    p.add_argument("--frame", choices=("leg", "body"), default="leg",
                   help="frame of the target (default: leg)")
    p.add_argument("--previous", nargs=3, type=number(-360, 360, "deg"), metavar="DEG",
                   help="previous coxa, femur, tibia angles [deg] (default 0 0 0)")
    p.set_defaults(handler="ik")

    p = sub.add_parser("validate", help="check a gait spec (or motion library) and summarise it")
    p.add_argument("spec", type=file_path, help="gait spec YAML, or a motion library YAML")
    p.add_argument("--jobs", type=whole(1, 256), metavar="N",
                   help="with a motion library: the workers its planning estimate is for "
                        "(default: one per core)")
    p.set_defaults(handler="validate")

    _spec_command(sub, "plan", "plan a gait: IK, timing, checks -> trajectory.csv",
                  "plan", None)

    p = sub.add_parser("check", help="check a frames file against the servo limits")
    p.add_argument("frames", type=file_path,
                   help="trajectory.csv, a CSV of deg, us or steps, or an export folder")
    robot_after(p, "robot YAML file", required=True)
    p.add_argument("--units", choices=FRAME_UNITS,
                   help="unit of a header-less CSV (default deg), or pick header columns")
    p.add_argument("--loop", nargs=2, type=whole(0, 10**7), metavar="FRAME",
                   help="frames the firmware loops (checks the seam too)")
    p.add_argument("--allow-quantisation", action="store_true",
                   help="allow 1 step per frame of speed and 2 steps per frame^2 of "
                        "acceleration beyond the limits, for integer-step data (as export)")
    p.set_defaults(handler="check")

    p = _spec_command(sub, "export", "plan a gait and export firmware frame arrays",
                      "export", None)
    p.add_argument("--target", action="append",
                   choices=target_names(),
                   help="output format (repeatable; default pic18)")
    p.add_argument("--rounding", choices=SEQUENCE_ROUNDING,
                   default="limits",
                   help="limits (default): floor or ceiling per frame so that every speed "
                        "and acceleration stays within the servo limits, nearest in foot "
                        "error; or round each frame on its own")
    p.add_argument("--allow-quantisation", action="store_true",
                   help="accept rounding noise of 1 step per frame and 2 steps per frame^2 "
                        "beyond the limits (listed in the manifest)")
    p.add_argument("--flash-reserve-bytes", type=whole(0, 65535), default=8192,
                   help="flash kept free for the player firmware (default 8192)")
    p.add_argument("--no-compress", action="store_true",
                   help="players keep their frames raw (default: compressed where that "
                        "takes less flash; docs/compressed-tables.md)")

    _spec_command(sub, "compare", "CasADi plan vs the paper's geometric IK", "compare",
                  None, progress=False)

    p = sub.add_parser("paper-study", help="the paper's rounding study (eqs. 9-11, Fig. 6)")
    p.add_argument("robot", type=file_path, help="robot YAML file")
    p.add_argument("-o", "--output", type=folder_path, help="write paper_study.json, workspace.png")
    p.add_argument("--leg", default="LF", choices=LEG_NAMES, help="the leg (default LF)")
    p.add_argument("--threshold-mm", type=number(1e-6, 100, "mm"), default=0.1,
                   help="a coordinate mismatches above this difference (default 0.1 mm)")
    p.set_defaults(handler="paper_study")

    p = _spec_command(sub, "plot", "plot a plan: angles, speeds, feet, stability, GIF",
                      "plot", None, whole_library=False)
    p.add_argument("--gif-frames", type=whole(0, 10000), default=60,
                   help="instants in walk.gif, evenly spaced (0: no GIF; default 60)")

    p = _spec_command(sub, "simulate", "physics check of the exported frames in MuJoCo",
                      "simulate", "write simulation.json (and the GIF)", whole_library=False)
    p.add_argument("--rounding", choices=SEQUENCE_ROUNDING,
                   default="limits",
                   help="rounding of the exported frames (default limits; the others are "
                        "checked with the quantisation allowance)")
    p.add_argument("--render", action="store_true",
                   help="also render simulation.gif (needs offscreen OpenGL)")

    p = sub.add_parser("tune", help="find a gait spec's fastest variant -> tuned.yaml, "
                                    "tune.json, tune.png")
    p.add_argument("spec", type=file_path, help="gait spec YAML")
    p.add_argument("-o", "--output", type=folder_path, required=True, help="output folder")
    p.add_argument("--vary", action="append", metavar="KEY[=LOW:HIGH]",
                   help="vary KEY (repeatable; replaces the spec's tune.vary): stride_mm, "
                        "stride_deg, step_height_mm, body_height_mm, stance_radius_mm, "
                        "duty_factor; default bounds without =LOW:HIGH")
    _tune_options(p)
    p.set_defaults(handler="tuning")

    p = sub.add_parser("envelope", help="a robot's highest sustained speed at each heading "
                                        "and turning on the spot")
    p.add_argument("robot", type=file_path, help="robot YAML file")
    p.add_argument("--pattern", required=True, choices=BUILT_IN_PATTERNS)
    p.add_argument("-o", "--output", type=folder_path, help="write envelope.json, envelope.png")
    p.add_argument("--heading-step-deg", type=number(5, 180, "deg"), default=15.0,
                   help="headings every this many degrees from forward (a divisor of 360; "
                        "default 15)")
    _tune_options(p)
    p.set_defaults(handler="tuning")

    p = _spec_command(sub, "view", "a 3-D viewer of a plan or library: one offline view.html",
                      "view", None)
    p.add_argument("--watch", action="store_true",
                   help="keep running: plan again and rewrite view.html on every saved change")

    add_live_commands(sub)

    p = sub.add_parser("bench", help="IK and planning speed against in-run baselines")
    p.add_argument("what", nargs="?", choices=("all", "ik", "plan", "rounding", "library",
                                                 "scale", "startup", "watch", "play", "tune",
                                                 "compression", "drive"),
                   default="all")
    p.add_argument("--smoke", action="store_true",
                   help="every path on the smallest inputs, nothing repeated: shows that it "
                        "completes (its figures mean nothing)")
    p.set_defaults(handler="bench")

    p = sub.add_parser("schema", help="print the JSON Schema of the gait spec (or robot file, "
                                      "or motion library)")
    p.add_argument("kind", nargs="?", choices=("gait", "robot", "library"), default="gait")
    p.set_defaults(handler="schema")
    return parser


def run_command(name: str, args: argparse.Namespace) -> int:
    """Import command ``name``'s module (only now: ``--help`` stays cheap) and run it."""
    module = importlib.import_module(f"firmware_export.cli.commands.{name}")
    code: int = module.run(args)
    return code


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``hexaplan``; returns the exit code."""
    parser = build_parser()
    args = parser.parse_args(argv)
    _one_robot(parser, args)
    watch_interrupts()
    try:
        code = run_command(args.handler, args)
        signal.signal(signal.SIGINT, signal.SIG_IGN)   # done: a Ctrl-C now ends nothing
        return code
    except KeyboardInterrupt:  # Ctrl-C: output folders are whole or absent, workers ended
        return interrupted()
    except Exception as err:
        if interrupts_seen():
            return interrupted()
        if isinstance(err, HexaplanError):
            print(f"hexaplan: error: {as_flags(str(err))}", file=sys.stderr)
            return 2
        if isinstance(err, BrokenPipeError):  # pragma: no cover - e.g. piped into head
            return 0
        raise


def run_program() -> NoReturn:
    """:func:`main` as the program: its exit code, and 130 after a Ctrl-C, always.

    An interrupted run ends here at once (``os._exit``) once its line is said and its
    streams flushed: the interpreter's own shutdown, after a KeyboardInterrupt raised in the
    middle of an import, was seen to end the process by SIGINT instead (1 run in about 6,
    measured with ``validate --jobs 2`` interrupted at 1 s). Nothing is left to do then:
    output folders are whole or absent and the workers are killed.
    """
    try:
        code = main()
    except KeyboardInterrupt:
        code = 130
    sys.stdout.flush()
    sys.stderr.flush()
    if code == 130:
        os._exit(130)
    sys.exit(code)


if __name__ == "__main__":  # pragma: no cover
    run_program()
