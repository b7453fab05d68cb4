"""``hexaplan compare``: the CasADi plan against the paper's geometric IK."""

from __future__ import annotations

import argparse

from firmware_export.cli import report
from firmware_export.cli.common import print_lines

__all__ = ["run"]


def run(args: argparse.Namespace) -> int:
    """Run ``hexaplan compare``; returns the exit code."""
    from firmware_export.studies.compare import compare_study
    from gaits.infra.output_folder import write_files
    from planner.walk import load_walk

    walk = load_walk(args.spec)
    study = compare_study(walk)
    cmp, exported, data = study.comparison, study.exported, study.data
    write_files(args.output, study.files)
    print(f"{walk.spec.name}: CasADi plan vs geometric IK on the same foot targets")
    print(f"  {'joint':12s} {'max |diff| rad':>14s}  where")
    for d in cmp.differences:
        print(f"  {d.leg + '_' + d.joint:12s} {d.max_diff_rad:14.3e}  {d.segment} sample "
              f"{d.sample}")
    for title, table in (("geometric IK failed", cmp.geometric_failed),
                         ("geometric IK chose another branch", cmp.other_branch),
                         ("plan changes branch", cmp.branch_changes)):
        listed = {leg: frames for leg, frames in table.items() if frames}
        if not listed:
            print(f"  {title}: none")
        for leg, frames in listed.items():
            shown = ", ".join(f"{seg} {k}" for seg, k in frames[:12])
            more = f" (+{len(frames) - 12} more)" if len(frames) > 12 else ""
            print(f"  {title}: {leg} at {shown}{more}")
    print(f"  {'foot error after quantisation [mm]':36s} " + "  ".join(
        f"{leg.name:>11s}" for leg in walk.robot.legs))
    for mode, errs in cmp.quantisation.items():
        print(f"  {mode:8s} worst / mean{'':16s} " + "  ".join(
            f"{e.foot_worst_mm:5.3f}/{e.foot_mean_mm:5.3f}" for e in errs))
    print(f"  rounding of the exported frames (planned at "
          f"{exported.plan.accel_share * 100:.1f} % of the acceleration limits):")
    print_lines(report.rounding_lines({"rounding": exported.manifest["rounding"],
                                      "rounding_comparison": data["frame_rounding"]["modes"]},
                                     header=False))
    print(f"  wrote {args.output / 'compare.json'}, {args.output / 'compare.png'}")
    return 0
