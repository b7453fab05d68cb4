"""Leg IK per foot sample with CasADi: the solution nearest the previous sample's angles.

Each sample solves ``min |q - q_prev|^2  s.t.  fk(q) = p,  lower <= q <= upper`` for one
leg. The fast path is a damped Newton iteration on ``fk(q) = p`` started at ``q_prev``
(it converges to the root nearest the previous sample, on the same branch), unrolled in SX
and chained over a sequence with ``mapaccum``; it is built once per process and reused,
and compiled to a shared library cached on disk when a C compiler works, then called
through ctypes on pointers into the numpy arrays (:mod:`planner.ik.native_call`); else
CasADi's virtual machine computes the same numbers, more slowly. Every answer is
verified in numpy (forward-kinematics residual and limits); samples that fail go to the
exact problem above, solved with IPOPT from several starts. A target no solution
reaches raises :class:`~planner.errors.UnreachableTargetError`, or, when the caller asks
for it, gets the nearest reachable pose and is listed.

This module is the only one that imports CasADi.
"""

from __future__ import annotations

import functools
import logging
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import casadi as ca
import numpy as np
import numpy.typing as npt

from planner.errors import SolverError
from planner.ik.answers import no_solution_error, restart_seeds, verify
from planner.ik.geometric_ik import candidates
from planner.ik.native_call import NativeFunction, compile_shared_object
from planner.model.kinematics import fk_leg, foot_terms
from planner.model.robot import Leg

Array = npt.NDArray[np.float64]
logger = logging.getLogger(__name__)

#: Newton iterations unrolled per chained step (warm start from the previous sample).
ITERATIONS = 5
#: Newton iterations for independent targets (cold start from one reference pose).
COLD_ITERATIONS = 16
#: Frames per CasADi call, and the smaller block used for the tail of a sequence.
CHUNK = 256
SMALL_CHUNK = 16


@dataclass(frozen=True)
class CasadiIKResult:
    """IK of one leg's target sequence.

    Attributes:
        angles_rad: (n, 3) joint angles [rad].
        residual_mm: (n,) |FK(angles) - target| [mm].
        fallback_samples: samples the Newton path did not verify, solved by IPOPT instead.
        deviations: samples whose target was unreachable and got the nearest reachable
            pose (only with ``nearest=True``): (sample, residual in mm).

    """

    angles_rad: Array
    residual_mm: Array
    fallback_samples: tuple[int, ...]
    deviations: tuple[tuple[int, float], ...]


def _cos_sin(angle: Any) -> tuple[Any, Any]:
    return ca.cos(angle), ca.sin(angle)


def _fk_sx(q: Any, prm: Any) -> Any:
    x, y, z = foot_terms(q[0], q[1], q[2], prm[0], prm[1], prm[2], _cos_sin)
    return ca.vertcat(x, y, z)


@functools.cache
def _newton(iterations: int) -> ca.Function:
    """One IK step: ``iterations`` damped Newton steps from ``q_prev``, then the limits."""
    q = ca.SX.sym("q", 3)
    p = ca.SX.sym("p", 3)
    prm = ca.SX.sym("prm", 9)  # coxa, femur, tibia [mm], lower (3) [rad], upper (3) [rad]
    lo, hi = prm[3:6], prm[6:9]
    f = _fk_sx(q, prm)
    lin = ca.Function("fk_and_jacobian", [q, prm], [f, ca.jacobian(f, q)])
    qk = q
    for _ in range(iterations):
        fk_k, j_k = lin(qk, prm)
        dq = j_k.T @ ca.solve(j_k @ j_k.T + 1e-9 * ca.SX.eye(3), p - fk_k)
        qk = qk + ca.fmin(ca.fmax(dq, -0.5), 0.5)
    # Limits are applied once, at the end: projecting every iteration stalls the iterate
    # in a corner of the box for targets near the edge of the workspace. An answer that
    # had to be projected fails verification and goes to the exact NLP.
    qk = ca.fmin(ca.fmax(qk, lo), hi)
    return ca.Function(f"ik_step_{iterations}", [q, p, prm], [qk])


