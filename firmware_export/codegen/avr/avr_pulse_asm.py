"""The AVR player's pulse window: cycle-counted AVR assembly (``pulse.S``).

Every frame the C side (:mod:`firmware_export.codegen.avr.avr_player_c`) builds a *stream* in
RAM: one byte per servo port for the rise (every servo pin high), then one record per
1 µs tick from the frame's shortest pulse to its longest, each the ports' values after
that tick's falls. ``hexaplan_pulse(stream, delay, ticks)`` runs with interrupts off:

1. it waits for Timer1's compare flag (OCF1A, every 320,000 cycles: the frame start);
2. the rise writes each port (``ld r0, X+`` then ``out`` or ``sts``);
3. a delay of ``delay`` iterations of 16 cycles;
4. ``ticks`` records written exactly like the rise, each iteration padded to 16 cycles
   (1 µs at 16 MHz).

Port ``k`` is written at the same offset within the rise and within every tick, so a pin
that falls in tick ``j`` is high for exactly ``16 (delay + 1 + j)`` cycles, whatever its
port: ``delay = first_us + s_min - 1`` makes a pulse of grid step ``s`` last
``first_us + s`` µs to the cycle. A tick's port writes must fit in 12 of its 16 cycles
(``sbiw`` and ``brne`` take the other 4): 3 a port in the I/O space, 4 a port written with
``sts``.

Cycle counts are the AVR instruction set manual's for the ATmega2560: ``ld X+`` 2,
``out`` 1, ``sts`` 2, ``sbiw`` 2, ``brne`` 2 taken and 1 not, ``nop`` 1, ``movw`` 1.
"""

from __future__ import annotations

from collections.abc import Sequence

from firmware_export.codegen.avr.avr_pins import OUT_PORTS

__all__ = ["TICK_CYCLES", "TICK_WRITE_CYCLES", "LEAD_TICKS", "PORT_ADDRESSES", "TIFR1_IO",
           "OCF1A_BIT", "port_write_cycles", "pulse_asm", "pulse_inline"]

#: Cycles a tick: 1 µs at 16 MHz.
TICK_CYCLES = 16
#: Cycles of a tick for the port writes (the loop's ``sbiw`` and ``brne`` take 4).
TICK_WRITE_CYCLES = 12
#: Ticks of the rise and the delay's tail before the delay's iterations count.
LEAD_TICKS = 1


def port_write_cycles(ports: Sequence[str]) -> int:
    """Cycles a tick spends writing ``ports``: ``ld`` (2) plus ``out`` (1) or ``sts`` (2)."""
    return sum(3 if p in OUT_PORTS else 4 for p in ports)


#: Data-space addresses of the ports' output registers (PORTA-G are also I/O addresses,
#: 0x20 lower), TIFR1's I/O address and OCF1A's bit: the ATmega2560's, as avr/io.h has
#: them (checked against it in tests/test_avr_player.py), for the sketch's inline copy.
PORT_ADDRESSES = {"A": 0x22, "B": 0x25, "C": 0x28, "D": 0x2B, "E": 0x2E, "F": 0x31, "G": 0x34,
                  "H": 0x102, "J": 0x105, "K": 0x108, "L": 0x10B}
TIFR1_IO = 0x16
OCF1A_BIT = 1


def _names(symbolic: bool) -> dict[str, str]:
    if symbolic:
        return {"tifr1": "_SFR_IO_ADDR(TIFR1)", "ocf1a": "OCF1A", "ocf1a_mask": "_BV(OCF1A)"}
    return {"tifr1": f"0x{TIFR1_IO:02x}", "ocf1a": str(OCF1A_BIT),
            "ocf1a_mask": f"0x{1 << OCF1A_BIT:02x}"}


def _write(port: str, symbolic: bool) -> list[str]:
    if port in OUT_PORTS:
        where = (f"_SFR_IO_ADDR(PORT{port})" if symbolic
                 else f"0x{PORT_ADDRESSES[port] - 0x20:02x}")
        store = f"    out {where}, r0"
    else:
        store = f"    sts {f'PORT{port}' if symbolic else f'0x{PORT_ADDRESSES[port]:03x}'}, r0"
    return ["    ld r0, X+", store]


