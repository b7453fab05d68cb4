"""The gait spec's optional ``tune:`` section: what ``hexaplan tune`` may vary, and how far.

Each key of ``vary`` is one tunable value with its ``[low, high]`` bounds in the key's unit
(or ``default`` for the built-in bounds); without ``vary`` every key that applies to the
spec varies within its default bounds. The keys and their meaning are
:data:`TUNE_KEYS`; their bounds are checked against the spec and its robot by
``firmware_export.tuning`` (which knows the start values).
"""

from __future__ import annotations

from typing import Annotated, Literal

from pydantic import BeforeValidator, Field

from gaits.infra.fields import StrictModel, number, whole

__all__ = ["TUNE_KEYS", "TuneKey", "TuneModel", "MAX_BUDGET", "MIN_GENERATIONS"]

#: The tunable keys and what each one sets in the spec (units in the names).
TUNE_KEYS: dict[str, str] = {
    "stride_mm": "body travel per cycle (body.stride, its direction kept; an arc's yaw "
                 "scales with it)",
    "stride_deg": "yaw per cycle of a turn on the spot (body.stride.yaw_deg, its sign kept)",
    "step_height_mm": "swing apex above the ground (swing.step_height_mm)",
    "body_height_mm": "body height above the ground (body.height_mm)",
    "stance_radius_mm": "each neutral foot's horizontal distance from its coxa axis (the "
                        "stance section, each foot's direction kept)",
    "duty_factor": "share of the cycle each foot is on the ground (pattern.duty_factor)",
}
TuneKey = Literal["stride_mm", "stride_deg", "step_height_mm", "body_height_mm",
                  "stance_radius_mm", "duty_factor"]
#: Most candidate plans one tune may evaluate.
MAX_BUDGET = 5000
#: Generations the optimiser needs at least (the first is its starting population).
MIN_GENERATIONS = 3

Bound = Annotated[float, number(-1e6, 1e6)]


def _default(value: object) -> object:
    """``default`` (the key's default bounds) is read as None."""
    return None if value == "default" else value


#: ``[low, high]``, or ``default`` (None) for the key's default bounds.
Bounds = Annotated[Annotated[list[Bound], Field(min_length=2, max_length=2)] | None,
                   BeforeValidator(_default)]


class TuneModel(StrictModel):
    """``tune:``: ``vary`` {key: [low, high] or default}, ``min_margin_mm``, ``budget``, ``seed``.

    Attributes:
        vary: the keys to vary and their bounds (None: every key that applies, default
            bounds).
        min_margin_mm: least static stability margin of a candidate [mm] (None: the smaller
            of 20 mm and the spec's own margin).
        budget: most candidate plans to evaluate (None: the tuner's default).
        seed: the optimiser's random seed (the result is the same for any number of
            worker processes, and for the same seed on every run).
    """

    vary: dict[TuneKey, Bounds] | None = None
    min_margin_mm: Annotated[float, number(0, 500)] | None = None
    budget: Annotated[int, whole(1, MAX_BUDGET)] | None = None
    seed: Annotated[int, whole(0, 2**32 - 1)] = 0
