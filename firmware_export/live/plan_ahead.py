"""Planning drive switches ahead, in a worker process, for a streamed controller.

A switch (:func:`~planner.library.drive_switch.switch_library`) is planned with the bank's
acceleration share; the segments it can play
(:func:`~planner.library.drive_switch.switch_segments`) are exported for the controller's
target (limit-keeping rounding on its grid, every junction, clearance and torque as
played, as any export; the plan-level checks of the IK samples and the timed segments
are left out, the played ones check the same motion as it is sent), verified and read back as a
:class:`~firmware_export.live.show.Show` with every frame checked against the robot (as
``play`` checks an export before its first byte). Only such a show is ever played; a
switch that fails any of it is a :class:`Switch` with its reason.

The worker is one process (``spawn``: nothing of the driving process is inherited), so the
frames keep their pace on the other core; it starts at once and plans one switch from
standing (thrown away) while the bank is exported, so the first command's is planned
warm. Results are kept by (move playing, new move): the command grid is fine (1 deg,
1 mm/s, 1 deg/s), and a command given again is ready at once. The worker keeps its cache
of plans on disk too (the planning cache).
"""

from __future__ import annotations

import multiprocessing
import time
from collections import OrderedDict
from concurrent.futures import Future, ProcessPoolExecutor
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

from firmware_export.live.show import Show
from gaits.infra.errors import HexaplanError

__all__ = ["Switch", "PlanAhead", "plan_switch", "MAX_KEPT"]

#: Most switches kept (the oldest are dropped).
MAX_KEPT = 256
#: Cycles a commanded walk is planned with at most (its envelope entry's, then longer).
CYCLE_TRIES = 3
#: Most planning-cache entries the worker keeps decoded in memory (a switch reads or
#: writes about ten).
MAX_REMEMBERED = 256

_WORKER: dict[str, Any] = {}
_CACHE: dict[str, Any] = {}
_GRIDS: dict[tuple[str, str], Any] = {}      # the robot on each controller's grid


@dataclass(frozen=True)
class Switch:
    """A planned switch: ``show`` (None: refused, ``reason`` says why) and its figures.

    Attributes:
        playing: the move it starts from (None: standing).
        new: the move it goes to.
        show: the switch's frames for the controller, every one checked.
        seconds: the planning time in the worker [s] (wall clock, one core).
        reason: why it was refused ("" when it was not).
    """

    playing: str | None
    new: str
    show: Show | None
    seconds: float
    reason: str = ""


def _moves(library: str) -> Any:
    """The drive library's moves in this worker (loaded once)."""
    if library not in _WORKER:
        from gaits.library.library_file import load_library
        from planner.library.drive_bank import with_bank
        from planner.library.drive_switch import DriveMoves
        from planner.library.library_paths import library_robot

        lib = load_library(Path(library))
        robot = library_robot(lib)
        _WORKER[library] = DriveMoves(with_bank(lib, robot), robot)
    return _WORKER[library]


def _disk_cache() -> Any:
    """The worker's one planning cache, what it reads and writes kept in memory too.

    One instance: its size is checked now and then, not at each switch's first write.
    Every switch reads the move playing again (its paths and timing); decoded once, they
    are not decoded again (0.07 s a switch).
    """
    from gaits.infra.disk_cache import DiskCache

    class Remembered(DiskCache):
        """:class:`DiskCache` with its last :data:`MAX_REMEMBERED` entries in memory."""

        def __init__(self) -> None:
            super().__init__()
            self.kept: OrderedDict[tuple[str, str], Any] = OrderedDict()

        def get(self, kind: str, key: str, expect: type | tuple[type, ...] | None = None
                ) -> Any | None:
            hit = self.kept.get((kind, key))
            if hit is not None and (expect is None or isinstance(hit, expect)):
                self.kept.move_to_end((kind, key))
                self.hits += 1
                return hit
            value = super().get(kind, key, expect)
            if value is not None:
                self._remember(kind, key, value)
            return value

        def put(self, kind: str, key: str, value: Any) -> None:
            super().put(kind, key, value)
            self._remember(kind, key, value)

        def _remember(self, kind: str, key: str, value: Any) -> None:
            self.kept[(kind, key)] = value
            self.kept.move_to_end((kind, key))
            while len(self.kept) > MAX_REMEMBERED:
                self.kept.popitem(last=False)

    if "disk" not in _CACHE:
        _CACHE["disk"] = Remembered()
    return _CACHE["disk"]


