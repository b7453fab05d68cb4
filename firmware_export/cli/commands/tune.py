"""``hexaplan tune``: a gait spec's fastest variant -> tuned.yaml, tune.json, tune.png."""

from __future__ import annotations

import argparse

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
    """Run ``hexaplan tune``; returns the exit code."""
    from firmware_export.tuning.tune import TuneSettings, tune
    from firmware_export.tuning.tune_files import tune_files
    from gaits.infra.output_folder import check_writable, write_files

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
    print(f"  binds: {result.best.constraint}; a step beyond: " + "; ".join(
        f"{k} " + ", ".join(f"{side} {what}" for side, what in sides.items())
        for k, sides in result.neighbours.items()))
    passed = sum(e.feasible for e in result.evaluations)
    print(f"  {len(result.evaluations)} candidate plans ({passed} passed), rounded for "
          f"{result.target}, stability margin at least {result.min_margin_mm:g} mm")
    print("  wrote " + ", ".join(str(p) for p in written))
    return 0
