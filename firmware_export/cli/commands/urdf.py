"""``hexaplan import-urdf`` and ``hexaplan export-urdf``: robot files from and to URDF.

``import-urdf ROBOT.urdf -o robot.yaml --servo PRESET [--legs MAP] [--standing-mm R,H]``
writes a new robot file (never replacing a file) and says what the URDF lacked;
``export-urdf ROBOT.yaml -o robot.urdf`` writes the robot's URDF (docs/urdf-and-ros2.md).
"""

from __future__ import annotations

import argparse

__all__ = ["run"]


def run(args: argparse.Namespace) -> int:
    """Run ``import-urdf`` or ``export-urdf``; returns the exit code."""
    from gaits.infra.output_folder import new_file

    if args.command == "export-urdf":
        from planner.model.robot import load_robot
        from planner.urdf.urdf_writer import urdf_text

        robot = load_robot(args.robot)
        written = new_file(args.output, urdf_text(robot).encode())
        print(f"wrote {written}: {robot.name}, 6 legs, 18 revolute joints (hexaplan's "
              "angles, <leg>_<joint>)")
        return 0
    from planner.urdf.urdf_import import import_urdf

    imported = import_urdf(args.urdf, args.servo, args.legs, args.standing_mm, args.forward)
    written = new_file(args.output, imported.text.encode())
    worst = max(f.worst_mm for f in imported.legs.values())
    print(f"wrote {written}: {imported.robot.name}, legs "
          + ", ".join(f"{leg}={f.chain.foot}" for leg, f in imported.legs.items())
          + f" (FK of each fitted leg within {worst:.2g} mm of the URDF's)")
    for note in imported.notes:
        print(f"  note: {note}")
    print(f"next: hexaplan validate {written}")
    return 0
