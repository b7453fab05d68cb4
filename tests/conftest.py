"""Named fixture factories shared by the tests."""

from __future__ import annotations

import contextlib
import copy
import inspect
import io
import math
import os
import re
import shutil
import signal
import subprocess
import time
import warnings
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import yaml

from gaits.infra.yaml_source import parse_yaml
from planner.model.robot import Robot, build_robot

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = ROOT / "examples"
PAPER_ROBOT = EXAMPLES / "robots" / "paper-hexapod.yaml"


@pytest.fixture(autouse=True, scope="session")
def _own_cache_folder(tmp_path_factory):
    """Planning caches in a folder of this run's, not the user's (subprocesses too)."""
    os.environ["XDG_CACHE_HOME"] = str(tmp_path_factory.mktemp("xdg-cache"))


#: Tools a test may need() that mark it ``browser``; any other marks it ``tools``.
BROWSER_TOOLS = ("chromium", "chromedriver")
_NEED = re.compile(r"""\bneed\((?:"([^"]*)"|'([^']*)'|[^)]*)""")


def _needs(fn: Any, seen: set[Any] | None = None) -> set[str]:
    """The tools ``fn`` asks for with need() ('?' for one named at run time), itself or
    through the functions of its own module that it calls."""
    seen = set() if seen is None else seen
    if fn in seen:
        return set()
    seen.add(fn)
    try:
        source = inspect.getsource(fn)
    except (OSError, TypeError):
        return set()
    found = {m.group(1) or m.group(2) or "?" for m in _NEED.finditer(source)
             if not source[max(0, m.start() - 4):m.start()].endswith("def ")}
    module = inspect.getmodule(fn)
    for name in set(re.findall(r"\b([A-Za-z_]\w*)\(", source)):
        callee = getattr(module, name, None)
        if inspect.isfunction(callee) and callee.__module__ == fn.__module__:
            found |= _needs(callee, seen)
        elif inspect.isclass(callee) and callee.__module__ == fn.__module__:
            for member in vars(callee).values():
                if inspect.isfunction(member):
                    found |= _needs(member, seen)
    return found


def pytest_collection_modifyitems(items: list[pytest.Item]) -> None:
    """Mark each test ``tools`` or ``browser`` when it or a fixture it uses calls need().

    So the marks follow the code: a new test that needs a compiler, a simulator or the
    browser is left out of ``make test-fast`` without anyone marking it.
    """
    for item in items:
        fns = [getattr(item, "function", None)]
        info = getattr(item, "_fixtureinfo", None)
        if info is not None:
            for defs in info.name2fixturedefs.values():
                fns += [d.func for d in defs]
        tools = set().union(*(_needs(fn) for fn in fns if fn is not None))
        if tools & set(BROWSER_TOOLS):
            item.add_marker(pytest.mark.browser)
        if tools - set(BROWSER_TOOLS):
            item.add_marker(pytest.mark.tools)


def cli(*args: Any, cwd: Path | None = None) -> subprocess.CompletedProcess[str]:
    """``hexaplan ARGS`` run in this process, as ``python -m firmware_export.cli.main`` runs
    it without the interpreter's start (a second of imports a call): its exit code, stdout
    and stderr, with every warning written to stderr as ``PYTHONWARNINGS=default`` would.

    For what a process's own life does not decide; signals, blocking reads and the
    interpreter's start are tested with subprocesses.
    """
    from firmware_export.cli.main import main

    out, err = io.StringIO(), io.StringIO()
    sigint, here = signal.getsignal(signal.SIGINT), os.getcwd()
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("default")
        try:
            if cwd is not None:
                os.chdir(cwd)
            with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
                try:
                    code = main([str(a) for a in args])
                except SystemExit as exit_:          # argparse: --help, a usage error
                    code = exit_.code if isinstance(exit_.code, int) else 1
        finally:
            os.chdir(here)
            signal.signal(signal.SIGINT, sigint)
    for w in caught:
        err.write(warnings.formatwarning(w.message, w.category, w.filename, w.lineno))
    return subprocess.CompletedProcess(list(args), code, out.getvalue(), err.getvalue())


