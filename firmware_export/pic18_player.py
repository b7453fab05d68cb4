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

from firmware_export.table import FrameTable
from gaits.errors import HexaplanError

__all__ = ["PARTS", "DEFAULT_PINS", "PlayerLayout", "player_asm", "STEP_CYCLES",
           "FRAME_CYCLES", "BASE_CYCLES", "parse_pin", "column_pins", "assemble",
           "hex_program_bytes"]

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
    lines += _next_frame_logic(has_stop=stop_first >= 0, has_start=layout.loop_first > 0)
    lines += _fetch(table)
    return "\n".join(lines) + "\n"


def _next_frame_logic(has_stop: bool, has_start: bool) -> list[str]:
    """After the pulses: choose the next frame index by the playback state, fetch it."""
    return [
        "; ---- idle part of the frame: next frame by state ----",
        "    movf state, W, A",
        "    bz st_stand",
        "    movlw D'1'",
        "    cpfseq state, A",
        "    bra not_start",
        "    call advance               ; start: next frame; at LOOP_FIRST the loop begins",
        "    movlw low LOOP_FIRST",
        "    cpfseq frm_l, A",
        "    bra go",
        "    movlw high LOOP_FIRST",
        "    cpfseq frm_h, A",
        "    bra go",
        "    movlw D'2'",
        "    movwf state, A",
        "    bra go",
        "not_start:",
        "    movlw D'4'",
        "    cpfseq state, A",
        "    bra not_stop",
        "    movlw low STOP_LAST        ; stop: advance until its last frame, then hold",
        "    cpfseq frm_l, A",
        "    bra stop_next",
        "    movlw high STOP_LAST",
        "    cpfseq frm_h, A",
        "    bra stop_next",
        "    movlw D'5'",
        "    movwf state, A",
        "    bra go",
        "stop_next:",
        "    call advance",
        "    bra go",
        "not_stop:",
        "    movlw D'5'",
        "    cpfslt state, A",
        "    bra go                     ; hold: the same frame again",
        "    btfss PORTC, 5, A          ; loop (2) or stop requested (3)",
        "    bsf state, 0, A            ; 2 -> 3 when RC5 is low",
        "    movlw low LOOP_LAST",
        "    cpfseq frm_l, A",
        "    bra loop_next",
        "    movlw high LOOP_LAST",
        "    cpfseq frm_h, A",
        "    bra loop_next",
        "    btfss state, 0, A          ; at the loop's last frame",
        "    bra wrap",
        *([] if has_stop else ["    bra wrap                   ; no stop segment: loop on"]),
        "    movlw D'4'",
        "    movwf state, A",
        "    movlw low STOP_FIRST",
        "    movwf frm_l, A",
        "    movlw high STOP_FIRST",
        "    movwf frm_h, A",
        "    bra go",
        "wrap:",
        "    movlw low LOOP_FIRST",
        "    movwf frm_l, A",
        "    movlw high LOOP_FIRST",
        "    movwf frm_h, A",
        "    bra go",
        "loop_next:",
        "    call advance",
        "    bra go",
        "st_stand:",
        "    decfsz stand, F, A         ; hold frame 0, then start",
        "    bra go",
        f"    movlw D'{1 if has_start else 2}'             ; start (or straight into the loop)",
        "    movwf state, A",
        "go:",
        "    call fetch",
        "    goto wait",
        "",
        "advance:",
        "    infsnz frm_l, F, A",
        "    incf frm_h, F, A",
        "    return",
    ]


def _fetch(table: FrameTable) -> list[str]:
    """``fetch``: TBLPTR = table + 18 * frame; 18 TBLRD*+ into nxt; then the table."""
    w = table.width
    lines = [
        "",
        "fetch:                         ; PRODH:PRODL = 18 * frame, added to the table start",
        "    movf frm_l, W, A",
        f"    mullw D'{w}'",
        "    movff PRODL, TBLPTRL",
        "    movff PRODH, TBLPTRH",
        "    movf frm_h, W, A",
        f"    mullw D'{w}'",
        "    movf PRODL, W, A",
        "    addwf TBLPTRH, F, A",
        "    clrf TBLPTRU, A",
        "    movlw low table",
        "    addwf TBLPTRL, F, A",
        "    movlw high table",
        "    addwfc TBLPTRH, F, A",
        "    movlw upper table",
        "    addwfc TBLPTRU, F, A",
    ]
    for k in range(w):
        lines += ["    tblrd*+", f"    movff TABLAT, nxt{k}"]
    lines += ["    return", "", "    org 0x0800", "table:"]
    data = table.data
    row = w * table.bytes_per_step
    for k in range(table.frames):
        chunk = data[k * row:(k + 1) * row]
        lines.append("    db " + ", ".join(f"0x{b:02X}" for b in chunk) + f"  ; frame {k}")
    lines.append("    end")
    return lines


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


_COD_DATE = re.compile(rb"\d\d[A-Z][a-z]{2}\d\d")


def assemble(asm_text: str, stem: str) -> dict[str, bytes]:
    """``stem.hex`` and ``stem.cod`` assembled by gpasm (empty when gpasm is missing).

    The .cod file's build date and time are set to a fixed value so that the output is
    byte-identical on re-runs. Any gpasm warning or error is an error here.
    """
    import shutil
    import subprocess
    import tempfile
    from pathlib import Path

    gpasm = shutil.which("gpasm")
    if gpasm is None:
        return {}
    with tempfile.TemporaryDirectory() as tmp:
        src = Path(tmp) / f"{stem}.asm"
        src.write_text(asm_text)
        run = subprocess.run([gpasm, "-o", f"{stem}.hex", f"{stem}.asm"], cwd=tmp,
                             capture_output=True, text=True, timeout=120)
        said = (run.stdout + run.stderr).strip()
        if run.returncode != 0 or said:
            first = said.splitlines()[0] if said else f"exit {run.returncode}"
            raise HexaplanError(f"{stem}.asm: gpasm: {first}")
        cod = bytearray((Path(tmp) / f"{stem}.cod").read_bytes())
        m = _COD_DATE.search(bytes(cod[:512]))
        if m:
            cod[m.start():m.end()] = b"01Jan00"
            cod[m.end():m.end() + 2] = b"\x00\x00"      # the build time that follows
        return {f"{stem}.hex": (Path(tmp) / f"{stem}.hex").read_bytes(), f"{stem}.cod": bytes(cod)}


def hex_program_bytes(hex_bytes: bytes) -> int:
    """Program-memory bytes an Intel HEX file fills (configuration words excluded)."""
    upper = 0
    total = 0
    for line in hex_bytes.decode("ascii").split():
        count, addr, kind = int(line[1:3], 16), int(line[3:7], 16), int(line[7:9], 16)
        if kind == 4:
            upper = int(line[9:13], 16) << 16
        elif kind == 0 and upper + addr < 0x200000:
            total += count
    return total
