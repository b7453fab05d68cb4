"""The ``hexaplan`` commands: each takes parsed arguments, calls the library, prints.

Library logic lives in the stages; a command only reads arguments, calls public
functions, writes the files they return and prints (:mod:`firmware_export.cli.report`).
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from firmware_export.cli import library_commands, report
from gaits.infra.errors import HexaplanError

if TYPE_CHECKING:
    from planner.plan import Plan


def _print_lines(lines: list[str]) -> None:
    for line in lines:
        print(line)


def _said(said: tuple[int, list[str]]) -> int:
    """Print a command's lines and return its exit code."""
    code, lines = said
    _print_lines(lines)
    return code


def _library_report(args: argparse.Namespace) -> Callable[[str], None]:
    """Progress of a library command: on stderr when asked, or on a terminal."""
    return _progress(args.progress or sys.stderr.isatty())


def cmd_ik(args: argparse.Namespace) -> int:
    from firmware_export.rounding.quantise import round_steps
    from gaits.infra.fields import LEG_NAMES
    from planner.ik import casadi_ik, geometric_ik
    from planner.model.kinematics import body_to_leg
    from planner.model.robot import load_robot
    from planner.model.servo import angles_to_pulses, pulses_to_steps

    robot = load_robot(args.robot)
    if args.leg not in LEG_NAMES:
        raise HexaplanError(f"--leg: got {args.leg!r}; expected one of {', '.join(LEG_NAMES)}")
    leg = robot.leg(args.leg)
    target = np.array([args.x, args.y, args.z], dtype=float)
    if args.frame == "body":
        target = body_to_leg(target, leg)
    previous = None if args.previous is None else np.radians(np.array(args.previous))
    print(f"robot {robot.name}, leg {leg.name}, target (leg frame) "
          f"{target[0]:.3f} {target[1]:.3f} {target[2]:.3f} mm")
    cands = geometric_ik.candidates(target[None, :], leg)
    print("geometric IK (paper eqs. 1-8), all branches:")
    for k, (side, knee) in enumerate(geometric_ik.BRANCHES):
        if not cands.reachable[0, k]:
            print(f"  {side:5s} {knee:9s}  unreachable")
            continue
        q = np.degrees(cands.angles_rad[0, k])
        flag = "inside limits" if cands.within_limits[0, k] else "outside limits"
        print(f"  {side:5s} {knee:9s}  coxa {q[0]:9.4f}  femur {q[1]:9.4f}  "
              f"tibia {q[2]:9.4f} deg  {flag}")
    geo = geometric_ik.solve(target[None, :], leg, previous)
    cas = casadi_ik.solve_sequence(target[None, :], leg, previous)
    for name, q, res in (("geometric", geo.angles_rad[0], geo.residual_mm[0]),
                         ("casadi", cas.angles_rad[0], cas.residual_mm[0])):
        d = np.degrees(q)
        print(f"{name:9s} chosen: coxa {d[0]:9.4f}  femur {d[1]:9.4f}  tibia {d[2]:9.4f} deg"
              f"  FK residual {res:.3e} mm")
    diff = float(np.max(np.abs(geo.angles_rad[0] - cas.angles_rad[0])))
    print(f"largest difference between the methods: {diff:.3e} rad")
    pulses = angles_to_pulses(cas.angles_rad, leg.joints)[0]
    steps = pulses_to_steps(pulses[None, :], leg.joints)[0]
    for joint, p, s in zip(leg.joints, pulses, steps, strict=True):
        print(f"  {joint.label:9s} channel {joint.channel:2d}  pulse {p:8.3f} us  "
              f"step {s:8.3f} (nearest {int(round_steps(s, 'nearest'))}, truncated "
              f"{int(round_steps(s, 'truncate'))})")
    return 0


def cmd_validate(args: argparse.Namespace) -> int:
    from planner.walk import load_walk

    if library_commands.is_library_file(args.spec):
        return _said(library_commands.cmd_validate(args))
    walk = load_walk(args.spec)
    feet = walk.feet
    spec = walk.spec
    print(f"{args.spec}: valid gait '{spec.name}' for robot {walk.robot.name}")
    print(f"  pattern {spec.pattern.name}, duty factor {spec.pattern.duty_factor:.4f}; phases "
          + ", ".join(f"{leg} {spec.pattern.phases[leg]:.4f}" for leg in walk.robot.leg_names))
    for path in feet.segments:
        down = path.contact.sum(axis=1)
        print(f"  {path.segment:5s}: {len(path.phase)} samples, phase "
              f"[{path.phase[0]:.3f}, {path.phase[-1]:.3f}], feet on the ground "
              f"{int(down.min())}-{int(down.max())}, min margin {path.margin_mm.min():.2f} mm")
    print(f"  minimum stability margin {feet.min_margin_mm:.2f} mm in the "
          f"{feet.min_margin_segment} at phase {feet.min_margin_phase:.4f} "
          f"(on the ground: {', '.join(feet.min_margin_legs)})")
    for w in feet.warnings:
        print(f"  warning: {w}")
    return 0


