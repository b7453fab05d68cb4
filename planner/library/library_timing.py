"""The stages that time a motion library: holds, walking moves, pose blends, transitions.

Each stage reads what the earlier ones made and adds its segments; each lends what an
earlier plan (``reuse``) or the disk cache already holds for the same inputs, and times the
rest (moves and transitions in forked workers). :func:`planner.library.library_plan.
time_library` runs them in order and links the result.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import TYPE_CHECKING, Any

from gaits.infra.disk_cache import DiskCache, content_digest
from gaits.infra.errors import HexaplanError
from gaits.infra.parallel import parallel_map
from gaits.infra.progress import counter
from planner.checks.check import CheckError
from planner.errors import ServoLimitError
from planner.library.library_paths import LibraryPaths
from planner.library.library_safety import at_key, checked_safety
from planner.library.library_safety import pose_key as key_of_pose
from planner.library.segment_timing import blend_timing, checked, move_segments
from planner.library.segments import Segment, junction_checks, sample_segment
from planner.timing.parameterisation import Timing, time_parameterise
from planner.timing.whole_frames import to_whole_frames

if TYPE_CHECKING:
    from planner.library.library_plan import LibraryPlan

__all__ = ["LibraryTimer"]

Progress = Callable[[str], None]
#: A walking move timed: (its share of the acceleration limits, its timing, its start, loop
#: and stop segments by name).
MoveResult = tuple[float, Timing, dict[str, Segment]]
#: A junction check retries at 85 % of the share, at most this many times.
RETRIES = 3
SLOWER = 0.85


class LibraryTimer:
    """One library's timing, stage by stage (see the module's docstring).

    Attributes (filled by :meth:`run`):
        segments: by name, in table order.
        timings: each walking move's timing.
        shares: walking move -> the share it was timed at.
        starts: walking move -> the share its timing started from.
        unplanned: (source, target) -> why no transition.
    """

    def __init__(self, paths: LibraryPaths, share0: float, report: Progress,
                 jobs: int | None, start_from: dict[str, float],
                 reuse: LibraryPlan | None, cache: DiskCache | None) -> None:
        self.paths, self.robot = paths, paths.robot
        self.period = self.robot.frame_period_s
        self.share0, self.report, self.jobs, self.reuse = share0, report, jobs, reuse
        self.starts = {name: start_from.get(name, share0) for name in paths.moves}
        self.shares: dict[str, float] = {}
        self.timings: dict[str, Timing] = {}
        self.segments: dict[str, Segment] = {}
        self.unplanned: dict[tuple[str, str], str] = dict(paths.failed)
        self.holds: dict[str, Segment] = {}
        self.kept = {name for name in paths.moves
                     if reuse is not None and reuse.start_shares.get(name) == self.starts[name]}
        self.cache = cache
        # moves and transitions are cached only when every move's paths have a key
        self.cache_moves = cache is not None and all(m.key for m in paths.moves.values())
        self.timing_keys = self._move_keys() if self.cache_moves else {}

    def run(self) -> LibraryTimer:
        """Every stage, in order; ``self`` with its segments filled."""
        self._hold_segments()
        self._move_stage()
        self._pose_blend_stage()
        self._transition_stage()
        return self

    # -- shared steps -------------------------------------------------------------------

    def _safe(self, seg: Segment, key: str) -> Segment:
        """``seg`` with its safety checked; a finding is an error at the library's ``key``.

        Paths planned without the plan-level checks (``LibraryPaths.safety`` False) leave
        it to the export's checks as played.
        """
        if not self.paths.safety:
            return seg
        try:
            return checked_safety(seg, self.robot)
        except CheckError as err:
            raise at_key(err, self.paths.library, key) from None

    def _blend_segment(self, name: str, share: float) -> Segment:
        """A pose blend or transition timed at ``share`` on whole frames."""
        blend = self.paths.blends[name]
        if blend.kind == "pose":
            prof = blend_timing(blend, self.robot, share, 0.0, 0.0)
        else:
            ta, tb = self.timings[blend.source].cycle, self.timings[blend.target].cycle
            prof = blend_timing(blend, self.robot, share, float(ta.sd[-1]), float(tb.sd[0]))
        whole, n = to_whole_frames(prof, self.period)
        return sample_segment(name, blend.kind, blend.source, blend.target, blend.path,
                              whole, n, self.period)

    def _cached(self, kind: str, key: str, expect: Any) -> Any:
        """The cache's entry: checked, or (planning unchecked) either."""
        if self.cache is None or not key:
            return None
        got = self.cache.get(kind, key, expect)
        if got is None and not self.paths.safety:
            got = self.cache.get(f"{kind}-unchecked", key, expect)
        return got

    def _keep(self, kind: str, key: str, value: Any) -> None:
        if self.cache is not None and key:
            self.cache.put(kind if self.paths.safety else f"{kind}-unchecked", key, value)

    def _move_keys(self) -> dict[str, str]:
        """Each move's timing key: its paths, starting share, frame period, standing pose."""
        paths = self.paths
        stand_key = content_digest(paths.library.poses["stand"], paths.hold_angles["stand"])
        return {name: content_digest("move-timing", mp.key, self.starts[name], self.period,
                                     stand_key)
                for name, mp in paths.moves.items()}

    # -- holds --------------------------------------------------------------------------

    def _hold_segments(self) -> None:
        paths = self.paths
        for pose, q in paths.poses.items():
            self.segments[f"hold:{pose}"] = self._safe(Segment.hold(
                f"hold:{pose}", pose, q, paths.hold_angles[pose], self.period),
                key_of_pose(pose))
        self.holds = dict(self.segments)

    # -- walking moves ------------------------------------------------------------------

    def _move(self, name: str) -> MoveResult:
        """A walking move timed, slowed while its junctions with the stand need it."""
        mp, share = self.paths.moves[name], self.starts[name]
        lib = self.paths.library
        for attempt in range(RETRIES + 1):
            spec = mp.walk.spec
            try:
                t = time_parameterise(mp.joints, self.robot, spec.cycle_time_s, None, share,
                                      spec.transition_pace)
            except HexaplanError as err:
                raise err.at(lib.source, spec.key_positions, f"moves.{name}",
                             lib.key_positions.get(f"moves.{name}")) from None
            move_segs = move_segments(self.paths, name, t, self.period, self._blend_segment,
                                      share)
            bad = junction_checks(move_segs, self.holds, self.robot)
            if not bad or attempt == RETRIES:
                break
            share *= SLOWER
        if bad:
            raise ServoLimitError(f"{name}: {bad[0]}")
        return share, t, {k: self._safe(seg, f"moves.{name}") for k, seg in move_segs.items()}

    def _timed_move(self, name: str) -> MoveResult | None:
        try:
            return self._move(name)
        except HexaplanError:  # timed again in the parent, where the error is raised
            return None

    def _move_stage(self) -> None:
        paths = self.paths
        from_cache: dict[str, MoveResult] = {}
        for name in paths.moves:
            got = None if name in self.kept else self._cached(
                "move-timing", self.timing_keys.get(name, ""), tuple)
            if got is not None:
                from_cache[name] = got
        todo = [name for name in paths.moves if name not in self.kept and name not in from_cache]
        weights = [float(paths.moves[n].joints.cycle.angles_rad.shape[0]) for n in todo]
        tick = counter(self.report, "moves: timing (toppra)", len(paths.moves))
        for _ in range(len(paths.moves) - len(todo)):
            tick()                                   # lent or cached
        moved: dict[str, MoveResult | None] = dict(zip(
            todo, parallel_map(self._timed_move, todo, self.jobs, weights, tick), strict=True))
        moved.update(from_cache)
        for name in paths.moves:  # in the library's order, as the segments are listed
            if self.reuse is not None and name in self.kept:
                self._lend_move(self.reuse, name)
                continue
            result = moved[name] or self._move(name)
            if name not in from_cache:
                self._keep("move-timing", self.timing_keys.get(name, ""), result)
            share, timing, move_segs = result
            self.shares[name], self.timings[name] = share, timing
            self.segments.update(move_segs)

    def _lend_move(self, reuse: LibraryPlan, name: str) -> None:
        self.shares[name], self.timings[name] = reuse.move_shares[name], reuse.timings[name]
        self.segments.update({k: reuse.segments[k]
                              for k in (f"loop:{name}", f"start:{name}", f"stop:{name}")})

    # -- pose blends --------------------------------------------------------------------

    def _pose_blend_stage(self) -> None:
        reuse, paths = self.reuse, self.paths
        same_poses = reuse is not None and reuse.accel_share == self.share0
        for name, blend in paths.blends.items():
            if blend.kind != "pose" or "." in name:
                continue
            if same_poses and reuse is not None and name in reuse.segments:
                self.segments[name] = reuse.segments[name]
                continue
            key = content_digest("pose-timing", blend.key, self.share0, self.period,
                                 paths.hold_angles[blend.source],
                                 paths.hold_angles[blend.target]) \
                if self.cache is not None and blend.key else ""
            seg = self._cached("pose-timing", key, Segment)
            if seg is None:
                seg = self._pose_blend(name)
                self._keep("pose-timing", key, seg)
            self.segments[name] = seg

    def _pose_blend(self, name: str) -> Segment:
        blend = self.paths.blends[name]
        seg = checked(name, self.segments, self.robot, self.share0, self._blend_segment)
        if isinstance(seg, str):
            raise ServoLimitError(f"{name}: {seg}")
        return self._safe(seg, key_of_pose(blend.target if blend.target != "stand"
                                           else blend.source))

    # -- transitions --------------------------------------------------------------------

    def _timed_transition(self, name: str) -> Segment | str:
        # Each end must reach its loop's seam velocity, feasible at that loop's share: the
        # transition starts from the higher of the two (and goes lower if its junctions
        # need it).
        blend = self.paths.blends[name]
        share = max(self.shares[blend.source], self.shares[blend.target])
        try:
            seg = checked(name, self.segments, self.robot, share, self._blend_segment)
            return seg if isinstance(seg, str) or not self.paths.safety else \
                checked_safety(seg, self.robot)
        except HexaplanError as err:
            return str(err)

    def _transition_key(self, name: str) -> str:
        blend = self.paths.blends[name]
        if not self.cache_moves or not blend.key:
            return ""
        return content_digest("transition-timing", blend.key, self.timing_keys[blend.source],
                              self.timing_keys[blend.target])

    def _lent_transitions(self, names: list[str]) -> dict[str, Segment | str]:
        """What an earlier plan or the cache holds for these transitions."""
        lent: dict[str, Segment | str] = {}
        reuse = self.reuse
        for name in names:
            blend = self.paths.blends[name]
            pair = (blend.source, blend.target)
            if reuse is not None and {blend.source, blend.target} <= self.kept and (
                    name in reuse.segments or pair in reuse.unplanned):
                lent[name] = reuse.segments[name] if name in reuse.segments \
                    else reuse.unplanned[pair]
        for name in names:
            got = None if name in lent else self._cached(
                "transition-timing", self._transition_key(name), (Segment, str))
            if got is not None:
                lent[name] = got
        return lent

    def _transition_stage(self) -> None:
        names = [n for n, b in self.paths.blends.items() if b.kind == "transition"]
        lent = self._lent_transitions(names)
        todo = [n for n in names if n not in lent]
        tick = counter(self.report, "transitions: timing (toppra)", len(names))
        for _ in range(len(names) - len(todo)):
            tick()                                   # lent or cached
        results = dict(zip(todo, parallel_map(self._timed_transition, todo, self.jobs,
                                              tick=tick), strict=True))
        for name, result in results.items():
            self._keep("transition-timing", self._transition_key(name), result)
        for name in names:
            got = lent[name] if name in lent else results[name]
            if isinstance(got, str):
                blend = self.paths.blends[name]
                self.unplanned[(blend.source, blend.target)] = got
            else:
                self.segments[name] = got
