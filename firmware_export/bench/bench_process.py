"""``hexaplan bench startup`` and ``bench watch``: whole processes, timed from outside.

``startup``: the wall time of CLI commands in a fresh interpreter against ``python -c
"import numpy, casadi"``, and against the import of what each command needs (its floor).
``watch``: from a saved change of the tripod spec to the new page of ``view --watch``.
"""

from __future__ import annotations

import time
from pathlib import Path

from firmware_export.bench.common import EXAMPLES, FULL, Size, best_time, example_text, load

__all__ = ["bench_startup", "bench_watch"]


#: What each command's dependencies cost to import (as hexaplan imports them), its floor.
FLOORS = {
    "validate": "import numpy, yaml; from pydantic import BaseModel, Field",
    "plan": "import numpy, yaml, casadi, scipy.interpolate; from pydantic import BaseModel",
}


def _wall(cmd: list[str], repeat: int) -> float:
    """Best wall time of ``repeat`` runs of ``cmd`` [s].

    Python's bytecode cache is on, as for a user: ``PYTHONDONTWRITEBYTECODE`` is dropped,
    so the baseline and hexaplan both load compiled bytecode after the first run.
    """
    import os
    import subprocess

    env = {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"}
    best = float("inf")
    for _ in range(repeat):
        t0 = time.perf_counter()
        subprocess.run(cmd, check=True, capture_output=True, env=env)
        best = min(best, time.perf_counter() - t0)
    return best


def bench_startup(lines: list[str], size: Size = FULL) -> None:
    """Whole-process wall time of CLI commands against ``python -c "import numpy, casadi"``.

    Each command runs ``repeat`` times in a fresh interpreter; the best run counts. The
    floors are the imports of the third-party modules the command cannot do without
    (toppra needs ``scipy.interpolate``; the spec models need pydantic).
    """
    import sys
    import tempfile

    tripod = str(EXAMPLES / "gaits" / "tripod.yaml")
    repeat = size.n(5, 1)
    py = sys.executable
    cli = [py, "-m", "firmware_export.cli.main"]
    with tempfile.TemporaryDirectory() as tmp:
        runs = [("python -c 'import numpy, casadi'", [py, "-c", "import numpy, casadi"]),
                ("hexaplan --help", [*cli, "--help"]),
                ("floor of validate (its imports)", [py, "-c", FLOORS["validate"]]),
                ("hexaplan validate tripod", [*cli, "validate", tripod]),
                ("floor of plan, export (imports)", [py, "-c", FLOORS["plan"]]),
                ("hexaplan plan tripod", [*cli, "plan", tripod, "-o", f"{tmp}/plan"]),
                ("hexaplan export tripod", [*cli, "export", tripod, "-o", f"{tmp}/export"])]
        for _label, cmd in runs[:size.n(len(runs), 0)]:  # warm the file and bytecode caches
            _wall(cmd, 1)
        lines.append(f"start-up, whole process, best of {repeat} (baseline: the first):")
        base = None
        for label, cmd in runs:
            best = _wall(cmd, repeat)
            base = base or best
            lines.append(f"  {label:34s} {best * 1000:7.0f} ms  {best / base:5.2f}x")


def _watch_latency(source: str, name: str, edits: list[tuple[str, str]], env: dict[str, str]
                   ) -> list[float]:
    """Seconds from each saved edit of ``source`` to the rewritten page of ``view --watch``.

    Each edit is a (old, new) replacement of the original text; the latency is the page's
    modification time less the file's (both from the file system).
    """
    import subprocess
    import sys
    import tempfile

    with tempfile.TemporaryDirectory() as tmp:
        spec, page = Path(tmp) / name, Path(tmp) / "out" / "view.html"
        spec.write_text(source)
        proc = subprocess.Popen([sys.executable, "-m", "firmware_export.cli.main", "view",
                                 str(spec), "-o", str(page.parent), "--watch", "--quiet"],
                                stdout=subprocess.PIPE, text=True, env=env)
        try:
            if proc.stdout is None:  # pragma: no cover - asked for a pipe
                raise RuntimeError("view --watch: no output pipe")
            for line in proc.stdout:
                if line.startswith("watching"):
                    break
            latency = []
            for old, new in edits:
                before = page.stat().st_mtime_ns
                spec.write_text(source.replace(old, new))
                changed = spec.stat().st_mtime_ns
                deadline = time.perf_counter() + 60.0
                while page.stat().st_mtime_ns == before and time.perf_counter() < deadline:
                    time.sleep(0.002)
                latency.append((page.stat().st_mtime_ns - changed) / 1e9)
                time.sleep(0.3)
        finally:
            proc.terminate()
            proc.wait(timeout=10)
    return latency


def bench_watch(lines: list[str], size: Size = FULL) -> None:
    """``hexaplan view --watch``: from a saved change to the new page.

    The tripod, over ``rounds`` edits of the step height, against its warm in-process plan
    measured in the same run; and the example library, over ``rounds`` edits of one move
    (slow_forward's cycle time), with a cache folder of its own that the first page
    filled, against the library's cold in-process plan (target: 1.5 s).
    """
    import os
    import statistics
    import tempfile

    from gaits.library.library_file import load_library
    from planner.library.library_paths import library_paths
    from planner.library.library_plan import time_library
    from planner.plan import plan_walk

    def figures(latency: list[float], base: float, what: str) -> str:
        return (f"  saved change -> new view.html over {len(latency)} edits: min "
                f"{min(latency) * 1000:.0f} ms, median {statistics.median(latency) * 1000:.0f}"
                f" ms, max {max(latency) * 1000:.0f} ms "
                f"({statistics.median(latency) / base:.2f}x {what})")

    rounds = size.n(6, 1)
    tripod = example_text(EXAMPLES / "gaits" / "tripod.yaml")
    plan_walk(load(EXAMPLES / "gaits" / "tripod.yaml"))
    t_plan, _ = best_time(lambda: plan_walk(load(EXAMPLES / "gaits" / "tripod.yaml")),
                          size.n(3, 1))
    edits = [("step_height_mm: 30.0", f"step_height_mm: {30.0 + (k % 2) + 1:.1f}")
             for k in range(rounds)]
    latency = _watch_latency(tripod, "tripod.yaml", edits, dict(os.environ))
    lines.append(f"view --watch, tripod (baseline: its warm plan, {t_plan * 1000:.0f} ms):")
    lines.append(figures(latency, t_plan, "the plan"))
    library = example_text(EXAMPLES / "library" / "moves.yaml")
    t0 = time.perf_counter()
    time_library(library_paths(load_library(EXAMPLES / "library" / "moves.yaml")))
    t_lib = time.perf_counter() - t0
    edits = [("cycle: {time_s: 1.6}", f"cycle: {{time_s: {1.6 + 0.1 * (k + 1):.1f}}}")
             for k in range(rounds)]
    with tempfile.TemporaryDirectory() as cache:
        latency = _watch_latency(library, "moves.yaml", edits,
                                 dict(os.environ, XDG_CACHE_HOME=cache))
    lines.append(f"view --watch, the example library, one move edited, cached (baseline: its "
                 f"cold plan, {t_lib * 1000:.0f} ms; target 1.5 s):")
    lines.append(figures(latency, t_lib, "the cold plan"))


