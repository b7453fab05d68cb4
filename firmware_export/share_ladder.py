"""The acceleration-share ladder an export re-plans down when rounding finds no room.

Rung ``k`` of a plan timed at share ``s0`` is ``s0 * REPLAN_FACTOR**k``, down to
:data:`MIN_ACCEL_SHARE`; rung 0 is the plan itself. A rung *rounds* when ``limits``
rounding keeps every servo limit on its frames. Lower on the ladder (a larger ``k``) the
cycle is longer and the rounding has more room, so a rung that rounds is, as a rule,
followed by rungs that round too.

``export`` walks the ladder from rung 0 and keeps the first rung that rounds: the highest
share that does. A search that exports many similar candidates (a tune) knows where they
tend to round, and :func:`gallop` starts there: from the hint it steps up or down by 1, 2,
4, ... rungs until it brackets the change from failing to rounding, then bisects. It
finds a rung that rounds whose rung above fails, in a few attempts wherever the change
is; where rounding comes and goes down the ladder that may be a lower rung than the walk
keeps (a valid export at a lower share, never a better one), so a tune proves the plan it
keeps by the walk itself.

A caller may also cap the ladder: a rung not *worth* rounding (a tune's candidate whose
re-planned cycle can no longer beat the best so far) makes that rung and every rung below
it of no use.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from enum import Enum

__all__ = ["REPLAN_FACTOR", "MIN_ACCEL_SHARE", "Rung", "rung_share", "last_rung", "gallop"]

#: Each rung keeps this share of the previous rung's acceleration share.
REPLAN_FACTOR = 0.97
#: The lowest acceleration share a re-plan may go to.
MIN_ACCEL_SHARE = 0.5


class Rung(Enum):
    """What one rung's attempt gave."""

    ROUNDS = "rounds"
    FAILS = "fails"
    NOT_WORTH = "not worth rounding"


def rung_share(first_share: float, k: int) -> float:
    """The acceleration share of rung ``k``.

    ``first_share`` times the factor ``k`` times, multiplied in turn as the walk down the
    ladder does.
    """
    share = first_share
    for _ in range(k):
        share *= REPLAN_FACTOR
    return share


def last_rung(first_share: float) -> int:
    """The lowest rung whose share is at least :data:`MIN_ACCEL_SHARE`."""
    if first_share < MIN_ACCEL_SHARE:
        return 0
    k = int(math.log(MIN_ACCEL_SHARE / first_share) / math.log(REPLAN_FACTOR)) + 1
    while k > 0 and rung_share(first_share, k) < MIN_ACCEL_SHARE:
        k -= 1
    return k


def gallop(attempt: Callable[[int], Rung], hint: int, last: int) -> tuple[int | None, Rung]:
    """A rung that rounds whose rung above does not (or rung 0), from ``hint``.

    ``attempt(k)`` tries rung ``k`` (each at most once); ``last`` is the lowest rung.
    Returns the rung and :attr:`Rung.ROUNDS`; or the first rung that does not fail and
    :attr:`Rung.NOT_WORTH` (it is not worth rounding); or None and :attr:`Rung.FAILS` (no
    rung down to ``last`` rounds).
    """
    seen: dict[int, Rung] = {}

    def at(k: int) -> Rung:
        if k not in seen:
            seen[k] = attempt(k)
        return seen[k]

    k = min(max(hint, 0), last)
    # bracket the change: rung ``fail`` fails (-1: no rung above), ``stop`` does not
    fail, stop, jump = -1, k, 1
    if at(k) is Rung.FAILS:
        fail = k
        while True:
            if fail == last:
                return None, Rung.FAILS
            r = min(fail + jump, last)
            if at(r) is not Rung.FAILS:
                stop = r
                break
            fail, jump = r, 2 * jump
    else:
        while stop > 0:
            r = max(stop - jump, 0)
            if at(r) is Rung.FAILS:
                fail = r
                break
            stop, jump = r, 2 * jump
    while stop - fail > 1:
        mid = (fail + stop) // 2
        if at(mid) is Rung.FAILS:
            fail = mid
        else:
            stop = mid
    return stop, seen[stop]
