"""``hexaplan paper-study``: the paper's rounding study (eqs. 9-11, Fig. 6)."""

from __future__ import annotations

import argparse

__all__ = ["run"]


def run(args: argparse.Namespace) -> int:
    """Run ``hexaplan paper-study``; returns the exit code."""
    from firmware_export.studies.paper_study import study_files, study_report
    from gaits.infra.output_folder import write_files
    from planner.model.robot import load_robot

    robot = load_robot(args.robot)
    print(study_report(robot, args.leg, args.threshold_mm))
    if args.output is not None:
        written = write_files(args.output, study_files(robot, args.leg, args.threshold_mm))
        print("wrote " + ", ".join(str(p) for p in written))
    return 0