def read_until(proc: subprocess.Popen[str], prefix: str, timeout_s: float = 120) -> str:
    """The lines ``proc`` prints up to one starting with ``prefix`` (e.g. its keys prompt,
    said once it reads keys), whatever the machine's load; all it printed if it ends first."""
    deadline = time.monotonic() + timeout_s
    head = ""
    while time.monotonic() < deadline and proc.stdout is not None:
        line = proc.stdout.readline()
        head += line
        if line.startswith(prefix) or (not line and proc.poll() is not None):
            break
    return head


def need(tool: str) -> str:
    """A system tool the test needs: skip without it, except in CI where it must exist."""
    path = shutil.which(tool)
    if path is None:
        if os.environ.get("CI"):
            pytest.fail(f"{tool} is required in CI (.ci/run installs it)")
        pytest.skip(f"{tool} not installed")
    return path


def paper_robot_data() -> dict[str, Any]:
    """The bundled robot file as plain data (a fresh copy each call)."""
    return copy.deepcopy(yaml.safe_load(PAPER_ROBOT.read_text()))


def robot_from_data(data: dict[str, Any], path: Path | None = None) -> Robot:
    """Build a robot from plain data, as if read from ``path``."""
    return build_robot(parse_yaml(yaml.safe_dump(data, sort_keys=False), path))


def wide_robot() -> Robot:
    """The paper robot with servos and limits wide enough for both knee branches."""
    data = paper_robot_data()
    data["servo"]["deg_per_us"] = 0.36
    for leg in data["legs"].values():
        for joint in leg["joints"].values():
            joint["min_deg"], joint["max_deg"] = -179.0, 179.0
    return robot_from_data(data)


@pytest.fixture
def paper_robot() -> Robot:
    from planner.model.robot import load_robot

    return load_robot(PAPER_ROBOT)


GAIT_BASE = """\
robot: {robot}
pattern:
  type: tripod
body:
  velocity: {{x_mm_s: 50.0}}
cycle:
  time_s: 1.0
  count: 2
swing:
  step_height_mm: 30.0
"""


def gait_text(**replace: str) -> str:
    """The base gait spec text (tripod, 50 mm/s, 1 s cycle) with lines replaced."""
    text = GAIT_BASE.format(robot=PAPER_ROBOT)
    for old, new in replace.items():
        key = old.replace("__", " ")
        lines = text.splitlines()
        idx = next(i for i, ln in enumerate(lines) if ln.strip().startswith(key + ":"))
        lines[idx] = new
        text = "\n".join(lines) + "\n"
    return text


def write_gait(tmp_path: Path, text: str, name: str = "gait.yaml") -> Path:
    """Write a gait spec into ``tmp_path`` and return its path."""
    path = tmp_path / name
    path.write_text(text)
    return path


def loop_path(n: int = 300, centre_mm: float = 145.0, radius_mm: float = 20.0,
              side_mm: float = 30.0, height_mm: float = -90.0, bob_mm: float = 10.0):
    """(n, 3) a smooth closed foot path in a leg frame [mm]."""
    import numpy as np

    s = np.linspace(0, 1, n)
    return np.stack([centre_mm + radius_mm * np.cos(2 * np.pi * s),
                     side_mm * np.sin(2 * np.pi * s),
                     height_mm + bob_mm * np.sin(4 * np.pi * s)], axis=1)


def far_loop_path():
    """A 60-sample loop far out (femur-to-foot > sqrt(femur^2 + tibia^2)), where both knee
    branches stay inside +-179 deg limits."""
    return loop_path(60, 185.0, 15.0, 20.0, -60.0, 10.0)