def _warm(library: str, protocol: str) -> None:
    """Load the library and plan one switch (thrown away) before the first is asked.

    The process is held to one thread of BLAS from here on.

    The stand to the library's first move, with every stage a switch runs (IK, timing,
    rounding, the checks, the read-back): their first calls in a process cost more than
    later ones (imports, first uses, the cache's size check), and this runs while the bank
    is exported, not when the first command waits for it.
    """
    from threadpoolctl import threadpool_limits

    from planner.timing.parameterisation import ACCELERATION_SHARE

    # one core: no BLAS threads beside the worker (they would take the pacing's core, and
    # the worker's small matrix products run no faster with them)
    threadpool_limits(limits=1)
    moves = _moves(library)
    try:
        plan_switch(library, None, next(iter(moves.lib.moves)), ACCELERATION_SHARE, protocol)
    except Exception:  # noqa: BLE001 - only a warm-up: each real switch reports its own
        pass


def _ready() -> bool:
    """Nothing: the first task, so that the worker starts and warms up at once."""
    return True


def plan_switch(library: str, playing: str | None, new: str, share: float,
                protocol: str) -> Switch:
    """Plan, export, verify and read back one switch (see the module)."""
    from firmware_export.frame_limits import frame_findings
    from firmware_export.library_export import export_library
    from firmware_export.live.show import show_of
    from firmware_export.target_run import on_target_grid
    from firmware_export.verified_export import verify_export
    from planner.library.drive_switch import switch_segments

    start = time.perf_counter()
    try:
        moves = _moves(library)
        cache = _disk_cache()
        lib, plan = _planned(moves, playing, new, share, cache)
        if playing is not None and f"{playing}->{new}" not in plan.segments:
            why = plan.unplanned.get((playing, new), "not planned")
            raise HexaplanError(f"the transition {playing} -> {new}: {why}")
        # exported as the robot on the controller's grid: one rounding, the one it plays
        if (library, protocol) not in _GRIDS:
            _GRIDS[(library, protocol)] = on_target_grid(moves.robot, protocol)
        grid = _GRIDS[(library, protocol)]
        plan = replace(plan, paths=replace(plan.paths, robot=grid))
        exported = export_library(plan, (protocol,), jobs=1, disk=cache,
                                  segments=switch_segments(lib, playing, new),
                                  source_label=f"{lib.name}: {playing} -> {new}")
        if playing is not None and (playing, new) in {(u["from"], u["to"]) for u in
                                                      exported.manifest["unplanned_pairs"]}:
            raise HexaplanError(f"the transition {playing} -> {new} breaks a check as rounded")
        verified = verify_export(exported.files, grid)
        d = verified.decoded
        found = frame_findings(verified.frames.angles_rad, grid, verified.frames.pulses_us,
                               d.segments)
        if not found.ok:
            raise HexaplanError(found.lines[0])
        show = show_of(verified, protocol, moves.robot, lib.name)
    except HexaplanError as err:
        return Switch(playing, new, None, time.perf_counter() - start, str(err))
    return Switch(playing, new, show, time.perf_counter() - start)


