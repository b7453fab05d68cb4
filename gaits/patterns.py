"""Leg phase patterns: which fraction of the cycle each foot is on the ground, and when.

A leg with phase offset ``phi`` and duty factor ``beta`` is on the ground while its local
phase ``u = (s - phi) mod 1`` lies in ``[0, beta)`` (touch-down at ``u = 0``, lift-off at
``u = beta``) and swings for ``u`` in ``[beta, 1)``.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from types import MappingProxyType

import numpy as np
import numpy.typing as npt

from gaits.infra.fields import LEG_NAMES
from gaits.infra.vocabulary import BUILT_IN_PATTERNS


@dataclass(frozen=True)
class Pattern:
    """A gait pattern: duty factor and per-leg phase offsets (cycle fractions)."""

    name: str
    duty_factor: float
    phases: Mapping[str, float]

    def __post_init__(self) -> None:
        object.__setattr__(self, "phases", MappingProxyType(dict(self.phases)))

    def __reduce__(self) -> tuple[type[Pattern], tuple[str, float, dict[str, float]]]:
        """Pickle through a plain dict (a read-only mapping proxy does not pickle)."""
        return (Pattern, (self.name, self.duty_factor, dict(self.phases)))

    def swing_start(self, leg: str) -> float:
        """Phase in [0, 1) at which ``leg`` lifts off."""
        return (self.phases[leg] + self.duty_factor) % 1.0

    def on_ground(self, s: npt.ArrayLike,
                  legs: tuple[str, ...] = LEG_NAMES) -> npt.NDArray[np.bool_]:
        """(n, len(legs)) contact flags at gait phases ``s`` (n,)."""
        s = np.atleast_1d(np.asarray(s, dtype=float))
        phi = np.array([self.phases[leg] for leg in legs])
        u = np.mod(s[:, None] - phi[None, :], 1.0)
        return u < self.duty_factor


def _swing_order(order: tuple[tuple[str, ...], ...], duty: float) -> dict[str, float]:
    """Phases for groups that swing one after the other, each for ``1 - duty``."""
    swing = 1.0 - duty
    phases: dict[str, float] = {}
    for k, group in enumerate(order):
        for leg in group:
            # The group lifts off at k * swing: phi + duty = k * swing (mod 1).
            phases[leg] = (k * swing - duty) % 1.0
    return phases


def built_in(name: str, duty_factor: float | None = None) -> Pattern:
    """A built-in pattern; ``duty_factor`` overrides its standard value.

    - ``tripod`` (0.5): {LF, RM, LR} and {RF, LM, RR} swing in turn; 3 feet down.
    - ``tetrapod`` (2/3): point-symmetric pairs {LR, RF}, {LM, RM}, {LF, RR}; 4 feet down.
    - ``ripple`` (2/3): each side a rear-to-front wave, the sides half a cycle apart; 4 down.
    - ``wave`` (5/6): one leg at a time, LR, LM, LF then RR, RM, RF; 5 feet down.
    """
    tables: dict[str, tuple[float, tuple[tuple[str, ...], ...]]] = {
        "tripod": (0.5, (("LF", "RM", "LR"), ("RF", "LM", "RR"))),
        "tetrapod": (2.0 / 3.0, (("LR", "RF"), ("LM", "RM"), ("LF", "RR"))),
        "wave": (5.0 / 6.0, (("LR",), ("LM",), ("LF",), ("RR",), ("RM",), ("RF",))),
    }
    if name == "ripple":
        duty = 2.0 / 3.0 if duty_factor is None else duty_factor
        swing = 1.0 - duty
        phases = {}
        for side, offset in (("L", 0.0), ("R", 0.5)):
            for k, pos in enumerate(("R", "M", "F")):
                phases[side + pos] = (offset + k * swing - duty) % 1.0
        return Pattern(name, duty, phases)
    standard, order = tables[name]
    duty = standard if duty_factor is None else duty_factor
    if duty_factor is None or abs(duty - standard) < 1e-12:
        return Pattern(name, duty, _swing_order(order, duty))
    # A changed duty factor keeps the standard lift-off times, spread over the cycle.
    phases = {}
    step = 1.0 / len(order)
    for k, group in enumerate(order):
        for leg in group:
            phases[leg] = (k * step - duty) % 1.0
    return Pattern(name, duty, phases)


BUILT_IN = BUILT_IN_PATTERNS
