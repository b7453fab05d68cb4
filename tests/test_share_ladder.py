"""The acceleration-share ladder: the gallop against every change point, the walk on a real
export, and a caller's cap (firmware_export/share_ladder.py, export_walk)."""

from __future__ import annotations

import math

import pytest
from conftest import EXAMPLES

from firmware_export.errors import NotWorthRoundingError
from firmware_export.export import export_walk
from firmware_export.share_ladder import Rung, gallop, last_rung, rung_share


def _ladder(first_round: int, first_unworthy: int, calls: list[int], last: int):
    def attempt(k: int) -> Rung:
        assert 0 <= k <= last
        calls.append(k)
        if k >= first_unworthy:
            return Rung.NOT_WORTH
        return Rung.ROUNDS if k >= first_round else Rung.FAILS
    return attempt


@pytest.mark.parametrize("last", [0, 1, 2, 5, 22])
def test_the_gallop_finds_the_first_rung_that_rounds_from_any_hint(last):
    for c in range(last + 2):                 # the first rung that rounds (last + 1: none)
        for w in range(last + 2):             # the first rung not worth rounding
            for hint in range(-1, last + 3):
                calls: list[int] = []
                got = gallop(_ladder(c, w, calls, last), hint, last)
                if c < w and c <= last:
                    assert got == (c, Rung.ROUNDS), (c, w, hint, calls)
                elif w <= last:
                    assert got == (w, Rung.NOT_WORTH), (c, w, hint, calls)
                else:
                    assert got == (None, Rung.FAILS), (c, w, hint, calls)
                assert len(calls) == len(set(calls))           # each rung tried once
                # a doubling bracket and a bisection: about 2 log2 of the distance
                span = abs(min(c, w, last) - min(max(hint, 0), last)) + 1
                assert len(calls) <= 2 * math.ceil(math.log2(span + 1)) + 2, calls


def test_the_gallop_where_rounding_comes_and_goes():
    rounds = {3, 4, 9, 10, 11, 12}
    for hint in range(13):
        calls: list[int] = []

        def attempt(k: int, seen: list[int] = calls) -> Rung:
            seen.append(k)
            return Rung.ROUNDS if k in rounds or k > 12 else Rung.FAILS

        k, state = gallop(attempt, hint, 22)
        # a rung that rounds whose rung above fails
        assert state is Rung.ROUNDS and k in (3, 9), (hint, k, calls)


def test_the_last_rung_by_hand():
    assert rung_share(1.0, 22) == pytest.approx(0.97 ** 22)
    assert last_rung(1.0) == 22                  # 0.97^22 = 0.5117, 0.97^23 = 0.4963
    assert last_rung(0.98) == 22                 # 0.98 * 0.97^22 = 0.5014
    assert last_rung(0.97) == 21                 # 0.97^23 below a half
    assert last_rung(0.51) == 0 and last_rung(0.5) == 0


@pytest.fixture(scope="module")
def tripod_plan():
    from planner.plan import plan_walk
    from planner.walk import load_walk

    return plan_walk(load_walk(EXAMPLES / "gaits" / "tripod.yaml"))


def test_a_gallop_from_any_hint_exports_what_the_walk_does(tripod_plan):
    walked = export_walk(tripod_plan)
    rung = walked.rung
    assert rung >= 1                              # the tripod needs room (a re-plan)
    assert walked.manifest["acceleration_share"] == pytest.approx(0.98 * 0.97 ** rung,
                                                                 abs=1e-6)
    for hint in (0, rung, rung + 3, 22):
        galloped = export_walk(tripod_plan, first_rung=hint)
        assert galloped.rung == rung, hint
        assert galloped.files == walked.files, hint


@pytest.mark.parametrize("hint", [None, 0, 5])
def test_a_re_plan_not_worth_rounding_stops_the_export(tripod_plan, hint):
    # every re-plan is refused: the plan itself does not round, so nothing can be kept
    with pytest.raises(NotWorthRoundingError) as err:
        export_walk(tripod_plan, worth=lambda _p: False, first_rung=hint)
    assert err.value.cycle_time_s >= float(tripod_plan.timing.cycle_time_s)  # whole frames
    # a cap below the rung that rounds changes nothing
    rung = export_walk(tripod_plan).rung

    def worth(p) -> bool:
        return p.accel_share >= 0.98 * 0.97 ** rung - 1e-9

    assert export_walk(tripod_plan, worth=worth, first_rung=hint).rung == rung
