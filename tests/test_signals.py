"""Ctrl-C anywhere: one line, exit 130, no output folder half-written, no worker left.

The signal goes to the command's whole process group, as a terminal sends Ctrl-C, so its
worker processes get it too. The command starts with Ctrl-C at its default action, as a
terminal's foreground job does: a job started in the background by a shell without job control
(as CI may run the suite) inherits SIGINT ignored, and a command that inherits it ignored keeps
ignoring it, as POSIX programs do.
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

#: Each of these tests takes over a second (left out by make test-fast).
pytestmark = pytest.mark.slow


def _sigint_default() -> None:
    """In the child before exec: Ctrl-C acts, whatever the test runner inherited."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)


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


@pytest.fixture(scope="module")
def big_library(tmp_path_factory):
    """30 tripod walks in a ring of transitions: seconds of work for every stage."""
    from firmware_export.bench.bench_scale import generated_library

    path = tmp_path_factory.mktemp("big") / "big.yaml"
    path.write_text(generated_library(30, (EXAMPLES / "robots" / "paper-hexapod.yaml")
                                      .resolve()))
    return path


@pytest.mark.parametrize(("command", "after_s"), [
    (["plan", "LIB", "--no-cache"], 0.8),                  # importing numpy, casadi
    (["plan", "LIB", "--no-cache"], 3.0),                  # planning, in two workers
    (["export", "LIB", "--no-cache", "--target", "ssc32"], 6.0),
    (["validate", "LIB"], 1.0),
])
def test_ctrl_c_is_one_line_and_exit_130(tmp_path, big_library, command, after_s):
    command = [str(big_library) if c == "LIB" else c for c in command]
    out = tmp_path / "interrupted-output"
    args = [*command, "-o", str(out)] if command[0] != "validate" else [*command, "--jobs",
                                                                         "2"]
    proc = subprocess.Popen([sys.executable, "-m", "firmware_export.cli.main", *args],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            start_new_session=True, preexec_fn=_sigint_default)
    time.sleep(after_s)
    assert proc.poll() is None, f"{command[0]} finished before {after_s} s: nothing to interrupt"
    os.killpg(proc.pid, signal.SIGINT)       # as a terminal sends it: the whole group
    _, err = proc.communicate(timeout=60)
    lines = err.strip().splitlines()
    assert proc.returncode == 130, err[-2000:]
    assert len(lines) == 1 and "interrupted" in lines[0], err[-2000:]
    assert not out.exists() and not list(tmp_path.glob(".*"))
    time.sleep(0.5)
    assert _processes_naming(str(out)) == [] or command[0] == "validate"
    assert not [p for p in _processes_naming(str(big_library)) if p != os.getpid()]


FAKE_EXTENSION = """
import importlib, os, signal, sys, time
cli_main = importlib.import_module("firmware_export.cli.main")

def interrupted_while_an_extension_initialises(name, args):
    try:                        # as a C extension's module init turns a Ctrl-C into its error
        os.kill(os.getpid(), signal.SIGINT)
        time.sleep(5)
    except KeyboardInterrupt:
        raise ImportError("initialization failed") from None
    return 0

cli_main.run_command = interrupted_while_an_extension_initialises
sys.exit(cli_main.main(["validate", sys.argv[1]]))
"""


def test_a_ctrl_c_that_becomes_another_error_is_still_the_interruption():
    """Seen under load: a Ctrl-C while scipy's HiGHS initialised came out as its
    ImportError, a traceback and exit 1."""
    proc = subprocess.run([sys.executable, "-c", FAKE_EXTENSION,
                           str(EXAMPLES / "gaits" / "tripod.yaml")], capture_output=True,
                          text=True, timeout=60, preexec_fn=_sigint_default)
    assert proc.returncode == 130, proc.stderr
    assert proc.stderr.strip().splitlines() == ["hexaplan: interrupted (nothing half-written)"]
