"""``hexaplan bench startup`` and ``bench watch``: whole processes, timed from outside.

``startup``: the wall time of CLI commands in a fresh interpreter against ``python -c
"import numpy, casadi"``, and against the import of what each command needs (its floor).
``watch``: from a saved change of the tripod spec to the new page of ``view --watch``.
"""

from __future__ import annotations

import time
from pathlib import Path

from firmware_export.bench.common import EXAMPLES, best_time, load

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


def bench_startup(lines: list[str], repeat: int = 5) -> None:
    """Whole-process wall time of CLI commands against ``python -c "import numpy, casadi"``.

    Each command runs ``repeat`` times in a fresh interpreter; the best run counts. The
    floors are the imports of the third-party modules the command cannot do without
    (toppra needs ``scipy.interpolate``; the spec models need pydantic).
    """
    import sys
    import tempfile

    tripod = str(EXAMPLES / "gaits" / "tripod.yaml")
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
        for _label, cmd in runs:  # warm the file cache and any bytecode cache
            _wall(cmd, 1)
        lines.append(f"start-up, whole process, best of {repeat} (baseline: the first):")
        base = None
        for label, cmd in runs:
            best = _wall(cmd, repeat)
            base = base or best
            lines.append(f"  {label:34s} {best * 1000:7.0f} ms  {best / base:5.2f}x")


def bench_watch(lines: list[str], rounds: int = 6) -> None:
    """``hexaplan view --watch``: from a saved change to the tripod spec to the new page.

    The latency is the page's modification time less the spec's (both from the file
    system), over ``rounds`` edits of the step height; the warm in-process plan of the
    same spec, measured in the same run, is the baseline.
    """
    import statistics
    import subprocess
    import sys
    import tempfile

    from planner.plan import plan_walk

    source = (EXAMPLES / "gaits" / "tripod.yaml").read_text().replace(
        "../robots/", str(EXAMPLES / "robots") + "/")
    plan_walk(load(EXAMPLES / "gaits" / "tripod.yaml"))
    t_plan, _ = best_time(lambda: plan_walk(load(EXAMPLES / "gaits" / "tripod.yaml")), 3)
    with tempfile.TemporaryDirectory() as tmp:
        spec, page = Path(tmp) / "tripod.yaml", Path(tmp) / "out" / "view.html"
        spec.write_text(source)
        proc = subprocess.Popen([sys.executable, "-m", "firmware_export.cli.main", "view",
                                 str(spec),
                                 "-o", str(page.parent), "--watch"], stdout=subprocess.PIPE,
                                text=True)
        try:
            if proc.stdout is None:  # pragma: no cover - asked for a pipe
                raise RuntimeError("view --watch: no output pipe")
            for line in proc.stdout:
                if line.startswith("watching"):
                    break
            latency = []
            for k in range(rounds):
                before = page.stat().st_mtime_ns
                spec.write_text(source.replace("step_height_mm: 30.0",
                                               f"step_height_mm: {30.0 + (k % 2) + 1:.1f}"))
                changed = spec.stat().st_mtime_ns
                deadline = time.perf_counter() + 20.0
                while page.stat().st_mtime_ns == before and time.perf_counter() < deadline:
                    time.sleep(0.002)
                latency.append((page.stat().st_mtime_ns - changed) / 1e9)
                time.sleep(0.2)
        finally:
            proc.terminate()
            proc.wait(timeout=10)
    lines.append(f"view --watch, tripod (baseline: its warm plan, {t_plan * 1000:.0f} ms):")
    lines.append(f"  saved change -> new view.html over {rounds} edits: min "
                 f"{min(latency) * 1000:.0f} ms, median {statistics.median(latency) * 1000:.0f}"
                 f" ms, max {max(latency) * 1000:.0f} ms "
                 f"({statistics.median(latency) / t_plan:.2f}x the plan)")


