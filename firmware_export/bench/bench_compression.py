"""``hexaplan bench compression``: the players' compressed tables against raw, in one run.

For the example library exported for each library player (the PIC18's 256-step grid, the
Mega's 1 µs grid, the Uno's PCA9685 counts): the table's flash all in (keyframes, segment
rows and tree) against the same frames raw, its bytes a frame, and its ratio to the
export's own Δ² entropy (the order-0 entropy of its second differences: no code of one
symbol at a time does better); the compression's time against the export's (measured in
the same run); the PIC18 decoder's worst frame in cycles against its budget. Then every
pair of the library (``pairs: all``) for the PIC18: whether it fits beside the player.
"""

from __future__ import annotations

import re
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np

from firmware_export.bench.common import EXAMPLES, FULL, Size, example_text

__all__ = ["bench_compression"]

PLAYERS = ("pic18-player", "avr-player", "pca9685-player")


def _export(path: Path, target: str, compress: bool) -> tuple[float, Any]:
    from firmware_export.library_export import export_library
    from gaits.library.library_file import load_library
    from planner.library.library_paths import library_paths
    from planner.library.library_plan import time_library

    plan = time_library(library_paths(load_library(path)))
    t0 = time.perf_counter()
    export = export_library(plan, (target,), compress=compress)
    return time.perf_counter() - t0, export


def _library(tmp: Path, size: Size, all_pairs: bool) -> Path:
    text = example_text(EXAMPLES / "library" / "moves.yaml")
    if all_pairs:
        text = re.sub(r"\n  pairs:\n(    - \[.*\]\n)+", "\n  pairs: all\n", text)
    if size.smoke:
        import yaml

        data = yaml.safe_load(text)
        data["moves"] = {m: data["moves"][m] for m in ("forward", "turn_left")}
        data["transitions"]["pairs"] = [["forward", "turn_left"]]
        data.pop("sequences", None)
        data["commands"] = {}
        text = yaml.safe_dump(data, sort_keys=False)
    path = tmp / ("all.yaml" if all_pairs else "moves.yaml")
    path.write_text(text)
    return path


def bench_compression(lines: list[str], size: Size = FULL) -> None:
    """Compressed against raw for each library player; every pair on the PIC18."""
    from firmware_export.codegen.pic18.pic18_decoder_asm import BUDGET_CYCLES, decode_cycles
    from firmware_export.compression import compress, read_hxz

    with tempfile.TemporaryDirectory() as tmp:
        lib = _library(Path(tmp), size, False)
        lines.append("compression, the example library (HXZ1: keyframes and Huffman-coded "
                     "second differences; docs/compressed-tables.md):")
        for target in PLAYERS:
            from firmware_export.errors import FlashBudgetError

            packed_s, packed = _export(lib, target, True)
            try:
                raw_s, raw = _export(lib, target, False)
                raw_said = (f"raw {raw.manifest['memory'][target]['table_bytes']}, "
                            f"exported in {raw_s:.2f} s")
            except FlashBudgetError as err:
                raw_said = (f"raw refused: {err.table_bytes} bytes against "
                            f"{err.budget_bytes}")
            fig = packed.manifest["player"]["table"]
            if fig["format"] != "hxz1":
                lines.append(f"  {target}: raw ({fig['reason']})")
                continue
            segments, hxz = read_hxz(packed.files[fig["file"]])
            steps = np.vstack(segments)
            firsts = np.cumsum([0] + [len(s) for s in segments])
            rows = [(int(a), len(s)) for a, s in zip(firsts, segments, strict=False)]
            t0 = time.perf_counter()
            again = compress(steps, rows, hxz.value_bytes)
            squeeze_s = time.perf_counter() - t0
            same = "the same bytes" if again.hxz() == packed.files[fig["file"]] else \
                "NOT the same bytes"
            mem = packed.manifest["memory"][target]
            lines.append(
                f"  {target}: {fig['bytes']} bytes all in against {fig['raw_bytes']} raw "
                f"({fig['ratio_to_raw']:.3f}x; target 0.3x), {fig['bytes_per_frame']:.2f} "
                f"bytes a frame, {fig['ratio_to_entropy']:.3f}x the export's Δ² entropy "
                f"({fig['entropy_bytes_per_frame']:.2f} bytes a frame; target 1.15x); "
                f"program {mem['table_bytes']} of {mem['capacity_bytes']} bytes "
                f"({raw_said}); compressing {squeeze_s * 1000:.0f} ms, "
                f"{squeeze_s / packed_s:.3f}x the export ({packed_s:.2f} s); {same} "
                "again")
            if target == "pic18-player":
                worst = decode_cycles(fig["worst_frame_bits"])
                lines.append(f"    PIC18 decoder: worst frame {fig['worst_frame_bits']} bits, "
                             f"{worst} cycles against a budget of {BUDGET_CYCLES} "
                             f"({BUDGET_CYCLES / worst:.0f}x margin)")
        if size.smoke:
            return
        every = _library(Path(tmp), size, True)
        took, export = _export(every, "pic18-player", True)
        fig = export.manifest["player"]["table"]
        mem = export.manifest["memory"]["pic18-player"]
        lines.append(f"  every pair on the PIC18: {export.table.frames} frames, "
                     f"{export.table.frames * 18} bytes raw "
                     f"({export.table.frames * 18 / 65536:.2f}x the chip), compressed "
                     f"{fig['bytes']} bytes ({fig['ratio_to_raw']:.3f}x, "
                     f"{fig['ratio_to_entropy']:.3f}x its entropy); program "
                     f"{mem['table_bytes']} of 65536 bytes; exported in {took:.1f} s")
