"""``hexaplan view``: a gait spec or motion library as one self-contained ``view.html``.

``--watch`` keeps running: every saved change to the file is planned again and the page
rewritten (atomically: a browser reloading it never sees half a page); an error in the
edited file is printed and watching goes on. The page it writes is live: open in a
browser, it reloads itself on a rewrite (it polls ``view.stamp.js`` beside it) and keeps
its clip, frame, camera and playing state.
"""

from __future__ import annotations

import argparse
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from firmware_export.cli import library_commands
from firmware_export.cli.common import is_library, library_report, plan_spec, wants_progress
from firmware_export.cli.flags import as_flags
from gaits.infra.errors import HexaplanError
from gaits.infra.input_files import file_stamp

#: How often ``--watch`` looks at the spec [s].
WATCH_POLL_S = 0.01

__all__ = ["run", "view", "page_for", "write_page"]


def page_for(args: argparse.Namespace, report: Callable[[str], None]) -> tuple[str, dict[str, Any]]:
    """(title, page data) of the page for ``args.spec`` (a gait spec or a library)."""
    from planner.visual.view_data import clip_data, view_data

    clips: list[dict[str, Any]] = []
    if is_library(args):
        from planner.library.sequence import sequence_plan

        plan = library_commands.library_plan(args.spec, report, args.jobs,
                                             cache=library_commands.cache_of(args))
        robot = plan.robot
        for name in plan.paths.library.sequences:
            seq = sequence_plan(plan, name)
            clips.append(clip_data(f"sequence {name}", robot, np.asarray(seq.angles_rad),
                                   np.asarray(seq.contact), np.asarray(seq.body_pose),
                                   list(seq.parts)))
        for name, seg in plan.segments.items():
            clips.append(clip_data(name, robot, np.asarray(seg.angles_rad),
                                   np.asarray(seg.contact), np.asarray(seg.body_pose),
                                   [(name, 0, seg.frames)]))
        title = plan.paths.library.name
    else:

        walk_plan = plan_spec(args.spec, wants_progress(args), args.nearest_reachable)
        robot = walk_plan.walk.robot
        f = walk_plan.frames
        index = np.asarray(f.segment)
        parts = [(name, int(np.argmax(index == i)), int(np.sum(index == i)))
                 for i, name in enumerate(("start", "cycle", "stop")) if np.any(index == i)]
        geom = walk_plan.walk.feet.geometry
        pose = walk_plan.walk.feet.body_pose(f.phase)
        clips.append(clip_data(walk_plan.walk.spec.name, robot, np.asarray(f.angles_rad),
                               np.asarray(walk_plan.contacts()), pose, parts,
                               np.asarray(geom.pose_rotation), np.asarray(geom.pose_offset_mm)))
        title = walk_plan.walk.spec.name
    return title, view_data(title, robot, clips)


def write_page(args: argparse.Namespace, report: Callable[[str], None]) -> str:
    """Plan, write ``view.html`` and return the line that says so."""
    from gaits.infra.output_folder import write_files
    from planner.visual.view_page import STAMP_FILE, live_stamp, stamp_script, view_html

    title, data = page_for(args, report)
    html = view_html(data, live=args.watch)
    files = {"view.html": html.encode()}
    if args.watch:
        files[STAMP_FILE] = stamp_script(live_stamp(data)).encode()
    written = write_files(args.output, files)
    size = len(html.encode())
    return (f"{title}: wrote {written[0]} ({size / 1e6:.2f} MB, self-contained: open it in a "
            "browser, offline)")


Stamp = tuple[int, int, int, int, int] | None


def _settled(path: Path, stamp: Stamp) -> Stamp:
    """The file's stamp once it holds still for one poll.

    A save caught half-written (truncated, not yet filled) is planned once it is whole.
    """
    while True:
        time.sleep(WATCH_POLL_S)
        again = file_stamp(path)
        if again == stamp:
            return stamp
        stamp = again


def view(args: argparse.Namespace, report: Callable[[str], None], say: Callable[[str], None],
         warn: Callable[[str], None]) -> int:
    """``hexaplan view``; returns the exit code.

    ``say`` gets each line for stdout, ``warn`` each error of a watched edit (watching
    goes on).
    """
    seen = file_stamp(args.spec)  # before planning: a save while it plans is seen next
    say(write_page(args, report))
    if not args.watch:
        return 0
    say(f"watching {args.spec} (Ctrl-C to stop)")
    try:
        while True:
            time.sleep(WATCH_POLL_S)
            now = file_stamp(args.spec)  # one stat: the file is read only to plan it
            if now == seen:
                continue
            seen = _settled(args.spec, now)
            try:
                say(write_page(args, report))
            except HexaplanError as err:  # keep watching: the next save may fix it
                warn(f"hexaplan: error: {as_flags(str(err))}")
    except KeyboardInterrupt:
        return 0


def run(args: argparse.Namespace) -> int:
    """Run ``hexaplan view``; returns the exit code."""
    return view(args, library_report(args), lambda line: print(line, flush=True),
                lambda line: print(line, file=sys.stderr, flush=True))
