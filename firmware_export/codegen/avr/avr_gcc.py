"""avr-gcc, wrapped: build C and assembly for an AVR into ``.elf`` and ``.hex``, and size them."""

from __future__ import annotations

import shutil
import struct
import subprocess
import tempfile
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

from gaits.infra.errors import HexaplanError

__all__ = ["AvrBuild", "avr_build", "elf_sections", "FLAGS"]

#: The compiler's flags besides ``-mmcu``: sizes first, every warning an error here.
FLAGS = ("-Os", "-std=gnu99", "-Wall", "-Wextra", "-DF_CPU=16000000UL")


@dataclass(frozen=True)
class AvrBuild:
    """A built program.

    Attributes:
        files: ``<stem>.elf`` and ``<stem>.hex``.
        flash_bytes: program flash it fills (``.text`` and ``.data``'s initial values).
        ram_bytes: static RAM (``.data`` and ``.bss``).
    """

    files: Mapping[str, bytes]
    flash_bytes: int
    ram_bytes: int


def elf_sections(elf: bytes) -> dict[str, int]:
    """Section name -> size [bytes] of a 32-bit little-endian ELF file (an AVR program)."""
    if elf[:6] != b"\x7fELF\x01\x01":
        raise HexaplanError("not a 32-bit little-endian ELF file")
    shoff, = struct.unpack_from("<I", elf, 0x20)
    entsize, count, names = struct.unpack_from("<HHH", elf, 0x2E)
    heads = [struct.unpack_from("<IIIIII", elf, shoff + k * entsize) for k in range(count)]
    strings = heads[names][4]

    def name(at: int) -> str:
        end = elf.index(b"\0", strings + at)
        return elf[strings + at:end].decode("ascii")

    return {name(h[0]): h[5] for h in heads if h[0]}


def avr_build(sources: Mapping[str, str], stem: str, mcu: str) -> AvrBuild | None:
    """Build ``sources`` (file name -> text, ``.c`` and ``.S``) for ``mcu``.

    None when avr-gcc is not installed. The build runs in a fresh folder with relative
    file names, so the ELF is byte-identical on re-runs.

    Raises:
        HexaplanError: a compiler or linker message (any warning too).
    """
    gcc, objcopy = shutil.which("avr-gcc"), shutil.which("avr-objcopy")
    if gcc is None or objcopy is None:
        return None
    with tempfile.TemporaryDirectory() as tmp:
        for name, text in sources.items():
            (Path(tmp) / name).write_text(text)
        run = subprocess.run([gcc, f"-mmcu={mcu}", *FLAGS, "-o", f"{stem}.elf", *sources],
                             cwd=tmp, capture_output=True, text=True, timeout=600)
        said = (run.stdout + run.stderr).strip()
        if run.returncode != 0 or said:
            first = said.splitlines()[0] if said else f"exit {run.returncode}"
            raise HexaplanError(f"{stem}: avr-gcc: {first}")
        subprocess.run([objcopy, "-O", "ihex", "-R", ".eeprom", f"{stem}.elf", f"{stem}.hex"],
                       cwd=tmp, capture_output=True, timeout=120, check=True)
        files = {f"{stem}.elf": (Path(tmp) / f"{stem}.elf").read_bytes(),
                 f"{stem}.hex": (Path(tmp) / f"{stem}.hex").read_bytes()}
    sections = elf_sections(files[f"{stem}.elf"])
    data = sections.get(".data", 0)
    return AvrBuild(files, sections.get(".text", 0) + data, data + sections.get(".bss", 0))