def _direct(fn: ca.Function) -> NativeFunction | None:
    """``fn`` compiled and called through ctypes on numpy buffers (None: no compiler)."""
    if (lib := _library(fn)) is None:
        return None
    return NativeFunction(lib, fn.name(), (fn.sz_arg(), fn.sz_res(), fn.sz_iw(), fn.sz_w()),
                          tuple(fn.size_in(i) for i in range(fn.n_in())), fn.size_out(0))


@functools.cache
def _library(fn: ca.Function) -> Path | None:
    """The shared library of ``fn``'s C code; None: ``HEXAPLAN_NATIVE=0`` or no compiler."""
    if os.environ.get("HEXAPLAN_NATIVE", "1") == "0":
        return None
    gen = ca.CodeGenerator(f"{fn.name()}.c", {"with_header": False})
    gen.add(fn)
    return compile_shared_object(fn.name(), gen.dump(), f"casadi-{ca.CasadiMeta.version()}")


@functools.cache
def _steps(chained: bool, iterations: int, chunk: int) -> ca.Function:
    """``chunk`` IK steps in one CasADi function.

    Chained samples start each from the previous sample's answer (``mapaccum``); independent
    ones each from its own start (``map``).
    """
    if chained:
        return _newton(iterations).mapaccum(f"ik_seq_{iterations}_{chunk}", chunk)
    mapped = _newton(iterations).map(chunk, "serial")
    args = mapped.mx_in()
    return ca.Function(f"ik_map_{iterations}_{chunk}", args, mapped.call(args))


@functools.cache
def _compiled(chained: bool, iterations: int, chunk: int) -> NativeFunction | ca.Function:
    """:func:`_steps` compiled and called on numpy buffers, else in CasADi's VM."""
    fn = _steps(chained, iterations, chunk)
    return _direct(fn) or fn


@functools.cache
def _nlp(kind: str) -> ca.Function:
    """IPOPT problems: ``exact`` (nearest previous on the target) or ``nearest`` reachable."""
    x = ca.MX.sym("x", 3)
    par = ca.MX.sym("par", 3 + 3 + 9)  # q_prev, target, prm
    q_prev, target, prm = par[0:3], par[3:6], par[6:15]
    fk = _fk_sx(x, prm)
    opts: dict[str, Any] = {"ipopt.print_level": 0, "print_time": False, "ipopt.sb": "yes",
            "ipopt.tol": 1e-14, "ipopt.constr_viol_tol": 1e-12, "ipopt.max_iter": 200}
    if kind == "exact":
        problem = {"x": x, "p": par, "f": ca.sumsqr(x - q_prev), "g": fk - target}
    else:
        problem = {"x": x, "p": par,
                   "f": ca.sumsqr(fk - target) + 1e-8 * ca.sumsqr(x - q_prev)}
    return ca.nlpsol(f"ik_{kind}", "ipopt", problem, opts)


