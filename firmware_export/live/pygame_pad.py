"""The gamepad through pygame (pygame-ce, the ``gamepad`` extra): the one module that uses it.

SDL runs without a window (its ``dummy`` video driver) and reads the pad in the
background; each :meth:`PygamePad.read` pumps SDL's events, notes a pad unplugged or
plugged in again, and reads the axes and buttons.
"""

from __future__ import annotations

import os
from typing import Any

from firmware_export.live.drive_input import InputSilent
from gaits.infra.errors import HexaplanError, option

__all__ = ["PygamePad", "open_gamepad"]


def _pygame() -> Any:
    os.environ.setdefault("SDL_VIDEODRIVER", "dummy")
    os.environ.setdefault("SDL_JOYSTICK_ALLOW_BACKGROUND_EVENTS", "1")
    os.environ.setdefault("PYGAME_HIDE_SUPPORT_PROMPT", "1")
    try:
        import pygame
    except ImportError:
        raise HexaplanError(f"{option('input')} gamepad: pygame is not installed; expected "
                            "pygame-ce (pip install 'hexaplan[gamepad]')") from None
    return pygame


class PygamePad:
    """The first gamepad SDL sees (a :class:`~firmware_export.live.gamepad.Joystick`)."""

    def __init__(self, pygame: Any, index: int) -> None:
        self.pg, self.index = pygame, index
        self.stick = pygame.joystick.Joystick(index)
        self.name = f"{self.stick.get_name()!r}"
        self.attached = True

    def read(self) -> tuple[tuple[float, ...], tuple[bool, ...]] | None:
        """Axes and buttons now; None while unplugged (see the module)."""
        pg = self.pg
        try:
            for event in pg.event.get((pg.JOYDEVICEREMOVED, pg.JOYDEVICEADDED)):
                if event.type == pg.JOYDEVICEREMOVED:
                    self.attached = False
                elif not self.attached:
                    self.stick = pg.joystick.Joystick(event.device_index)
                    self.attached = True
            if not self.attached:
                return None
            axes = tuple(float(self.stick.get_axis(k)) for k in range(self.stick.get_numaxes()))
            buttons = tuple(bool(self.stick.get_button(k))
                            for k in range(self.stick.get_numbuttons()))
        except pg.error as err:
            raise InputSilent(f"SDL: {err}") from None
        return axes, buttons


def open_gamepad(index: int = 0) -> PygamePad:
    """The gamepad ``index`` (0: the first).

    Raises:
        HexaplanError: pygame not installed, or no such gamepad plugged in.
    """
    pg = _pygame()
    pg.display.init()
    pg.joystick.init()
    count = pg.joystick.get_count()
    if index >= count:
        raise HexaplanError(f"{option('input')} gamepad: SDL sees {count} gamepad(s); expected one "
                            "plugged in (check the cable or pairing, and the user's access "
                            "to /dev/input)")
    return PygamePad(pg, index)
