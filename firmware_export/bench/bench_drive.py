"""``hexaplan bench drive``: driving's figures, each against a baseline of the same run.

- **Plan-ahead**: continuous mode's switches (the bundled drive library, from its forward
  walk to commands between its moves), each planned at the bank's share as exported (as
  ``drive`` plans them), exported for the SSC-32, verified and read back in this process
  on one core with a cold planning cache, against the cycle (target: half a cycle), and
  the same switch asked again (the disk cache).
- **Latency**: a scripted drive (``examples/drive/commands.csv`` with commands between
  the bank's moves) into the SSC-32 emulator, as a user runs it; frames from each
  command's change to the first frame of its motion, median and worst, in frames and
  cycles; the pacing's worst lateness.
- **Coverage**: of the commands the envelope allows up to the bank's ``top``, on a grid
  of every degree and every 5 % of the speed there, the share a bank move serves within
  10 % of the speed and 10 deg, and the share continuous mode plans (every one).
- **Cold export**: a bank of 8 headings x 2 speeds plus turns, exported for the AVR
  player with a cold cache (target: 90 s), against planning it.
"""

from __future__ import annotations

import os
import re
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

from firmware_export.bench.common import EXAMPLES, FULL, Size, cold_cache, example_text
from firmware_export.bench.emulators import Ssc32Emulator

__all__ = ["bench_drive"]

#: Commands between the bank's moves, from its forward walk: (heading deg, mm/s).
COMMANDS = ((37, 93), (10, 120), (60, 100), (100, 90), (200, 110), (300, 70), (20, 60),
            (330, 110))


def _cold(tmp: Path) -> dict[str, str]:
    """The environment of a run with its own, empty planning cache."""
    folder = tmp / f"cache-{time.monotonic_ns()}"
    return {**os.environ, "HEXAPLAN_CACHE_DIR": str(folder)}


def _cycle_s(library: Path) -> float:
    """The bank's forward walk's cycle [s]."""
    from gaits.library.library_file import load_library
    from planner.library.drive_bank import with_bank
    from planner.library.library_paths import library_robot

    lib = load_library(library)
    return float(with_bank(lib, library_robot(lib)).moves["drive_000_1"].cycle_time_s or 0.0)


def _plan_ahead(lines: list[str], size: Size, library: Path, tmp: Path) -> None:
    from firmware_export.library_export import export_library
    from firmware_export.live.plan_ahead import _warm, plan_switch
    from gaits.library.library_file import load_library
    from planner.library.drive_bank import with_bank
    from planner.library.library_paths import library_paths, library_robot
    from planner.library.library_plan import time_library

    with cold_cache(Path(_cold(tmp)["HEXAPLAN_CACHE_DIR"])):
        lib = load_library(library)
        robot = library_robot(lib)
        plan = time_library(library_paths(with_bank(lib, robot)))     # fills the cache
        # the share ``drive`` plans its switches with: the bank's as exported (its rounding
        # may re-time it lower than planned)
        share = float(export_library(plan, ("ssc32",)).manifest["acceleration_share"])
        cycle = _cycle_s(library)
        _warm(str(library), "ssc32")
        times, again = [], []
        for h, v in COMMANDS[:size.n(len(COMMANDS), 1)]:
            sw = plan_switch(str(library), "drive_000_1", f"go_{h:03d}_{v}", share, "ssc32")
            if sw.show is None:
                lines.append(f"  go_{h:03d}_{v}: refused: {sw.reason}")
                continue
            times.append(sw.seconds)
            t0 = time.perf_counter()
            plan_switch(str(library), "drive_000_1", f"go_{h:03d}_{v}", share, "ssc32")
            again.append(time.perf_counter() - t0)
    if not times:
        lines.append("  plan-ahead: no switch planned")
        return
    med, worst = statistics.median(times), max(times)
    lines.append(f"  plan-ahead, {len(times)} new commands from drive_000_1 (one core, cold "
                 f"cache): median {med:.2f} s, worst {worst:.2f} s = {med / cycle:.2f}x / "
                 f"{worst / cycle:.2f}x the {cycle:g} s cycle (target 0.50x); again, from "
                 "the disk cache "
                 f"{statistics.median(again):.2f} s = {statistics.median(again) / med:.2f}x")