def _run_chunks(chained: bool, iterations: int, q0: Array, targets: Array,
                prm: Array) -> Array:
    """Evaluate (n, 3) targets in chunks of :data:`CHUNK`, then :data:`SMALL_CHUNK`.

    Chained: ``q0`` (3,) starts the first step, each later step starts from the last
    answer. Not chained: ``q0`` (n, 3) holds each target's own start. Full chunks are
    passed to the compiled code as pointers into the arrays; a short tail is padded.
    """
    n = targets.shape[0]
    tg = np.ascontiguousarray(targets, dtype=float)
    starts = np.ascontiguousarray(q0, dtype=float)
    out = np.empty((n, 3))
    k = 0
    while k < n:
        size = CHUNK if n - k >= CHUNK else SMALL_CHUNK
        m = min(size, n - k)
        fn = _compiled(chained, iterations, size)
        if m == size:
            block, start, dst, at = tg, starts, out, k
        else:  # the tail: its last target (and start) repeated
            block = np.ascontiguousarray(np.vstack([tg[k:], np.repeat(tg[-1:], size - m, 0)]))
            start = starts if chained else np.ascontiguousarray(
                np.vstack([starts[k:], np.repeat(starts[-1:], size - m, 0)]))
            dst, at = np.empty((size, 3)), 0
        if chained:  # the step before: q0, or the last answer so far
            first = (start, 0) if k == 0 else (out, 3 * (k - 1))
        else:
            first = (start, 3 * at)
        if isinstance(fn, NativeFunction):
            fn.call_at((first, (block, 3 * at), (_prm_rows(prm, size), 0)), (dst, 3 * at))
        else:
            q_start = first[0].ravel()[first[1]:first[1] + (3 if chained else 3 * size)]
            res = fn(q_start.reshape(-1, 3).T, block[at:at + size].T,
                     np.tile(prm[:, None], (1, size)))
            dst[at:at + size] = np.asarray(res).T
        if dst is not out:
            out[k:] = dst[:m]
        k += m
    return out


def _prm_rows(prm: Array, size: int) -> Array:
    """(size, 9) the leg's parameters repeated: a column-major (9, size) block."""
    return np.ascontiguousarray(np.tile(prm, (size, 1)))


def _params(leg: Leg) -> Array:
    return np.concatenate([np.array(leg.links_mm), leg.lower_rad, leg.upper_rad])


def _ipopt(fn: ca.Function, q_prev: Array, target: Array, prm: Array, leg: Leg) -> Array:
    par = np.concatenate([q_prev, target, prm])
    x0 = np.clip(q_prev, leg.lower_rad, leg.upper_rad)
    bounds = {"lbg": 0.0, "ubg": 0.0} if fn.name() == "ik_exact" else {}
    try:
        sol = fn(x0=x0, p=par, lbx=leg.lower_rad, ubx=leg.upper_rad, **bounds)
    except RuntimeError as err:  # pragma: no cover - IPOPT internal failure
        raise SolverError(f"leg {leg.name}: IPOPT failed: {err}") from err
    return np.array(sol["x"], dtype=float).reshape(3)


def _repair(q_before: Array, target: Array, prm: Array, leg: Leg) -> Array | None:
    """Solve one sample from several starts; the verified answer nearest ``q_before``."""
    best: Array | None = None
    best_d = np.inf
    for seed in restart_seeds(q_before, target):
        q = np.asarray(_newton(3 * COLD_ITERATIONS)(seed, target, prm), dtype=float).reshape(3)
        _, ok = verify(q[None, :], target[None, :], leg)
        if not ok[0]:
            q = _ipopt(_nlp("exact"), seed, target, prm, leg)
            # Polish IPOPT's answer (tolerance ~1e-8 rad) with Newton steps on its root.
            polished = np.asarray(_newton(ITERATIONS)(q, target, prm), dtype=float).reshape(3)
            _, ok = verify(polished[None, :], target[None, :], leg)
            if ok[0]:
                q = polished
            else:
                _, ok = verify(q[None, :], target[None, :], leg)
        if ok[0]:
            d = float(np.sum((q - q_before) ** 2))
            if d < best_d:
                best, best_d = q, d
            if seed is q_before:
                break
    return best


def warm_up() -> None:
    """Build the CasADi functions now (each is built once per process anyway)."""
    for size in (CHUNK, SMALL_CHUNK):
        _compiled(True, ITERATIONS, size)
        _compiled(False, COLD_ITERATIONS, size)
    _newton(3 * COLD_ITERATIONS)
    _nlp("exact")
    _nlp("nearest")