def slow_library(path: Path, moves: str, cycle_s: float) -> Path:
    """A library at ``path`` of tripod moves named by ``moves``' letters, ``cycle_s`` a
    cycle and strides 20, 25, 30 ... mm, without transitions: a table as long as asked."""
    path.write_text(f"name: slow\nrobot: {PAPER_ROBOT}\n"
                    "defaults: {pattern: {type: tripod}, body: {height_mm: 90.0}, cycle: "
                    f"{{time_s: {cycle_s}}}, swing: {{step_height_mm: 30.0}}}}\nstand: {{}}\n"
                    "moves:\n" + "".join(f"  {m}: {{body: {{stride: {{x_mm: {20.0 + 5 * k}}}}}}}\n"
                                         for k, m in enumerate(moves))
                    + "transitions: {pairs: []}\n")
    return path


def route_path(manifest: dict[str, Any], start: str, goal: str) -> list[str]:
    """The segments a library player's manifest routes take from ``start`` to ``goal``'s."""
    routes, target = manifest["player"]["routes"], manifest["player"]["goals"][goal]
    path, seg = [], start
    while seg != target:
        seg = routes[seg][goal]
        path.append(seg)
    return path


def readme_points(q, leg) -> list[np.ndarray]:
    """Mount, femur joint, knee, foot (body frame, mm) of one leg at joint angles ``q``
    (3,) [rad], by the README's FK written out here (an oracle apart from the planner's)."""
    l1, l2, l3 = leg.links_mm
    r_k = l1 + l2 * math.cos(q[1])
    r_f = r_k + l3 * math.sin(q[1] + q[2])
    z_k = l2 * math.sin(q[1])
    z_f = z_k - l3 * math.cos(q[1] + q[2])
    c, s = math.cos(leg.mount_yaw_rad), math.sin(leg.mount_yaw_rad)
    out = []
    for r, z in ((0.0, 0.0), (l1, 0.0), (r_k, z_k), (r_f, z_f)):
        x, y = r * math.cos(q[0]), r * math.sin(q[0])
        out.append(np.array([leg.mount_mm[0] + c * x - s * y, leg.mount_mm[1] + s * x + c * y,
                             leg.mount_mm[2] + z]))
    return out


def brute_segment_distance(a0, a1, b0, b1, n: int = 400) -> float:
    """Least distance [mm] between two segments, by sampling ``n`` points on each."""
    u = np.linspace(0, 1, n)
    pa = a0 + (a1 - a0) * u[:, None]
    pb = b0 + (b1 - b0) * u[:, None]
    return float(np.min(np.linalg.norm(pa[:, None] - pb[None], axis=-1)))


class OnATerminal:
    """A command run with its stdin on a pseudo-terminal, for keys typed as a user types.

    The first line it prints (``play``'s key help: keys are read from then on) is waited
    for; :meth:`type` types bytes and waits; :meth:`finish` waits for the end and gives
    (exit code, everything printed, stderr).
    """

    def __init__(self, command: list[str], wait_first_line: bool = True) -> None:
        import subprocess
        import termios

        self.master, self.slave = os.openpty()
        self.initial = termios.tcgetattr(self.slave)      # the terminal as the user left it
        self.proc = subprocess.Popen(command, stdin=self.slave, stdout=subprocess.PIPE,
                                     stderr=subprocess.PIPE, text=True)
        self.first = self.proc.stdout.readline() if wait_first_line else ""

    def type(self, keys: bytes, then_s: float = 0.0) -> None:
        import time

        os.write(self.master, keys)
        time.sleep(then_s)

    def hang_up(self) -> None:
        """The terminal goes away."""
        for fd in (self.slave, self.master):
            os.close(fd)
        self.master = self.slave = -1

    def finish(self, timeout: float = 120) -> tuple[int, str, str]:
        out, err = self.proc.communicate(timeout=timeout)
        for fd in (self.master, self.slave):
            if fd >= 0:
                os.close(fd)
        return self.proc.returncode, self.first + out, err
