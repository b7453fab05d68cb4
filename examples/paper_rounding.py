"""The paper's rounding study on the bundled robot: eqs. (9)-(11), the four test points
classified as in Fig. 6, a fine sweep, and the workspace map of foot error.

Run: ``python examples/paper_rounding.py [OUT_DIR]`` (default ``out/paper-study``); the same
as ``hexaplan paper-study examples/robots/paper-hexapod.yaml -o OUT_DIR``.
"""

import sys
from pathlib import Path

from firmware_export.studies.paper_study import study_files, study_report
from gaits.infra.output_folder import write_files
from planner.model.robot import load_robot

ROBOT = Path(__file__).resolve().parent / "robots" / "paper-hexapod.yaml"


def main() -> None:
    out = Path(sys.argv[1]) if len(sys.argv) > 1 else Path("out/paper-study")
    robot = load_robot(ROBOT)
    print(study_report(robot))
    for path in write_files(out, study_files(robot)):
        print(f"wrote {path}")


if __name__ == "__main__":
    main()