def _nops(count: int, why: str) -> list[str]:
    return [f"    nop                    ; {why}"] * count


def _routine(ports: Sequence[str], symbolic: bool) -> list[str]:
    """``hexaplan_pulse``'s instructions, from its section to its ``.size``.

    Raises:
        ValueError: the ports' writes take more than :data:`TICK_WRITE_CYCLES` a tick.
    """
    write = port_write_cycles(ports)
    if write > TICK_WRITE_CYCLES or not ports:
        raise ValueError(f"ports {', '.join(ports)} take {write} cycles a tick; expected "
                         f"1 to {TICK_WRITE_CYCLES}")
    lead = LEAD_TICKS * TICK_CYCLES - write     # rise + these nops = one tick
    n = _names(symbolic)
    lines = [
        "    .section .text.hexaplan_pulse,\"ax\",@progbits",
        "    .global hexaplan_pulse",
        "    .type hexaplan_pulse, @function",
        "hexaplan_pulse:",
        "    movw r26, r24          ; X = the stream",
        "    movw r24, r22          ; the delay's iterations",
        f"    ldi r18, {n['ocf1a_mask']}",
        f"1:  sbis {n['tifr1']}, {n['ocf1a']}   ; the frame starts",
        "    rjmp 1b",
        f"    ; rise: {write} cycles",
    ]
    for port in ports:
        lines += _write(port, symbolic)
    lines += [
        "2:                         ; delay: 16 cycles an iteration, the last 15",
        *_nops(12, "delay"),
        "    sbiw r24, 1",
        "    brne 2b",
        "    movw r24, r20          ; the ticks",
        *_nops(lead, "rise + these = 16 (movw makes up for the last brne): tick 0 starts "
                     "16 (delay + 1) cycles after the rise"),
        "3:                         ; one tick: 16 cycles",
    ]
    for port in ports:
        lines += _write(port, symbolic)
    return [*lines,
            *_nops(TICK_WRITE_CYCLES - write, "tick padding"),
            "    sbiw r24, 1",
            "    brne 3b",
            f"    out {n['tifr1']}, r18   ; clear OCF1A for the next frame",
            "    ret",
            "    .size hexaplan_pulse, .-hexaplan_pulse"]


def pulse_asm(ports: Sequence[str], version: str = "") -> str:
    """``pulse.S``: ``hexaplan_pulse`` for a stream of ``ports`` (port letters, in order).

    Raises:
        ValueError: the ports' writes take more than :data:`TICK_WRITE_CYCLES` a tick.
    """
    return "\n".join([
        f"/* hexaplan {version}: the AVR player's pulse window (ATmega2560, 16 MHz). */",
        "/* Ports in stream order: " + ", ".join(f"PORT{p}" for p in ports) + ". */",
        "#include <avr/io.h>",
        "",
        "/* void hexaplan_pulse(const uint8_t *stream, uint16_t delay, uint16_t ticks);",
        " * r24:r25 stream, r22:r23 delay (>= 1), r20:r21 ticks (>= 1); interrupts off. */",
        *_routine(ports, True), ""])


def pulse_inline(ports: Sequence[str]) -> str:
    """The same routine as a naked C function with an ``asm`` body, for a one-file sketch.

    The addresses are numbers (:data:`PORT_ADDRESSES`); the compiler emits the label, and
    the body ends in ``ret``.
    """
    body = _routine(ports, False)[4:-1]
    quoted = [line.split(";")[0].rstrip().replace('"', '\\"') for line in body]
    return "\n".join([
        "/* the pulse window: pulse.S's instructions (see it for the cycle counts) */",
        "#ifdef __cplusplus",
        'extern "C"',
        "#endif",
        "__attribute__((naked, noinline, used))",
        "void hexaplan_pulse(const uint8_t *stream, uint16_t delay, uint16_t ticks)",
        "{                                /* basic asm only, as a naked function allows */",
        "    asm(",
        *[f'        "{q}\\n"' for q in quoted if q.strip()],
        "    );",
        "}", ""])