def cmd_schema(args: argparse.Namespace) -> int:
    import json

    from firmware_export.targets import robot_json_schema
    from gaits.spec import gait_json_schema

    if args.kind == "robot":
        schema = robot_json_schema()
    elif args.kind == "library":
        from gaits.library.library_file import library_json_schema

        schema = library_json_schema()
    else:
        schema = gait_json_schema()
    print(json.dumps(schema, indent=2, sort_keys=True))
    return 0


def is_library_command(args: argparse.Namespace) -> bool:
    """Whether the command's input is a motion library; refuses flags that do not fit it."""
    return _library(args)


def _library(args: argparse.Namespace) -> bool:
    """Whether the command's input is a motion library (``--sequence`` needs one)."""
    if library_commands.is_library_file(args.spec):
        if getattr(args, "nearest_reachable", False):
            raise HexaplanError(f"--nearest-reachable: {args.spec} is a motion library, whose "
                                "moves and transitions must reach every target; expected it "
                                "without --nearest-reachable (or plan a move's gait spec)")
        return True
    for flag, value in (("--sequence", getattr(args, "sequence", None)),
                        ("--jobs", getattr(args, "jobs", None))):
        if value is not None:
            raise HexaplanError(f"{flag}: got {value!r} for {args.spec}, a gait spec; "
                                "expected a motion library (a file with moves)")
    return False


def _progress(enabled: bool) -> Callable[[str], None]:
    def report(message: str) -> None:
        if enabled:
            print(f"hexaplan: {message}", file=sys.stderr, flush=True)
    return report


def plan_spec(spec: Path, progress: bool, nearest: bool = False) -> Plan:
    """Plan a gait spec (progress on stderr when asked, for long plans or on a tty)."""
    from planner.plan import plan_walk
    from planner.walk import load_walk

    walk = load_walk(spec)
    samples = walk.spec.samples_per_cycle * (1 + (walk.feet.start is not None)
                                             + (walk.feet.stop is not None))
    long_plan = samples * 6 > 20000 or walk.spec.cycles > 50
    return plan_walk(walk, _progress(progress or long_plan or sys.stderr.isatty()), nearest)


def _plan_files(plan: Plan) -> dict[str, bytes]:
    import json

    from planner.frames_io import trajectory_csv

    csv_text = trajectory_csv(plan.frames.times_s, plan.frames.angles_rad, plan.walk.robot)
    summary = json.dumps(plan.summary(), indent=2, sort_keys=True) + "\n"
    return {"trajectory.csv": csv_text.encode(), "summary.json": summary.encode()}


def cmd_plan(args: argparse.Namespace) -> int:
    if _library(args):
        return _said(library_commands.cmd_plan(args, _library_report(args)))
    from gaits.infra.output_folder import write_files

    plan = plan_spec(args.spec, args.progress, args.nearest_reachable)
    written = write_files(args.output, _plan_files(plan))
    _print_lines(report.plan_lines(plan))
    print("  wrote " + ", ".join(str(p) for p in written))
    return 0


def cmd_export(args: argparse.Namespace) -> int:
    if _library(args):
        return _said(library_commands.cmd_export(args, _library_report(args)))
    from firmware_export.export import export_walk
    from gaits.infra.output_folder import write_files

    plan = plan_spec(args.spec, args.progress, args.nearest_reachable)
    targets = tuple(dict.fromkeys(args.target or ["pic18"]))
    export = export_walk(plan, targets, args.rounding, args.flash_reserve_bytes,
                         spec_label=str(args.spec), allow_quantisation=args.allow_quantisation,
                         progress=_progress(args.progress))
    written = write_files(args.output, export.files)
    m = export.manifest
    print(f"{plan.walk.spec.name}: {m['frames']} frames x {m['channels']} servos, loop frames "
          f"{m['loop_start_frame']}-{m['loop_end_frame']}, rounding {m['rounding']}, "
          f"checksum {m['checksum']['value']}")
    _print_lines(report.rounding_lines(m))
    for target, mem in m["memory"].items():
        if mem["budget_bytes"] is None:
            print(f"  {target}: {mem['table_bytes']} bytes, {mem['storage']} (no on-device "
                  f"table)")
            continue
        share = mem["table_bytes"] / mem["capacity_bytes"] * 100
        print(f"  {target}: table {mem['table_bytes']} of {mem['capacity_bytes']} bytes of "
              f"{mem['part']} {mem['storage']} ({share:.1f} %; budget {mem['budget_bytes']} "
              f"bytes with {mem['reserve_bytes']} kept for the firmware, room for "
              f"{mem['frames_that_fit']} frames)")
    _print_lines(report.target_lines(m))
    _print_lines(report.deviation_lines(m["plan_deviations"], "manifest.json plan_deviations:"))
    for e in m["rounding_comparison"][m["rounding"]]:
        print(f"  {e['leg']}: joint error worst {e['joint_worst_deg']:.4f} deg (mean "
              f"{e['joint_mean_deg']:.4f}), foot error worst {e['foot_worst_mm']:.3f} mm "
              f"(mean {e['foot_mean_mm']:.3f}), peak speed "
              f"{e['peak_speed_fraction'] * 100:.1f} %, acceleration "
              f"{e['peak_accel_fraction'] * 100:.1f} % of the limits")
    print(f"  wrote {len(written)} files to {args.output}: "
          + ", ".join(p.name for p in written))
    return 0


