"""The physics check's part of ``hexaplan simulate``: decode, play, report, write.

Shared by a gait spec's walk and a library's sequence: the exported steps are decoded
from ``frames.bin`` alone, played in MuJoCo, the figures printed and, with ``-o``,
``simulation.json`` (and ``simulation.gif`` with ``--render``) written.
"""

from __future__ import annotations

import argparse
from collections.abc import Callable
from typing import Any

import numpy as np

from firmware_export.cli.report import simulation_lines
from gaits.infra.output_folder import json_file
from gaits.infra.progress import counter

__all__ = ["run_simulation"]


def run_simulation(args: argparse.Namespace, playable: Any, manifest: dict[str, Any],
                   frames_bin: bytes, title: str,
                   report: Callable[[str], None] | None = None) -> tuple[int, list[str]]:
    """Simulate an export's frames for ``playable`` (a plan or a sequence).

    ``report`` counts the frames played (:mod:`gaits.infra.progress`). Returns the exit
    code (1 when a check fails) and the lines to print.
    """
    from firmware_export.readback import decode, robot_order
    from gaits.infra.output_folder import write_files
    from planner.simulation.simulate import render_gif, simulate

    decoded = decode(manifest, frames_bin)
    order = robot_order(decoded, playable.robot)
    commands = np.radians(decoded.angles_deg[:, order])   # robot-file joint order
    tick = counter(report, "simulate: frames in MuJoCo", int(commands.shape[0]))
    result = simulate(playable, commands, on_frame=lambda _m, _d, _k: tick())
    d = result.as_dict()
    out = simulation_lines(title, args.rounding, commands.shape[0], d)
    if args.output is not None:
        files = {"simulation.json": json_file(d)}
        if args.render:
            gif, message = render_gif(playable, commands)
            out.append(f"  {message}")
            if gif is not None:
                files["simulation.gif"] = gif
        written = write_files(args.output, files)
        out.append("  wrote " + ", ".join(str(w) for w in written))
    return (0 if result.ok else 1), out
