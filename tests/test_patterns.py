import numpy as np
import pytest

from gaits.infra.fields import LEG_NAMES as LEGS
from gaits.patterns import built_in

DENSE = np.arange(7200) / 7200 + 1e-7  # off the exact switching instants


@pytest.mark.parametrize(("name", "down"), [("tripod", 3), ("tetrapod", 4), ("ripple", 4),
                                            ("wave", 5)])
def test_built_in_feet_on_ground(name, down):
    pattern = built_in(name)
    counts = pattern.on_ground(DENSE).sum(axis=1)
    assert (counts == down).all()


def test_wave_lifts_rear_to_front_each_side():
    p = built_in("wave")
    order = sorted(LEGS, key=p.swing_start)
    assert order == ["LR", "LM", "LF", "RR", "RM", "RF"]


def test_tripod_groups_and_duty_factor():
    p = built_in("tripod")
    assert p.duty_factor == 0.5
    assert p.phases["LF"] == p.phases["RM"] == p.phases["LR"]
    assert p.phases["RF"] == p.phases["LM"] == p.phases["RR"]
    assert abs(p.phases["LF"] - p.phases["RF"]) == 0.5


def test_tripod_low_duty_factor_leaves_gaps():
    counts = built_in("tripod", 0.4).on_ground(DENSE).sum(axis=1)
    assert counts.min() == 0 and counts.max() == 3