def _latency(lines: list[str], size: Size, library: Path, tmp: Path) -> None:
    rows = ("t_s,vx_mm_s,vy_mm_s,yaw_deg_s\n0,100,0,0\n7,56.57,56.57,0\n14,0,0,20\n"
            "21,74.27,55.97,0\n28,0,0,0\n33,0,0,0\n") if not size.smoke else \
        "t_s,vx_mm_s,vy_mm_s,yaw_deg_s\n0,0,0,20\n5,0,0,0\n8,0,0,0\n"
    cmds = tmp / "commands.csv"
    cmds.write_text(rows)
    with Ssc32Emulator() as emu:
        r = subprocess.run([sys.executable, "-m", "firmware_export.cli.main", "drive",
                            str(library), "--port", emu.port, "--target", "ssc32",
                            "--input", str(cmds)], capture_output=True, text=True,
                           timeout=600, env=_cold(tmp))
    if r.returncode != 0:
        lines.append(f"  latency: drive failed: {r.stderr.strip()[-300:]}")
        return
    got = [int(m.group(1)) for m in re.finditer(r"latency (\d+) frames", r.stdout)]
    cycle = _cycle_s(library)
    late = re.search(r"worst lateness ([\d.]+) ms", r.stdout)
    if got:
        med = statistics.median(got)
        lines.append(f"  latency, {len(got)} command changes (SSC-32 emulator, cold cache): "
                     f"median {med:g} frames ({med * 0.02 / cycle:.2f} cycles), worst "
                     f"{max(got)} frames ({max(got) * 0.02 / cycle:.2f} cycles); pacing's "
                     f"worst lateness {late.group(1) if late else '?'} ms")


def _coverage(lines: list[str], library: Path) -> None:
    from gaits.library.library_file import load_library
    from planner.library.drive_bank import walk_entry, with_bank
    from planner.library.library_paths import library_robot
    from planner.speed_envelope import read_envelope

    lib = load_library(library)
    robot = library_robot(lib)
    banked = with_bank(lib, robot)
    bank = banked.bank
    if bank is None or lib.envelope_path is None:   # pragma: no cover - a drive library
        return
    env = read_envelope(lib.envelope_path, robot)
    walks = [m for m in bank.moves if m.heading_deg is not None]
    served = total = 0
    for h in range(360):
        top = bank.spec.top_walk * float(walk_entry(env, float(h)).speed or 0.0)
        for k in range(1, 21):
            v = top * k / 20
            total += 1
            served += any(abs((h - m.heading_deg + 180) % 360 - 180) <= 10.0 and
                          abs(m.speed_mm_s - v) <= 0.1 * v for m in walks
                          if m.heading_deg is not None)
    lines.append(f"  coverage: of {total} walk commands up to {bank.spec.top_walk:g} of the "
                 f"envelope, a bank move serves {served / total:.0%} within 10 % and 10 deg "
                 f"(bank: {len(walks)} walks); continuous mode plans each of them")


def _cold_export(lines: list[str], size: Size, tmp: Path) -> None:
    text = example_text(EXAMPLES / "library" / "drive.yaml")
    bank = "  headings: 8\n  speeds: [0.3, 0.5]\n" if not size.smoke else \
        "  headings: 4\n  speeds: [0.5]\n"
    text = re.sub(r"  headings: \d+\n  speeds: \[.*\]\n", bank, text)
    path = tmp / "bank.yaml"
    path.write_text(text)
    env = _cold(tmp)
    t0 = time.perf_counter()
    plan = subprocess.run([sys.executable, "-m", "firmware_export.cli.main", "plan", str(path),
                           "-o", str(tmp / "plan"), "--quiet"], capture_output=True,
                          text=True, env=env)
    planned = time.perf_counter() - t0
    t0 = time.perf_counter()
    env = _cold(tmp)
    r = subprocess.run([sys.executable, "-m", "firmware_export.cli.main", "export", str(path),
                        "-o", str(tmp / "avr"), "--target", "avr-player", "--quiet"],
                       capture_output=True, text=True, env=env)
    took = time.perf_counter() - t0
    if r.returncode != 0 or plan.returncode != 0:
        lines.append(f"  cold export: failed: {(r.stderr or plan.stderr).strip()[-300:]}")
        return
    import json

    m: dict[str, Any] = json.loads((tmp / "avr" / "manifest.json").read_text())
    table = (m.get("player") or {}).get("table") or {}
    lines.append(f"  cold export, {bank.strip().replace(chr(10), ',')} + turns for the AVR "
                 f"player: {len(m['segments'])} segments, {m['frames']} frames, "
                 f"{table.get('bytes', '?')} bytes of flash: {took:.1f} s (target 90 s) = "
                 f"{took / planned:.2f}x planning it cold ({planned:.1f} s)")


def bench_drive(lines: list[str], size: Size = FULL) -> None:
    """Plan-ahead, latency, coverage and a bank's cold export (see the module)."""
    lines.append("drive, the bundled drive library (examples/library/drive.yaml)")
    with tempfile.TemporaryDirectory() as folder:
        tmp = Path(folder)
        library = tmp / "drive.yaml"
        library.write_text(example_text(EXAMPLES / "library" / "drive.yaml"))
        _plan_ahead(lines, size, library, tmp)
        _latency(lines, size, library, tmp)
        _coverage(lines, library)
        _cold_export(lines, size, tmp)
