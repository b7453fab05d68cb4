"""The PIC18F46K22 / PIC18F26K22 player program for a frame table, as gpasm source.

It drives the servos as the paper's MCU did: software parallel PWM, every 20 ms all
channels rise, and each falls after 900 µs + step × 4.6875 µs, one step being exactly 75
instruction cycles at 64 MHz (16 MHz internal oscillator, 4x PLL; 62.5 ns a cycle).

Timing, cycle by cycle (all in one cycle-counted path, so width, not fall time, is exact):

- the frame period comes from Timer2 (PR2 = 249, prescale 16, postscale 16: a flag every
  64,000 cycles), five flags a frame: 320,000 cycles = 20 ms exactly, whatever the code
  between frames does;
- the pins rise one channel every 3 cycles (``bsf``, ``nop``, ``nop``), in the order and
  rhythm in which the step loop later tests them, so all 18 rise within 54 cycles (less
  than one step);
- after a delay that makes 14,400 cycles (900 µs) from a channel's rise to its test in
  step 0, the step loop runs 256 passes of exactly 75 cycles: per channel ``decf`` its
  counter, ``btfsc`` zero, ``bcf`` its pin (3 cycles either way), 18 cycles of padding,
  ``decfsz`` + ``bra``. A counter loaded with step + 1 reaches zero in pass ``step``.
- the next frame is fetched with ``TBLRD*+`` in the idle part of the frame (gpsim counts
  it as 1 cycle, silicon as 2: it is outside every cycle-counted path).

Playback: at power-up the first frame (the standing pose) is held for ``stand_frames``,
then the start transition plays, then the loop repeats. Pulling the stop pin (RC5, input
with the internal weak pull-up off: drive it high when idle, low to stop) is sampled once
per frame; at the next loop boundary the stop segment plays and its last frame is held.
"""

from __future__ import annotations

import re
from dataclasses import dataclass

from firmware_export.codegen.pic18.player_playback import fetch_and_table, next_frame_logic
from firmware_export.table import FrameTable
from gaits.infra.errors import HexaplanError

__all__ = ["PARTS", "DEFAULT_PINS", "USABLE", "PlayerLayout", "player_asm", "STEP_CYCLES",
           "FRAME_CYCLES", "BASE_CYCLES", "parse_pin", "config_lines", "init_lines",
           "pulse_lines", "check_table", "pins_comment", "cblock_lines"]

PARTS = ("18f46k22", "18f26k22")
#: One step of 4.6875 µs at 16 MIPS, the 0.9 ms base pulse and the 20 ms frame, in cycles.
STEP_CYCLES = 75
BASE_CYCLES = 14_400
FRAME_CYCLES = 320_000
#: Pins every channel may use on both parts (RC5 is the stop input, RC6/RC7 the EUSART).
USABLE = tuple(f"R{port}{bit}" for port in "ABC" for bit in range(8)
               if not (port == "C" and bit >= 5))
#: Channel -> pin when the robot file gives none.
DEFAULT_PINS = tuple([f"RB{b}" for b in range(8)] + [f"RA{b}" for b in range(6)]
                     + [f"RC{b}" for b in range(4)])


def parse_pin(pin: str) -> tuple[str, int]:
    """``RB3`` -> (``B``, 3); anything else is an error naming the pins that exist."""
    m = re.fullmatch(r"R([ABC])([0-7])", pin)
    if m is None or pin not in USABLE:
        raise HexaplanError(f"pin {pin!r}; expected one of {', '.join(USABLE)} (RC5 is the "
                            "stop input, RC6/RC7 the EUSART)")
    return m.group(1), int(m.group(2))


@dataclass(frozen=True)
class PlayerLayout:
    """Where the player starts, loops and stops in the table (frame indices, inclusive).

    Attributes:
        start: first frame of the start transition (0).
        loop_first, loop_last: the loop the player repeats.
        stop_first, stop_last: the stop segment, played after a stop command; its last
            frame is held. ``stop_first`` None: no stop segment (the loop never ends).
        stand_frames: frames the first frame is held at power-up.
    """

    start: int
    loop_first: int
    loop_last: int
    stop_first: int | None
    stop_last: int | None
    stand_frames: int = 25

    def __post_init__(self) -> None:
        if not 1 <= self.stand_frames <= 255:
            raise HexaplanError(f"stand frames: got {self.stand_frames}; expected 1 to 255")


