"""``hexaplan bench``: speed figures with ratios to in-run baselines."""

from __future__ import annotations

import argparse

__all__ = ["run"]


def run(args: argparse.Namespace) -> int:
    """Run ``hexaplan bench``; returns the exit code."""
    from firmware_export.bench.runner import run

    print(run(args.what, smoke=args.smoke))
    return 0
