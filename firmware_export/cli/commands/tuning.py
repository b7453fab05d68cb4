"""``hexaplan tune`` and ``hexaplan envelope``: the fastest gait, and the speed envelope.

``tune`` writes a gait spec's fastest variant (tuned.yaml, tune.json, tune.png);
``envelope`` a robot's highest sustained speed at each heading and turning.
"""

from __future__ import annotations

import argparse

from firmware_export.cli import library_commands
from firmware_export.cli.common import progress_report, wants_progress
from gaits.infra.errors import HexaplanError
from gaits.tune_section import TUNE_KEYS

__all__ = ["run", "parse_vary"]


def parse_vary(items: list[str] | None) -> dict[str, tuple[float, float] | None] | None:
    """``--vary KEY`` (default bounds) or ``--vary KEY=LOW:HIGH``, repeatable."""
    if not items:
        return None
    out: dict[str, tuple[float, float] | None] = {}
    for item in items:
        key, _, bounds = item.partition("=")
        if key not in TUNE_KEYS:
            raise HexaplanError(f"--vary: got {item!r}; expected KEY or KEY=LOW:HIGH with "
                                f"KEY one of {', '.join(TUNE_KEYS)}")
        if key in out:
            raise HexaplanError(f"--vary: got {key!r} twice; expected each key once")
        if not bounds:
            out[key] = None
            continue
        lo, sep, hi = bounds.partition(":")
        try:
            pair = (float(lo), float(hi)) if sep else None
        except ValueError:
            pair = None
        if pair is None or not all(abs(v) < 1e6 for v in pair):
            raise HexaplanError(f"--vary: got {item!r}; expected {key}=LOW:HIGH with two "
                                "finite numbers")
        out[key] = pair
    return out


def run(args: argparse.Namespace) -> int:
    """Run ``hexaplan tune`` or ``hexaplan envelope``; returns the exit code."""
    return run_tune(args) if args.command == "tune" else run_envelope(args)


def run_tune(args: argparse.Namespace) -> int:
    """Run ``hexaplan tune``; returns the exit code."""
    from firmware_export.tuning.tune_output import tune_files
    from firmware_export.tuning.tuner import TuneSettings, tune
    from gaits.infra.output_folder import check_writable, write_files

    if library_commands.is_library_file(args.spec):
        raise HexaplanError(f"{args.spec}: a motion library; expected a gait spec (tune a "
                            "move as a gait spec of its own; a library cites an envelope)")
    settings = TuneSettings(target=args.target, vary=parse_vary(args.vary),
                            min_margin_mm=args.min_margin, budget=args.budget, seed=args.seed,
                            jobs=args.jobs, cache=not args.no_cache)
    check_writable(args.output)
    result = tune(args.spec, settings, progress_report(wants_progress(args)))
    written = write_files(args.output, tune_files(result, args.output))
    values = ", ".join(f"{k} {v:g}" for k, v in result.best_values().items())
    print(f"{result.spec.name}: tuned {result.best.speed:.1f} {result.unit} (the spec's own "
          f"{result.start.speed:.1f} {result.unit}, x{result.speedup:.2f}) with {values}; "
          f"cycle {result.best.cycle_time_s:g} s")
    beyond = "; ".join(f"{k} " + ", ".join(f"{side} {what}" for side, what in sides.items())
                       for k, sides in result.neighbours.items()) or (
        "not probed (the budget ran out while the search still moved; a larger budget "
        "goes on)")
    print(f"  binds: {result.binding}; a step beyond: {beyond}")
    passed = sum(e.feasible for e in result.evaluations)
    print(f"  {len(result.evaluations)} candidate plans, the start among them, of a budget "
          f"of {result.budget} ({passed} passed), rounded for {result.target}, stability "
          f"margin at least {result.min_margin_mm:g} mm")
    print("  wrote " + ", ".join(str(p) for p in written))
    return 0


def run_envelope(args: argparse.Namespace) -> int:
    """Run ``hexaplan envelope``; returns the exit code."""
    from firmware_export.tuning.envelope_output import envelope_files
    from firmware_export.tuning.envelope_search import EnvelopeSettings, envelope
    from firmware_export.tuning.tuner import DEFAULT_MIN_MARGIN_MM, TuneSettings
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
