"""A complete PIC18F46K22 / PIC18F26K22 player for an exported frame table (gpasm).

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
from typing import Any

from firmware_export.codegen.gpasm import assemble, hex_program_bytes
from firmware_export.codegen.player_playback import fetch_and_table, next_frame_logic
from firmware_export.errors import FlashBudgetError
from firmware_export.memory import TargetMemory
from firmware_export.table import FrameTable, frame_layout
from firmware_export.targets import pic18
from gaits.infra.errors import HexaplanError
from planner.plan import Plan

__all__ = ["PARTS", "DEFAULT_PINS", "PlayerLayout", "player_asm", "STEP_CYCLES",
           "FRAME_CYCLES", "BASE_CYCLES", "parse_pin", "column_pins", "player_layout",
           "player_files", "player_memory", "player_manifest"]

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
STOP_PIN = ("PORTC", 5)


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
    ports = [parse_pin(p) for p in pins]
    w = table.width
    stop_first = layout.stop_first if layout.stop_first is not None else -1
    stop_last = layout.stop_last if layout.stop_last is not None else -1
    lines = [
        f"; hexaplan {version}: PIC{part.upper()} servo player for {table.name} ({source})",
        f"; {table.frames} frames x {w} channels; software PWM, 20 ms frames, 900 us + "
        "step x 4.6875 us (75 cycles at 64 MHz).",
        "; Pins (column: channel pin): " + ", ".join(
            f"{c}:{ch} {p}" for c, (ch, p) in enumerate(zip(table.channels, pins,
                                                             strict=True))),
        "; Stop: drive RC5 low; the stop segment starts at the next loop boundary.",
        f"    list p={part}",
        f"    #include <p{part}.inc>",
        "    errorlevel -302, -1301",
        "    config FOSC = INTIO67, PLLCFG = ON, PRICLKEN = ON, FCMEN = OFF, IESO = OFF",
        "    config PWRTEN = ON, BOREN = SBORDIS, WDTEN = OFF, MCLRE = EXTMCLR",
        "    config PBADEN = OFF, LVP = OFF, XINST = OFF, STVREN = ON",
        "",
        "    cblock 0x000",
        "        " + ", ".join(f"cnt{k}" for k in range(w)),
        "        " + ", ".join(f"nxt{k}" for k in range(w)),
        "        iter, dly, tick, stand, state, frm_l, frm_h",
        "    endc",
        "; state: 0 stand, 1 start, 2 loop, 3 stop requested, 4 stop, 5 hold",
        f"FRAMES    equ D'{table.frames}'",
        f"LOOP_FIRST equ D'{layout.loop_first}'",
        f"LOOP_LAST equ D'{layout.loop_last}'",
        f"STOP_FIRST equ D'{max(stop_first, 0)}'",
        f"STOP_LAST equ D'{max(stop_last, 0)}'",
        f"STAND     equ D'{layout.stand_frames}'",
        "",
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
        "; ---- frame start: rise in the test order and rhythm (3 cycles a channel) ----",
    ]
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
    lines += next_frame_logic(has_stop=stop_first >= 0, has_start=layout.loop_first > 0)
    lines += fetch_and_table(table)
    return "\n".join(lines) + "\n"


def column_pins(table: FrameTable, joint_pins: dict[str, str | None]) -> tuple[str, ...]:
    """The pin of each table column: the robot file's pins, or :data:`DEFAULT_PINS`.

    ``joint_pins`` maps ``<leg>_<joint>`` to the robot file's pin (None: not given). Either
    every joint names its pin or none does.
    """
    given = [joint_pins[label] for label in table.labels]
    if all(p is None for p in given):
        return DEFAULT_PINS[:table.width]
    missing = [label for label, p in zip(table.labels, given, strict=True) if p is None]
    if missing:
        raise HexaplanError(f"legs.{missing[0].replace('_', '.joints.', 1)}.pin: missing; "
                            "expected a pin for every joint once any joint names one")
    pins = tuple(p for p in given if p is not None)
    for label, pin in zip(table.labels, pins, strict=True):
        try:
            parse_pin(pin)
        except HexaplanError as err:
            raise HexaplanError(f"legs.{label.replace('_', '.joints.', 1)}.pin: {err}") from None
    return pins


def player_layout(plan: Plan) -> PlayerLayout:
    """Start, loop and stop of the plan's frames for the PIC18 player."""
    layout = frame_layout(plan)
    if layout is None:
        raise HexaplanError(f"{plan.walk.spec.name}: the walk holds no whole cycle to loop; "
                            "expected cycle.count >= 1 with whole cycles for the player")
    stop_first = layout.start + layout.cycle * layout.cycles
    return PlayerLayout(0, layout.start, layout.start + layout.cycle - 1,
                        stop_first if layout.stop else None,
                        layout.frames - 1 if layout.stop else None)


def player_files(plan: Plan, table: FrameTable, source: str, version: str) -> dict[str, bytes]:
    """player.asm (PIC18F46K22) and player_26k22.asm, assembled where gpasm is installed."""
    pins = column_pins(table, {j.label: j.pin for j in plan.walk.robot.joints})
    layout = player_layout(plan)
    out: dict[str, bytes] = {}
    for part, stem in (("18f46k22", "player"), ("18f26k22", "player_26k22")):
        asm = player_asm(table, layout, pins, part, source, version)
        out[f"{stem}.asm"] = asm.encode()
        out.update(assemble(asm, stem))
    return out


def player_memory(table: FrameTable, files: dict[str, bytes]) -> TargetMemory:
    """The player's flash: its code and the table, against the part's 65,536 bytes."""
    used = hex_program_bytes(files["player.hex"]) if "player.hex" in files else None
    table_bytes = table.frames * table.width
    if used is not None and used > pic18.FLASH_BYTES:
        raise FlashBudgetError(used, pic18.FLASH_BYTES, table.frames,
                               (pic18.FLASH_BYTES - (used - table_bytes)) // table.width,
                               "pic18-player (PIC18F46K22)")
    if used is None:
        return TargetMemory("pic18-player", "PIC18F46K22",
                            "program flash (not assembled here: gpasm not installed)",
                            pic18.FLASH_BYTES, 0, table_bytes, pic18.FLASH_BYTES,
                            pic18.FLASH_BYTES // table.width)
    code = used - table_bytes
    return TargetMemory("pic18-player", "PIC18F46K22",
                        f"program flash: player code {code} bytes and table {table_bytes} "
                        "bytes", pic18.FLASH_BYTES, code, used, pic18.FLASH_BYTES,
                        (pic18.FLASH_BYTES - code) // table.width)


def player_manifest(plan: Plan, table: FrameTable, files: dict[str, bytes]) -> dict[str, Any]:
    """The manifest's ``player`` section: parts, clock, pins, stop pin and segments."""
    pins = column_pins(table, {j.label: j.pin for j in plan.walk.robot.joints})
    lay = player_layout(plan)
    return {
        "parts": ["PIC18F46K22 (player.asm)", "PIC18F26K22 (player_26k22.asm)"],
        "clock": "16 MHz internal oscillator x 4 PLL = 64 MHz, 62.5 ns a cycle",
        "pins": {label: pin for label, pin in zip(table.labels, pins, strict=True)},
        "stop_pin": "RC5 (low: stop at the next loop boundary)",
        "stand_frames": lay.stand_frames,
        "segments": {"start": [lay.start, lay.loop_first - 1],
                     "loop": [lay.loop_first, lay.loop_last],
                     "stop": None if lay.stop_first is None
                     else [lay.stop_first, lay.stop_last]},
        "assembled": "player.hex" in files}
