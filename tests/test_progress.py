"""Progress on stderr: counted with an ETA on a terminal by default, nothing into a pipe,
``--progress`` and ``--quiet`` overriding."""

from __future__ import annotations

import io
import os
import select
import subprocess
import sys

import pytest
from conftest import EXAMPLES

from gaits.infra.progress import Progress, counter

LIBRARY = EXAMPLES / "library" / "moves.yaml"


class _Tty(io.StringIO):
    def isatty(self) -> bool:
        return True


def test_a_count_gives_done_of_total_and_the_time_left():
    """Four items, one a second: after 1, 3 s left (1 s an item x 3); after 2, 2 s."""
    now = iter([0.0, 1.0, 2.0, 3.0, 4.0])
    out = io.StringIO()
    tick = Progress(True, out, clock=lambda: next(now)).count("transitions", 4)
    for _ in range(4):
        tick()
    assert out.getvalue().splitlines() == [
        "hexaplan: transitions: 1/4, ETA 3.0 s", "hexaplan: transitions: 2/4, ETA 2.0 s",
        "hexaplan: transitions: 3/4, ETA 1.0 s", "hexaplan: transitions: 4/4 in 4.0 s"]


def test_on_a_terminal_the_count_rewrites_one_line():
    now = iter([0.0, 0.5, 1.0])
    out = _Tty()
    p = Progress(True, out, clock=lambda: next(now))
    tick = p.count("moves", 2)
    tick()
    p("a stage")                       # ends the open count line first
    tick()
    assert out.getvalue() == ("\rhexaplan: moves: 1/2, ETA 0.5 s\x1b[K\nhexaplan: a stage\n"
                              "\rhexaplan: moves: 2/2 in 1.0 s\x1b[K\n")


def test_disabled_or_a_plain_callable_says_nothing():
    out = _Tty()
    Progress(False, out).count("x", 3)()
    Progress(False, out)("stage")
    assert out.getvalue() == ""
    said = []
    counter(said.append, "x", 3)()      # not a Progress: silent
    assert said == []


def _export(tmp_path, stderr_tty: bool, *flags: str) -> str:
    cmd = [sys.executable, "-m", "firmware_export.cli.main", "export", str(LIBRARY), "-o",
           str(tmp_path / f"out{len(list(tmp_path.iterdir()))}"), "--target", "ssc32", *flags]
    if not stderr_tty:
        r = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
        assert r.returncode == 0, r.stderr
        return r.stderr
    master, slave = os.openpty()
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=slave)
    os.close(slave)
    got = b""
    while True:
        ready, _, _ = select.select([master], [], [], 300)
        if not ready:
            break
        try:
            chunk = os.read(master, 65536)
        except OSError:               # the child closed the terminal
            break
        if not chunk:
            break
        got += chunk
    assert proc.wait(timeout=300) == 0
    os.close(master)
    return got.decode()


@pytest.mark.slow
def test_an_export_shows_progress_on_a_terminal_and_none_into_a_pipe(tmp_path):
    shown = _export(tmp_path, True)
    assert "hexaplan: transitions: layout and IK: 10/10 in" in shown, shown
    assert "hexaplan: transitions: timing (toppra): 10/10 in" in shown
    assert "hexaplan: moves: foot paths and IK: 1/9, ETA" in shown
    assert "rounding (limits, 4.6875 us grid)" in shown
    assert _export(tmp_path, False) == ""
    assert _export(tmp_path, True, "--quiet") == ""
    piped = _export(tmp_path, False, "--progress")
    assert "hexaplan: transitions: timing (toppra): 10/10 in" in piped
    assert "\r" not in piped and "\x1b" not in piped


def test_a_long_count_is_drawn_a_tenth_at_a_time_into_a_pipe_and_throttled_on_a_terminal():
    out = io.StringIO()
    tick = Progress(True, out, clock=lambda: 1.0).count("frames", 100)
    for _ in range(100):
        tick()
    lines = out.getvalue().splitlines()
    assert [int(line.split(": ")[2].split("/")[0]) for line in lines] == list(range(10, 101, 10))
    tty = _Tty()
    tick = Progress(True, tty, clock=lambda: 1.0).count("frames", 100)
    for _ in range(100):
        tick()                      # no time passes: only the first and the last drawn
    assert tty.getvalue().count("\r") == 2 and tty.getvalue().endswith("100/100 in 0.0 s\x1b[K\n")