def _delay(cycles: int, label: str) -> list[str]:
    """Code that takes exactly ``cycles`` cycles (a counted loop and nops)."""
    out: list[str] = []
    if cycles >= 8:
        pad = max(0, -(-cycles // 256) - 3)         # nops inside the loop
        per = pad + 3                               # nop x pad + decfsz + bra
        n = min(256, (cycles - 1) // per)
        if n >= 2:
            out += [f"    movlw D'{n % 256}'", "    movwf dly, A", f"{label}:"]
            out += ["    nop"] * pad
            out += ["    decfsz dly, F, A", f"    bra {label}"]
            cycles -= n * per + 1
    out += ["    nop"] * cycles
    return out


def player_asm(table: FrameTable, layout: PlayerLayout, pins: tuple[str, ...],
               part: str = "18f46k22", source: str = "", version: str = "") -> str:
    """The whole gpasm program: configuration, player and the table (absolute mode).

    ``pins`` gives the pin of each table column (ascending servo channel).
    """
    check_table(table, pins, part)
    ports = [parse_pin(p) for p in pins]
    w = table.width
    stop_first = layout.stop_first if layout.stop_first is not None else -1
    stop_last = layout.stop_last if layout.stop_last is not None else -1
    lines = [
        f"; hexaplan {version}: PIC{part.upper()} servo player for {table.name} ({source})",
        f"; {table.frames} frames x {w} channels; software PWM, 20 ms frames, 900 us + "
        "step x 4.6875 us (75 cycles at 64 MHz).",
        pins_comment(table, pins),
        "; Stop: drive RC5 low; the stop segment starts at the next loop boundary.",
        *config_lines(part),
        "",
        *cblock_lines(w, "iter, dly, tick, stand, state, frm_l, frm_h"),
        "; state: 0 stand, 1 start, 2 loop, 3 stop requested, 4 stop, 5 hold",
        f"FRAMES    equ D'{table.frames}'",
        f"LOOP_FIRST equ D'{layout.loop_first}'",
        f"LOOP_LAST equ D'{layout.loop_last}'",
        f"STOP_FIRST equ D'{max(stop_first, 0)}'",
        f"STOP_LAST equ D'{max(stop_last, 0)}'",
        f"STAND     equ D'{layout.stand_frames}'",
        "",
        *init_lines(),
        "    movlw STAND",
        "    movwf stand, A",
        "    clrf state, A",
        "    clrf frm_l, A",
        "    clrf frm_h, A",
        "    call fetch                 ; frame 0 into nxt",
        "wait:",
        "    btfss PIR1, TMR2IF, A",
        "    bra wait",
        "    bcf PIR1, TMR2IF, A",
        "    decfsz tick, F, A",
        "    bra wait",
        "    movlw D'5'",
        "    movwf tick, A",
        *pulse_lines(ports, w),
    ]
    lines += next_frame_logic(has_stop=stop_first >= 0, has_start=layout.loop_first > 0)
    lines += fetch_and_table(table)
    return "\n".join(lines) + "\n"


def check_table(table: FrameTable, pins: tuple[str, ...], part: str) -> None:
    """Refuse a table or wiring the player cannot play (its grid, its pins, its part)."""
    if part not in PARTS:
        raise HexaplanError(f"part {part!r}; expected one of {', '.join(PARTS)}")
    if table.bytes_per_step != 1 or table.steps_per_servo != 256:
        raise HexaplanError(f"the PIC18 player drives 256-step servos (1 byte a step); the "
                            f"table has {table.steps_per_servo} steps")
    if len(pins) != table.width or len(set(pins)) != len(pins):
        raise HexaplanError(f"pins: got {len(pins)} ({len(set(pins))} distinct) for "
                            f"{table.width} channels; expected one distinct pin each")
    if table.period_us != 20000 or abs(float(table.step_us) - 4.6875) > 1e-12 \
            or abs(float(table.pulse_min_us) - 900.0) > 1e-12:
        raise HexaplanError("the PIC18 player plays the paper's model: 20 ms frames, "
                            "900 us + step x 4.6875 us")


def pins_comment(table: FrameTable, pins: tuple[str, ...]) -> str:
    """The program's comment line of each column's channel and pin."""
    return "; Pins (column: channel pin): " + ", ".join(
        f"{c}:{ch} {p}" for c, (ch, p) in enumerate(zip(table.channels, pins, strict=True)))


def cblock_lines(width: int, variables: str) -> list[str]:
    """The RAM: a counter and a next step per channel, then ``variables``."""
    return ["    cblock 0x000",
            "        " + ", ".join(f"cnt{k}" for k in range(width)),
            "        " + ", ".join(f"nxt{k}" for k in range(width)),
            f"        {variables}",
            "    endc"]


def config_lines(part: str) -> list[str]:
    """The part, its include, and the configuration: 16 MHz internal x 4 PLL, no watchdog."""
    return [
        f"    list p={part}",
        f"    #include <p{part}.inc>",
        "    errorlevel -302, -1301",
        "    config FOSC = INTIO67, PLLCFG = ON, PRICLKEN = ON, FCMEN = OFF, IESO = OFF",
        "    config PWRTEN = ON, BOREN = SBORDIS, WDTEN = OFF, MCLRE = EXTMCLR",
        "    config PBADEN = OFF, LVP = OFF, XINST = OFF, STVREN = ON",
    ]


def init_lines() -> list[str]:
    """Reset vector, clock, ports (RC5 stop input, RC6/RC7 EUSART) and Timer2 (4 ms flags)."""
    return [
        "    org 0x0000",
        "    goto start",
        "    org 0x0040",
        "start:",
        "    movlw b'01110000'          ; IRCF = 16 MHz internal",
        "    movwf OSCCON, A",
        "    bsf OSCTUNE, PLLEN, A      ; x4: 64 MHz, 16 MIPS",
        "    movlb 0x0F",
        "    clrf ANSELA, BANKED",
        "    clrf ANSELB, BANKED",
        "    clrf ANSELC, BANKED",
        "    movlb 0x00",
        "    clrf LATA, A",
        "    clrf LATB, A",
        "    clrf LATC, A",
        "    clrf TRISA, A",
        "    clrf TRISB, A",
        "    movlw b'11100000'          ; RC5 stop input, RC6/RC7 EUSART",
        "    movwf TRISC, A",
        "    movlw D'249'",
        "    movwf PR2, A",
        "    movlw b'01111110'          ; postscale 16, on, prescale 16",
        "    movwf T2CON, A",
        "    movlw D'5'",
        "    movwf tick, A",
    ]


def pulse_lines(ports: list[tuple[str, int]], w: int) -> list[str]:
    """One frame's pulses, every width exact to the cycle (the counted path)."""
    lines = ["; ---- frame start: rise in the test order and rhythm (3 cycles a channel) ----"]
    for port, bit in ports:
        lines += [f"    bsf LAT{port}, {bit}, A", "    nop", "    nop"]
    lines.append("; ---- counters = step + 1 (2 cycles a channel) ----")
    for k in range(w):
        lines += [f"    incf nxt{k}, W, A", f"    movwf cnt{k}, A"]
    # Rise of column k at R + 3k; its bcf in pass i at T0 + 75 i + 3k + 2.
    used = 3 * w + 2 * w + 1                    # rises, loads, clrf iter
    lines.append("    clrf iter, A")
    lines += _delay(BASE_CYCLES - 2 - used, "base")
    lines.append("steploop:")
    for k, (port, bit) in enumerate(ports):
        lines += [f"    decf cnt{k}, F, A", "    btfsc STATUS, Z, A",
                  f"    bcf LAT{port}, {bit}, A"]
    lines += ["    nop"] * (STEP_CYCLES - 3 * w - 3)
    lines += ["    decfsz iter, F, A", "    bra steploop"]
    return lines
