"""A gamepad's command: the sticks as a body velocity, with a deadman button and a deadzone.

The mapping (``examples/drive/gamepad.yaml`` is the default, written out; a file given with
``--gamepad-map`` changes any of it):

- the **left stick** walks (up: forward, +x) and strafes (left: +y), the **right stick**
  turns (left: counter-clockwise, +yaw); SDL numbers an Xbox-style pad's axes 0 and 1 (left
  stick x, y), 3 (right stick x), each from -1 (left, up) to +1, so the three are inverted;
- the **deadzone** (0.15 of the travel by default) is radial on the left stick and on the
  right stick's axis; beyond it the output rises linearly from 0 to full, so a small stick
  travel gives a small command, not a jump;
- full travel is the bank's fastest walk [mm/s] and turn [deg/s] (or ``max_speed_mm_s``,
  ``max_yaw_deg_s``), times the **speed scale**: ``faster`` and ``slower`` step it by a
  quarter between a quarter and one;
- the **deadman** button (4, the left shoulder) must be held to move: released, the
  command is zero and the robot stands; ``quit`` (7, start) stands and ends the run.

Failsafe: an unplugged pad stands the robot (:class:`~firmware_export.live.drive_input.InputLost`
through the input watch); when a pad is back, the robot stays standing until the deadman is
released and pressed again.

The device itself is behind :class:`Joystick` (pygame's in
:mod:`firmware_export.live.pygame_pad`; a fake one in the tests).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Annotated, Protocol

from firmware_export.live.drive import Command
from firmware_export.live.drive_input import InputLost, Reading
from gaits.infra.errors import SpecError
from gaits.infra.fields import StrictModel, number, whole
from gaits.infra.validation import validate
from gaits.infra.yaml_source import read_yaml

__all__ = ["Joystick", "GamepadMap", "read_gamepad_map", "GamepadCommands"]


class Joystick(Protocol):
    """A gamepad as the input sees it."""

    name: str

    def read(self) -> tuple[tuple[float, ...], tuple[bool, ...]] | None:
        """Its axes (each -1 to 1) and buttons (pressed) now; None: unplugged.

        Raises:
            InputSilent: no reading this time (the device failed to answer).
        """
        ...  # pragma: no cover - a protocol


_Axis = Annotated[int, whole(0, 31)]
_Button = Annotated[int, whole(0, 63)]


class _Axes(StrictModel):
    vx: _Axis = 1
    vy: _Axis = 0
    yaw: _Axis = 3


class _Invert(StrictModel):
    vx: bool = True
    vy: bool = True
    yaw: bool = True


class _Buttons(StrictModel):
    deadman: _Button = 4
    quit: _Button = 7
    faster: _Button = 3
    slower: _Button = 0


class GamepadModel(StrictModel):
    """A gamepad mapping file as written (see the module)."""

    axes: _Axes = _Axes()
    invert: _Invert = _Invert()
    deadzone: Annotated[float, number(0.0, 0.9)] = 0.15
    buttons: _Buttons = _Buttons()
    max_speed_mm_s: Annotated[float, number(1.0, 2000.0)] | None = None
    max_yaw_deg_s: Annotated[float, number(1.0, 720.0)] | None = None


@dataclass(frozen=True)
class GamepadMap:
    """A resolved mapping (see the module): axis indices, signs, buttons, the full scale.

    ``max_speed_mm_s``, ``max_yaw_deg_s``: None takes the bank's fastest.
    """

    axes: tuple[int, int, int]
    signs: tuple[float, float, float]
    deadzone: float
    deadman: int
    quit: int
    faster: int
    slower: int
    max_speed_mm_s: float | None
    max_yaw_deg_s: float | None


def _resolved(m: GamepadModel) -> GamepadMap:
    inv = m.invert
    def sign(inverted: bool) -> float:
        return -1.0 if inverted else 1.0

    return GamepadMap((m.axes.vx, m.axes.vy, m.axes.yaw),
                      (sign(inv.vx), sign(inv.vy), sign(inv.yaw)),
                      m.deadzone, m.buttons.deadman, m.buttons.quit, m.buttons.faster,
                      m.buttons.slower, m.max_speed_mm_s, m.max_yaw_deg_s)


#: The default mapping (an Xbox-style pad as SDL numbers it).
DEFAULT_MAP = _resolved(GamepadModel())


def read_gamepad_map(path: Path | None) -> GamepadMap:
    """The mapping in ``path`` (None: the default).

    Raises:
        SpecError: one line at the key's line and column: an unknown key, an index or
            deadzone out of range, two uses of one button.
    """
    if path is None:
        return DEFAULT_MAP
    doc = read_yaml(path)
    mapping = _resolved(validate(doc, GamepadModel))
    buttons = {"deadman": mapping.deadman, "quit": mapping.quit, "faster": mapping.faster,
               "slower": mapping.slower}
    seen: dict[int, str] = {}
    for key, b in buttons.items():
        if b in seen:
            other = seen[b]
            blame, twin = (key, other) if ("buttons", key) in doc.marks else (other, key)
            given = "" if ("buttons", twin) in doc.marks else " by default"
            raise SpecError(doc.locate(("buttons", blame)), f"buttons.{blame}", b,
                            f"a button of its own (button {b} is {twin}'s too{given})")
        seen[b] = key
    return mapping


def _shaped(value: float, deadzone: float) -> float:
    """``value`` (magnitude 0..1) past the deadzone, rising linearly from 0 to 1."""
    return 0.0 if value <= deadzone else min((value - deadzone) / (1.0 - deadzone), 1.0)


class GamepadCommands:
    """A gamepad's command (see the module), polled every frame.

    ``top_speed_mm_s``, ``top_yaw_deg_s``: full travel when the mapping gives none.
    """

    def __init__(self, pad: Joystick, mapping: GamepadMap, top_speed_mm_s: float,
                 top_yaw_deg_s: float) -> None:
        self.pad, self.map = pad, mapping
        self.top = (mapping.max_speed_mm_s or top_speed_mm_s,
                    mapping.max_yaw_deg_s or top_yaw_deg_s)
        self.scale = 1.0
        self.armed = True          # False after a loss: until the deadman is released
        self._held: tuple[bool, ...] = ()

    def _button(self, buttons: tuple[bool, ...], k: int) -> bool:
        return k < len(buttons) and buttons[k]

    def poll(self, now: float) -> Reading:
        """The command now.

        Raises:
            InputLost: the pad is unplugged (the next poll with it back stands until the
                deadman is pressed again).
            InputSilent: the pad gave no reading.
        """
        del now
        state = self.pad.read()
        if state is None:
            self.armed = False
            raise InputLost(f"gamepad {self.pad.name} unplugged")
        axes, buttons = state
        m = self.map
        pressed = [k for k in (m.faster, m.slower) if self._button(buttons, k)
                   and not self._button(self._held, k)]
        self._held = buttons
        for k in pressed:
            self.scale = min(self.scale + 0.25, 1.0) if k == m.faster else \
                max(self.scale - 0.25, 0.25)
        if self._button(buttons, m.quit):
            return Reading(None, "quit: standing, then the end")
        if not self._button(buttons, m.deadman):
            self.armed = True
            return Reading(Command(), "deadman released: standing")
        if not self.armed:
            return Reading(Command(), "after the pad was back: release the deadman and "
                                      "press it again")
        ax = [axes[k] if k < len(axes) else 0.0 for k in m.axes]
        x, y, r = (s * a for s, a in zip(m.signs, ax, strict=True))
        length = math.hypot(x, y)              # a corner's travel is capped at full
        walk = _shaped(min(length, 1.0), m.deadzone) * self.top[0] * self.scale
        vx, vy = (walk * x / length, walk * y / length) if length > 0 else (0.0, 0.0)
        yaw = math.copysign(_shaped(min(abs(r), 1.0), m.deadzone), r) * self.top[1] * self.scale
        return Reading(Command(vx + 0.0, vy + 0.0, yaw + 0.0),
                       f"speed scale {self.scale:g}" if self.scale != 1.0 else "")
