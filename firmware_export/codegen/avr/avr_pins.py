"""The Arduino Mega 2560's pins: Arduino numbers, port pins, and how fast each port is written.

The map is the Mega board's (the Arduino core's ``variants/mega/pins_arduino.h``): digital
pins 0-53 and the analog pins A0-A15 as 54-69. Ports A-G sit in the I/O space, written
with ``out`` in one cycle; ports H, J, K and L are in the extended I/O space, written with
``sts`` in two.
"""

from __future__ import annotations

from dataclasses import dataclass

__all__ = ["MEGA_PINS", "OUT_PORTS", "RESERVED_PINS", "DEFAULT_PINS", "PortPin", "port_pin"]

_ORDER = ("E0 E1 E4 E5 G5 E3 H3 H4 H5 H6 B4 B5 B6 B7 J1 J0 H1 H0 D3 D2 D1 D0 "
          "A0 A1 A2 A3 A4 A5 A6 A7 C7 C6 C5 C4 C3 C2 C1 C0 D7 G2 G1 G0 "
          "L7 L6 L5 L4 L3 L2 L1 L0 B3 B2 B1 B0 "
          "F0 F1 F2 F3 F4 F5 F6 F7 K0 K1 K2 K3 K4 K5 K6 K7").split()

#: Arduino Mega pin number -> (port letter, bit).
MEGA_PINS: dict[int, tuple[str, int]] = {n: (p[0], int(p[1])) for n, p in enumerate(_ORDER)}
#: Ports in the I/O space (``out``, one cycle); the others take ``sts`` (two).
OUT_PORTS = "ABCDEFG"
#: Pins a player may not drive, and what they are.
RESERVED_PINS = {0: "USART0 RX (the command input)", 1: "USART0 TX (the segment reports)"}
#: The player's pins without a pin map: Arduino pins 22-39 in servo-channel order
#: (PA0-PA7, PC7-PC0, PD7, PG2: four ports).
DEFAULT_PINS = tuple(range(22, 40))


@dataclass(frozen=True)
class PortPin:
    """One Mega pin: its Arduino number, port letter and bit."""

    arduino: int
    port: str
    bit: int

    @property
    def name(self) -> str:
        """The port pin's name (``PA0``)."""
        return f"P{self.port}{self.bit}"


def port_pin(arduino: int) -> PortPin:
    """The port pin of Arduino pin ``arduino``.

    Raises:
        ValueError: not a Mega pin, or one the player keeps (USART0).
    """
    if arduino not in MEGA_PINS:
        raise ValueError(f"got pin {arduino}; expected an Arduino Mega pin 2-69 (A0-A15 are "
                         "54-69)")
    if arduino in RESERVED_PINS:
        raise ValueError(f"got pin {arduino}: it is {RESERVED_PINS[arduino]}; expected "
                         "another pin, 2-69")
    port, bit = MEGA_PINS[arduino]
    return PortPin(arduino, port, bit)
