"""``hexaplan bench --smoke``: every benchmark completes on its smallest inputs.

Only that it runs to the end and reports each of its figures with a ratio to its
in-run baseline; never its timings (speed lives in ``hexaplan bench``, not in tests).
"""

from __future__ import annotations

import re
import subprocess
import sys

import pytest

from firmware_export.bench.runner import BENCHMARKS

#: Each of these tests takes over a second (left out by make test-fast).
pytestmark = pytest.mark.slow

#: A line each benchmark's report must hold (its figures, each with a ratio).
HEADS = {"ik": r"IK, bundled robot, random .*\n  analytic one branch .* 1\.00x",
         "plan": r"plan, tripod example .*\n +1 cycles: .*x the 1-cycle plan",
         "rounding": r"rounding, tripod example .*\n  nearest .*x nearest",
         "library": r"library, moves\.yaml .*\n(.|\n)*re-plan after one move's edit",
         "scale": r"library scale, generated(.|\n)*k =  2, 2 copies of the ring",
         "startup": r"start-up, whole process(.|\n)*hexaplan export tripod +\d+ ms +\d",
         "watch": r"view --watch, the example library(.|\n)*saved change -> new view.html",
         "play": r"play \(SSC-32 emulator on a pty, tripod x 1 cycles",
         "tune": r"tune: a candidate from the planning cache: .*x planning it",
         "compression": r"compression, the example library(.|\n)*pic18-player: \d+ bytes all "
                        r"in against \d+ raw \(0\.\d+x(.|\n)*PIC18 decoder: worst frame",
         "drive": r"drive, the bundled drive library(.|\n)*plan-ahead, 1 new commands(.|\n)*"
                  r"latency, \d+ command changes(.|\n)*coverage: (.|\n)*cold export, (.|\n)*"
                  r"= \d+\.\d+x planning it cold"}


def test_every_benchmark_has_a_smoke_check():
    assert set(HEADS) == set(BENCHMARKS)


@pytest.mark.slow
@pytest.mark.parametrize("name", list(BENCHMARKS))
def test_each_benchmark_completes_at_its_smallest(name, tmp_path):
    r = subprocess.run([sys.executable, "-m", "firmware_export.cli.main", "bench", name,
                        "--smoke"], capture_output=True, text=True, timeout=600,
                       cwd=tmp_path)
    assert r.returncode == 0, r.stderr[-2000:]
    assert re.search(HEADS[name], r.stdout), r.stdout[-2000:]
    assert "Traceback" not in r.stderr