def cmd_compare(args: argparse.Namespace) -> int:
    import json

    from firmware_export.export import export_walk, rounding_comparison
    from firmware_export.studies.compare import compare_walk
    from gaits.infra.output_folder import write_files
    from planner.plan import plan_walk
    from planner.visual.plots import compare_png
    from planner.walk import load_walk

    walk = load_walk(args.spec)
    plan = plan_walk(walk)
    cmp = compare_walk(walk, plan.joints)  # the plan's IK, solved once
    data = cmp.as_dict()
    exported = export_walk(plan)
    data["frame_rounding"] = {
        "acceleration_share": round(exported.plan.accel_share, 6),
        "modes": rounding_comparison(exported.plan, exported.quantised)}
    files = {"compare.json": (json.dumps(data, indent=2, sort_keys=True) + "\n").encode(),
             "compare.png": compare_png(cmp, walk.robot, walk.spec.name)}
    write_files(args.output, files)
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
    _print_lines(report.rounding_lines({"rounding": exported.manifest["rounding"],
                                      "rounding_comparison": data["frame_rounding"]["modes"]},
                                     header=False))
    print(f"  wrote {args.output / 'compare.json'}, {args.output / 'compare.png'}")
    return 0


def cmd_paper_study(args: argparse.Namespace) -> int:
    from firmware_export.studies.paper_study import study_files, study_report
    from gaits.infra.output_folder import write_files
    from planner.model.robot import load_robot

    robot = load_robot(args.robot)
    print(study_report(robot, args.leg, args.threshold_mm))
    if args.output is not None:
        written = write_files(args.output, study_files(robot, args.leg, args.threshold_mm))
        print("wrote " + ", ".join(str(p) for p in written))
    return 0


def cmd_plot(args: argparse.Namespace) -> int:
    if _library(args):
        return _said(library_commands.cmd_plot(args, _library_report(args)))
    from gaits.infra.output_folder import write_files
    from planner.visual import plots

    plan = plan_spec(args.spec, args.progress, args.nearest_reachable)
    files = {
        "joint_angles.png": plots.joint_angles_png(plan),
        "joint_speed.png": plots.joint_speed_png(plan),
        "foot_paths.png": plots.foot_paths_png(plan),
        "stability.png": plots.stability_png(plan),
        "torque.png": plots.torque_png(plan),
    }
    if args.gif_frames > plan.frames.times_s.shape[0]:
        raise HexaplanError(f"--gif-frames: got {args.gif_frames}; expected at most the plan's "
                            f"{plan.frames.times_s.shape[0]} frames")
    if args.gif_frames > 0:
        files["walk.gif"] = plots.walk_gif(plan, args.gif_frames)
    written = write_files(args.output, files)
    print(f"{plan.walk.spec.name}: wrote " + ", ".join(str(p) for p in written))
    return 0


def cmd_simulate(args: argparse.Namespace) -> int:
    if _library(args):
        return _said(library_commands.cmd_simulate(args, _library_report(args)))
    from firmware_export.cli.simulate_command import run_simulation
    from firmware_export.export import export_walk

    plan = plan_spec(args.spec, args.progress, args.nearest_reachable)
    export = export_walk(plan, ("pic18",), args.rounding,
                         allow_quantisation=args.rounding != "limits",
                         progress=_progress(args.progress))
    return _said(run_simulation(args, export.plan, export.manifest,
                                export.files["frames.bin"], export.plan.walk.spec.name))


def cmd_check(args: argparse.Namespace) -> int:
    from firmware_export.cli.check_command import check

    return _said(check(args))


def cmd_view(args: argparse.Namespace) -> int:
    from firmware_export.cli.view_command import view

    return view(args, _library_report(args), lambda line: print(line, flush=True),
                lambda line: print(line, file=sys.stderr, flush=True))


def cmd_bench(args: argparse.Namespace) -> int:
    from firmware_export.bench.bench import run

    print(run(args.what))
    return 0
