"""``hexaplan envelope``: a robot's highest sustained speed at each heading and turning."""

from __future__ import annotations

import argparse

from firmware_export.cli.common import progress_report, wants_progress

__all__ = ["run"]


def run(args: argparse.Namespace) -> int:
    """Run ``hexaplan envelope``; returns the exit code."""
    from firmware_export.tuning.envelope import EnvelopeSettings, envelope
    from firmware_export.tuning.envelope_files import envelope_files
    from firmware_export.tuning.tune import DEFAULT_MIN_MARGIN_MM, TuneSettings
    from gaits.infra.output_folder import check_writable, write_files

    margin = DEFAULT_MIN_MARGIN_MM if args.min_margin is None else args.min_margin
    settings = EnvelopeSettings(args.pattern, args.heading_step_deg, TuneSettings(
        target=args.target, min_margin_mm=margin, budget=args.budget, seed=args.seed,
        jobs=args.jobs, cache=not args.no_cache))
    if args.output is not None:
        check_writable(args.output)
    env = envelope(args.robot, settings, progress_report(wants_progress(args)))
    print(f"{env.robot} {env.pattern}: highest sustained speed by heading (0 = forward, "
          "90 = left)")
    for e in env.headings:
        if e.speed is None:
            print(f"  {e.heading_deg:5g} deg: none ({e.binding})")
        else:
            print(f"  {e.heading_deg:5g} deg: {e.speed:7.1f} mm/s, stride {e.stride:g} mm, "
                  f"cycle {e.cycle_time_s:g} s, bound by {e.binding}")
    t = env.turn
    if t is not None and t.speed is not None:
        print(f"  turn on the spot: {t.speed:.1f} deg/s, {t.stride:g} deg a cycle, cycle "
              f"{t.cycle_time_s:g} s, bound by {t.binding}")
    elif t is not None:
        print(f"  turn on the spot: none ({t.binding})")
    if args.output is not None:
        written = write_files(args.output, envelope_files(env))
        print("  wrote " + ", ".join(str(p) for p in written))
    return 0
