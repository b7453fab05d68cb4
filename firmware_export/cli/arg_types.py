"""The command line's value types: each refuses bad text with a one-line argparse error.

And :class:`Parser`, whose errors are one line with exit code 2.
"""

from __future__ import annotations

import argparse
import math
from collections.abc import Callable
from pathlib import Path
from typing import NoReturn

__all__ = ["Parser", "number", "whole", "folder_path", "name_text", "file_path"]


def number(lo: float, hi: float, unit: str) -> Callable[[str], float]:
    """An argparse type: a finite decimal number in [lo, hi] (no nan, inf or hex)."""
    def parse(text: str) -> float:
        try:
            value = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"got {text!r}; expected a number") from None
        if not math.isfinite(value) or not lo <= value <= hi:
            raise argparse.ArgumentTypeError(
                f"got {text!r}; expected a finite number from {lo:g} to {hi:g} {unit}".rstrip())
        return value
    parse.__name__ = "number"
    return parse


def whole(lo: int, hi: int) -> Callable[[str], int]:
    """An argparse type: a whole number in [lo, hi]."""
    def parse(text: str) -> int:
        try:
            value = int(text, 10)
        except ValueError:
            raise argparse.ArgumentTypeError(f"got {text!r}; expected a whole number") from None
        if not lo <= value <= hi:
            raise argparse.ArgumentTypeError(f"got {value}; expected {lo} to {hi}")
        return value
    parse.__name__ = "whole number"
    return parse


def folder_path(text: str) -> Path:
    """An argparse type: an output folder path (not empty)."""
    if not text.strip():
        raise argparse.ArgumentTypeError("got ''; expected a folder path")
    return Path(text)


def name_text(text: str) -> str:
    """An argparse type: a name (not empty, no surrounding spaces)."""
    if not text.strip() or text != text.strip():
        raise argparse.ArgumentTypeError(f"got {text!r}; expected a name")
    return text


def file_path(text: str) -> Path:
    """An argparse type: an input file path (not empty)."""
    if not text.strip():
        raise argparse.ArgumentTypeError("got ''; expected a file path")
    return Path(text)


class Parser(argparse.ArgumentParser):
    """An argument parser whose errors are one line (and exit code 2)."""

    def error(self, message: str) -> NoReturn:
        self.exit(2, f"{self.prog}: error: {message} (see {self.prog} --help)\n")
