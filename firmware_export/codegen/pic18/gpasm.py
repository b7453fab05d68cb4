"""gpasm, wrapped: assemble a program to .hex and .cod, and size an Intel HEX file."""

from __future__ import annotations

import re
import shutil
import subprocess
import tempfile
from pathlib import Path

from gaits.infra.errors import HexaplanError

__all__ = ["assemble", "hex_program_bytes"]


_COD_DATE = re.compile(rb"\d\d[A-Z][a-z]{2}\d\d")


def assemble(asm_text: str, stem: str) -> dict[str, bytes]:
    """``stem.hex`` and ``stem.cod`` assembled by gpasm (empty when gpasm is missing).

    The .cod file's build date and time are set to a fixed value so that the output is
    byte-identical on re-runs. Any gpasm warning or error is an error here.
    """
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


def hex_program_bytes(hex_bytes: bytes, below: int = 0x200000) -> int:
    """Program-memory bytes an Intel HEX file fills below address ``below``.

    Configuration words are not counted.
    """
    upper = 0
    total = 0
    for line in hex_bytes.decode("ascii").split():
        count, addr, kind = int(line[1:3], 16), int(line[3:7], 16), int(line[7:9], 16)
        if kind == 4:
            upper = int(line[9:13], 16) << 16
        elif kind == 0 and upper + addr < min(below, 0x200000):
            total += min(count, below - upper - addr)
    return total
