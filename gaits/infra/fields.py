"""Validated field types shared by every YAML model (gait specs, robot files).

One home for what a value in a hexaplan input file may be: strict types (a boolean is not
a number, a string is not a count) and a plausible range for every number, written into
the JSON Schema (``minimum``/``maximum``) so editors show them too.
"""

from __future__ import annotations

import re
from typing import Annotated, Any, Literal

import numpy as np
import numpy.typing as npt
from pydantic import AfterValidator, BaseModel, BeforeValidator, ConfigDict, Field

from gaits.infra.vocabulary import JOINT_NAMES, LEG_NAMES

__all__ = ["c_name", "StrictModel", "number", "whole", "LegName", "LEG_NAMES", "JOINT_LABELS",
           "JointLabel", "Direction", "Name", "read_only"]

LegName = Literal["LF", "LM", "LR", "RF", "RM", "RR"]
#: ``<leg>_<joint>`` of every joint, and the field type of one (a controller's pin map key).
JOINT_LABELS = tuple(f"{leg}_{joint}" for leg in LEG_NAMES for joint in JOINT_NAMES)
JointLabel = Annotated[str, Field(pattern=r"^(LF|LM|LR|RF|RM|RR)_(coxa|femur|tibia)$")]


class StrictModel(BaseModel):
    """A YAML mapping: unknown keys refused, values of exactly their type, frozen."""

    model_config = ConfigDict(extra="forbid", frozen=True, strict=True)


def number(lo: float, hi: float, *, lo_open: bool = False) -> Any:
    """Constraints of a finite float in ``[lo, hi]`` (``(lo, hi]`` with ``lo_open``).

    Use as ``Annotated[float, number(lo, hi)]``.
    """
    if lo_open:
        return Field(allow_inf_nan=False, gt=lo, le=hi)
    return Field(allow_inf_nan=False, ge=lo, le=hi)


def whole(lo: int, hi: int) -> Any:
    """Constraints of an int in ``[lo, hi]`` (no bool or float).

    Use as ``Annotated[int, whole(lo, hi)]``.
    """
    return Field(ge=lo, le=hi)


def _not_bool(value: Any) -> Any:
    if isinstance(value, bool):
        raise ValueError("1 or -1 (not a boolean)")
    return value


#: A servo's direction: 1 or -1 (``true`` is refused although it equals 1 in Python).
Direction = Annotated[Literal[1, -1], BeforeValidator(_not_bool)]


def _name(value: str) -> str:
    def ok(c: str) -> bool:
        return c.isascii() and (c.isalnum() or c in "-_.")
    if not (value[0].isascii() and value[0].isalnum()) or not all(map(ok, value)):
        raise ValueError("a name of letters, digits, '-', '_' and '.', starting with a "
                         "letter or digit")
    return value


def c_name(name: str) -> str:
    """The upper-case C identifier part a move or segment name becomes in generated code.

    ``turn-left`` and ``turn_left`` (and ``a->b`` and ``a_to_b``) become the same
    ``TURN_LEFT`` (``A_TO_B``): names that must stay apart in C must differ here.
    """
    text = name.replace("->", "_to_").replace(":", "_")
    return re.sub(r"[^0-9A-Za-z]+", "_", text).strip("_").upper()


#: A name that becomes part of file names and C identifiers.
Name = Annotated[str, Field(min_length=1, max_length=64), AfterValidator(_name)]


def read_only(values: Any) -> npt.NDArray[np.float64]:
    """A float array that cannot be written to (for frozen dataclasses)."""
    arr = np.array(values, dtype=float)
    arr.setflags(write=False)
    return arr