def _planned(moves: Any, playing: str | None, new: str, share: float, cache: Any
             ) -> tuple[Any, Any]:
    """The switch's library and plan; a commanded walk's cycle lengthened when too short.

    At most :data:`CYCLE_TRIES` cycles (:func:`~planner.library.drive_switch.longer_cycle`,
    the speed kept); the last one's error is raised.
    """
    from planner.errors import CycleTooShortError
    from planner.library.drive_switch import longer_cycle, switch_library, wanted_of_name
    from planner.library.library_paths import library_paths
    from planner.library.library_plan import time_library

    wanted = wanted_of_name(new)
    cycle: float | None = None
    for attempt in range(CYCLE_TRIES):
        lib = switch_library(moves, playing, new, cycle)
        try:
            # the clearance and torque checks run once, on the segments as played (the
            # export's): the plan-level ones would check the same motion before rounding
            return lib, time_library(library_paths(lib, None, jobs=1, cache=cache,
                                                   safety=False, robot=moves.robot),
                                     share, jobs=1, cache=cache)
        except CycleTooShortError as err:
            if wanted is None or wanted.heading_deg is None or new in moves.lib.moves or \
                    attempt + 1 == CYCLE_TRIES:
                raise
            cycle = longer_cycle(err, moves.robot.frame_period_s)
    raise AssertionError("unreachable")  # pragma: no cover


class PlanAhead:
    """Switches planned in a worker process and kept (see the module).

    ``library``: the drive library's file; ``protocol``: the controller's. The worker
    starts (and loads the library) at once, while the bank is exported and verified;
    :attr:`share`, the bank's acceleration share, is set before the first switch is asked.
    """

    def __init__(self, library: Path, protocol: str) -> None:
        self.library, self.protocol = str(library), protocol
        self.share: float | None = None
        self.pool = ProcessPoolExecutor(1, mp_context=multiprocessing.get_context("spawn"),
                                        initializer=_warm,
                                        initargs=(self.library, protocol))
        self.pool.submit(_ready)
        self.kept: dict[tuple[str | None, str], Future[Switch]] = {}

    def get(self, playing: str | None, new: str) -> Switch | None:
        """The switch from ``playing`` to ``new`` if planned (None: asked, not ready yet).

        Asking starts it; a switch asked earlier and not started yet is put behind it.
        """
        key = (playing, new)
        future = self.kept.get(key)
        if future is None:
            for other, f in list(self.kept.items()):
                if not f.running() and not f.done() and f.cancel():
                    del self.kept[other]
            while len(self.kept) >= MAX_KEPT:
                del self.kept[next(iter(self.kept))]
            if self.share is None:
                raise HexaplanError("drive: a switch asked before the bank's share is known")
            future = self.pool.submit(plan_switch, self.library, playing, new, self.share,
                                      self.protocol)
            self.kept[key] = future
        if not future.done():
            return None
        try:
            return future.result()
        except Exception as err:  # the worker itself failed (killed, out of memory)
            return Switch(playing, new, None, 0.0, f"the planning worker failed: {err!r}")

    def wait(self, playing: str | None, new: str, timeout_s: float) -> Switch | None:
        """:meth:`get`, waiting at most ``timeout_s`` for it."""
        self.get(playing, new)
        future = self.kept[(playing, new)]
        try:
            future.result(timeout=timeout_s)
        except Exception:  # noqa: BLE001 - a timeout, or the failure get() reports
            pass
        return self.get(playing, new)

    def close(self) -> None:
        """Stop the worker at once (a switch being planned is dropped).

        Its process is terminated and the pool's thread waited for: left running, that
        thread closes its wake-up pipe while Python 3.11's exit handler writes to it, a
        race that prints a traceback at exit (``Bad file descriptor``), seen once in 54
        minutes of tests.
        """
        self.pool.shutdown(wait=False, cancel_futures=True)
        # the executor keeps its workers by pid; no public way to stop one mid-task
        for proc in list((getattr(self.pool, "_processes", None) or {}).values()):
            if proc.is_alive():
                proc.terminate()
        self.pool.shutdown(wait=True)
