"""Ctrl-C anywhere: one line, exit 130, no output folder half-written, no worker left.

The signal goes to the command's whole process group, as a terminal sends Ctrl-C, so its
worker processes get it too.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from conftest import EXAMPLES

LIBRARY = EXAMPLES / "library" / "moves.yaml"


def _processes_naming(marker: str) -> list[int]:
    out = []
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit():
            continue
        try:
            cmd = (entry / "cmdline").read_bytes()
        except OSError:
            continue
        if marker.encode() in cmd:
            out.append(int(entry.name))
    return out


@pytest.mark.parametrize(("command", "after_s"), [
    (["plan", str(LIBRARY), "--no-cache"], 0.4),           # importing numpy, casadi
    (["plan", str(LIBRARY), "--no-cache"], 2.5),           # planning, in two workers
    (["export", str(LIBRARY), "--no-cache", "--target", "ssc32"], 6.0),
    (["validate", str(LIBRARY)], 1.5),
])
def test_ctrl_c_is_one_line_and_exit_130(tmp_path, command, after_s):
    out = tmp_path / "interrupted-output"
    args = [*command, "-o", str(out)] if command[0] != "validate" else [*command, "--jobs",
                                                                         "2"]
    proc = subprocess.Popen([sys.executable, "-m", "firmware_export.cli.main", *args],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            start_new_session=True)
    time.sleep(after_s)
    if proc.poll() is not None:
        pytest.skip(f"{command[0]} finished before {after_s} s")
    os.killpg(proc.pid, signal.SIGINT)       # as a terminal sends it: the whole group
    _, err = proc.communicate(timeout=60)
    lines = err.strip().splitlines()
    assert proc.returncode == 130, err[-2000:]
    assert len(lines) == 1 and "interrupted" in lines[0], err[-2000:]
    assert not out.exists() and not list(tmp_path.glob(".*"))
    time.sleep(0.5)
    assert _processes_naming(str(out)) == [] or command[0] == "validate"
    assert not [p for p in _processes_naming(str(LIBRARY)) if p != os.getpid()]