def solve_independent(targets_leg_mm: npt.ArrayLike, leg: Leg,
                      reference_rad: npt.ArrayLike | None = None) -> CasadiIKResult:
    """IK of (n, 3) unrelated leg-frame targets [mm], each nearest ``reference_rad``.

    Unreachable targets raise :class:`~planner.errors.UnreachableTargetError`.
    """
    p = np.atleast_2d(np.asarray(targets_leg_mm, dtype=float))
    prm = _params(leg)
    ref = np.zeros(3) if reference_rad is None else np.asarray(reference_rad, dtype=float)
    ref = np.clip(ref, leg.lower_rad, leg.upper_rad)
    starts = np.tile(ref, (p.shape[0], 1))
    angles = _run_chunks(False, COLD_ITERATIONS, starts, p, prm)
    residual, good = verify(angles, p, leg)
    fallback: list[int] = []
    for i in (int(k) for k in np.flatnonzero(~good)):
        q = _repair(ref, p[i], prm, leg)
        if q is None:
            raise no_solution_error(p[i], leg, i)
        angles[i] = q
        residual[i] = np.linalg.norm(fk_leg(q, leg.links_mm) - p[i])
        fallback.append(i)
    angles.setflags(write=False)
    residual.setflags(write=False)
    return CasadiIKResult(angles, residual, tuple(fallback), ())


def solve_sequence(targets_leg_mm: npt.ArrayLike, leg: Leg,
                   previous_rad: npt.ArrayLike | None = None, *,
                   nearest: bool = False, sample_offset: int = 0) -> CasadiIKResult:
    """IK of a leg's (n, 3) leg-frame target sequence [mm], each sample nearest the last.

    Args:
        targets_leg_mm: (n, 3) targets in the leg frame [mm].
        leg: the leg (links and limits).
        previous_rad: (3,) angles before the first target [rad]; default zeros.
        nearest: False: an unreachable target raises
            :class:`~planner.errors.UnreachableTargetError`; True: it gets the nearest
            reachable pose and is listed in ``deviations``.
        sample_offset: added to sample indices in errors and listings.

    Returns:
        A :class:`CasadiIKResult` whose angles all verify (or are listed deviations).

    """
    p = np.atleast_2d(np.asarray(targets_leg_mm, dtype=float))
    n = p.shape[0]
    prm = _params(leg)
    prev = np.zeros(3) if previous_rad is None else np.asarray(previous_rad, dtype=float)
    prev = np.clip(prev, leg.lower_rad, leg.upper_rad)
    angles = np.empty((n, 3))
    residual = np.empty(n)
    fallback: list[int] = []
    deviations: list[tuple[int, float]] = []
    start = 0
    q0 = prev
    while start < n:
        # Newton path, chained, from ``start`` to the end (or to the first bad sample).
        rest = p[start:]
        out = _run_chunks(True, ITERATIONS, q0, rest, prm)
        res, good = verify(out, rest, leg)
        n_good = len(rest) if good.all() else int(np.argmin(good))
        angles[start:start + n_good] = out[:n_good]
        residual[start:start + n_good] = res[:n_good]
        if n_good == len(rest):
            break
        # Repair the first sample that did not verify, then chain on from it.
        i = start + n_good
        q_before = prev if i == 0 else angles[i - 1]
        # The closed-form geometric candidates tell cheaply whether any pose exists; only
        # then is the multi-start repair worth its cost.
        solvable = bool(candidates(p[i:i + 1], leg).within_limits.any())
        repaired = _repair(q_before, p[i], prm, leg) if solvable else None
        if repaired is not None:
            q = repaired
            r, _ = verify(q[None, :], p[i:i + 1], leg)
            fallback.append(i + sample_offset)
        elif not nearest or solvable:  # unreachable, or (a solver miss) reachable after all
            raise no_solution_error(p[i], leg, i + sample_offset)
        else:
            q = _ipopt(_nlp("nearest"), q_before, p[i], prm, leg)
            r, _ = verify(q[None, :], p[i:i + 1], leg)
            deviations.append((i + sample_offset, float(r[0])))
        angles[i] = q
        residual[i] = r[0]
        q0 = q
        start = i + 1
    angles.setflags(write=False)
    residual.setflags(write=False)
    return CasadiIKResult(angles, residual, tuple(fallback), tuple(deviations))
