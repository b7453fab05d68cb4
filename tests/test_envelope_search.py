"""How the envelope searches faster: mirror images of headings, slower plans not exported.

The robot's symmetries are decided on hand-edited robot files (a coxa limit narrowed on
one side breaks the left-right mirror until the mirror leg is narrowed the other way); the
heading classes are the hand-listed images of each heading; the floor of a candidate is
tried just below and at its planned speed, and the planned speed is held to be an upper
bound of the exported one on candidates planned here.
"""

import copy

import pytest
import yaml

from firmware_export.tuning.candidate import UNPROVEN, Evaluator
from firmware_export.tuning.envelope_images import heading_classes as _classes
from firmware_export.tuning.envelope_search import template
from firmware_export.tuning.space import tune_space
from gaits.infra.yaml_source import YamlDocument
from gaits.patterns import built_in
from gaits.spec import build_gait_spec
from planner.model.robot import load_robot
from planner.model.symmetry import heading_orbit, mirror_symmetries
from tests.conftest import PAPER_ROBOT

ROBOT_DATA = yaml.safe_load(PAPER_ROBOT.read_text())


def _robot(tmp_path, edit):
    data = copy.deepcopy(ROBOT_DATA)
    edit(data)
    path = tmp_path / "robot.yaml"
    path.write_text(yaml.safe_dump(data))
    return load_robot(path)


def _coxa(data, leg, lo, hi):
    data["legs"][leg]["joints"]["coxa"].update(min_deg=lo, max_deg=hi)


def test_the_paper_robot_keeps_both_mirrors_and_the_half_turn():
    assert mirror_symmetries(load_robot(PAPER_ROBOT)) == ("left-right", "front-back",
                                                          "half-turn")


def test_a_coxa_limit_on_one_side_breaks_the_symmetries_until_matched(tmp_path):
    one_side = _robot(tmp_path, lambda d: _coxa(d, "LF", -40.0, 45.0))
    assert mirror_symmetries(one_side) == ()
    # RF's coxa turns the other way in the mirror: [-40, 45] on LF is [-45, 40] on RF
    both = _robot(tmp_path, lambda d: (_coxa(d, "LF", -40.0, 45.0),
                                       _coxa(d, "RF", -45.0, 40.0)))
    assert mirror_symmetries(both) == ("left-right",)
    wrong_way = _robot(tmp_path, lambda d: (_coxa(d, "LF", -40.0, 45.0),
                                            _coxa(d, "RF", -40.0, 45.0)))
    assert mirror_symmetries(wrong_way) == ()
    # a half turn is no reflection: LF's [-40, 45] is RR's [-40, 45]
    turned = _robot(tmp_path, lambda d: (_coxa(d, "LF", -40.0, 45.0),
                                         _coxa(d, "RR", -40.0, 45.0)))
    assert mirror_symmetries(turned) == ("half-turn",)


def test_a_mount_a_millimetre_off_or_the_mass_aside_breaks_a_symmetry(tmp_path):
    def shift(d):
        d["legs"]["RM"]["mount"]["y_mm"] = -61.0
    assert mirror_symmetries(_robot(tmp_path, shift)) == ("front-back",)

    def aside(d):
        d["center_of_mass_mm"] = [5.0, 0.0, 0.0]
    assert mirror_symmetries(_robot(tmp_path, aside)) == ("left-right",)


def test_only_symmetries_that_keep_the_gait_phases():
    robot = load_robot(PAPER_ROBOT)
    # tripod {LF, RM, LR} / {RF, LM, RR}: front-back keeps each group, the others swap them
    assert mirror_symmetries(robot, built_in("tripod").phases) == ("front-back",)
    assert mirror_symmetries(robot, built_in("tripod", 0.6).phases) == ("front-back",)
    # tetrapod {LR, RF}, {LM, RM}, {LF, RR}: only the half turn keeps every pair
    assert mirror_symmetries(robot, built_in("tetrapod").phases) == ("half-turn",)
    assert mirror_symmetries(robot, built_in("wave").phases) == ()


def test_heading_classes_by_hand():
    both = ("left-right", "front-back")
    assert heading_orbit(15.0, both) == (15.0, 165.0, 195.0, 345.0)
    assert heading_orbit(90.0, both) == (90.0, 270.0)
    assert heading_orbit(0.0, both) == (0.0, 180.0)
    assert heading_orbit(15.0, ("left-right",)) == (15.0, 345.0)
    assert heading_orbit(15.0, ("front-back",)) == (15.0, 165.0)
    assert heading_orbit(15.0, ("half-turn",)) == (15.0, 195.0)
    # the tripod's 15-degree headings: 0..90 and 195..270 are searched
    of = _classes(24, 15.0, ("front-back",))
    assert of == [0, 1, 2, 3, 4, 5, 6, 5, 4, 3, 2, 1, 0,
                  13, 14, 15, 16, 17, 18, 17, 16, 15, 14, 13]
    # a step whose images fall off the grid (40 deg: 180 - 40 = 140 is no heading)
    assert _classes(9, 40.0, ("front-back",)) == list(range(9))
    assert _classes(9, 40.0, ("left-right",)) == [0, 1, 2, 3, 4, 4, 3, 2, 1]
    assert _classes(24, 15.0, ()) == list(range(24))


@pytest.fixture(scope="module")
def evaluator():
    robot = load_robot(PAPER_ROBOT)
    doc = YamlDocument(template(PAPER_ROBOT.resolve(), robot, "tripod", 30.0, 60.0), None, {})
    spec = build_gait_spec(doc)
    space = tune_space(doc, spec, robot, None)
    return space, Evaluator(space, None, "pic18", 20.0, None)


@pytest.mark.slow
def test_a_candidate_is_exported_only_above_the_floor(evaluator):
    space, evaluate = evaluator
    x = space.snap((165.6, 19.9, 103.0, 98.4, 0.5))
    full = evaluate(x)
    assert full.feasible and full.bound is not None
    # the export only lengthens the cycle: the planned speed bounds the exported one
    assert full.bound > full.speed          # it re-plans for rounding: a longer cycle
    at = evaluate(x, full.bound)
    assert not at.feasible and at.constraint == UNPROVEN and at.speed is None
    assert at.bound == pytest.approx(full.bound)
    assert at.detail.startswith(f"planned (or re-planned for rounding) at {full.bound:.3f}")
    # this candidate re-plans for rounding (its planned cycle is shorter than exported):
    # the export's own speed is the threshold, the planned one stops at the re-plan
    replanned = evaluate(x, full.speed)
    assert not replanned.feasible and replanned.constraint == UNPROVEN
    assert replanned.bound == pytest.approx(full.speed)
    below = evaluate(x, full.speed - 1e-3)
    assert below.feasible and below.speed == pytest.approx(full.speed)


@pytest.mark.slow
def test_the_planned_speed_bounds_the_exported_one(evaluator):
    space, evaluate = evaluator
    passed = 0
    for values in [(120.0, 25.0, 95.0, 105.0, 0.55), (190.0, 18.0, 100.0, 95.0, 0.5),
                   (80.0, 35.0, 85.0, 115.0, 0.6), (172.2, 19.9, 103.0, 96.5, 0.5)]:
        ev = evaluate(space.snap(values))
        if ev.feasible:
            passed += 1
            assert ev.bound >= ev.speed - 1e-9, values
    assert passed >= 2


def _landscape(space, exported):
    """A made-up speed over the keys (peak at stride 150, step 20, body 95, radius 100,
    duty 0.5), its planned speed 6 % above it; ``exported`` counts the exports."""
    from firmware_export.tuning.candidate import Evaluation

    def speed(x):
        s, h, b, r, d = x
        return 160.0 - 0.01 * (s - 150.0) ** 2 - 0.2 * (h - 20.0) ** 2 \
            - 0.1 * (b - 95.0) ** 2 - 0.1 * (r - 100.0) ** 2 - 100.0 * (d - 0.5)

    def evaluate(x, floor=None):
        bound = 1.06 * speed(x)
        if floor is not None and bound <= floor + 1e-9:
            return Evaluation(tuple(x), False, None, 1.0, UNPROVEN, "", 30.0, bound)
        exported.append(tuple(x))
        return Evaluation(tuple(x), True, speed(x), 1.0, "made up", "", 30.0, bound)
    return evaluate


def test_the_pattern_search_finds_the_same_with_fewer_exports(evaluator):
    from firmware_export.tuning.search import refine
    space, _ = evaluator
    full, skipped = [], []
    start = space.snap((120.0, 25.0, 90.0, 110.0, 0.55))
    a = refine(space, _landscape(space, [])(start), _landscape(space, full), 60, jobs=1)
    b = refine(space, _landscape(space, [])(start), _landscape(space, skipped), 60, jobs=1,
               skip_slower=True)
    assert a.best.values == b.best.values and a.best.speed == b.best.speed
    assert a.best.speed > 150.0                       # it climbed towards the made-up peak
    assert len(skipped) < len(full), (len(skipped), len(full))


def test_differential_evolution_takes_the_same_steps_with_fewer_exports(evaluator):
    """A trial planned against its own member's speed: scipy keeps the member unless the
    trial is at least as good, so the search must end exactly where the full one does."""
    from firmware_export.tuning.search import search
    space, _ = evaluator
    full, skipped = [], []
    start = space.snap((120.0, 25.0, 90.0, 110.0, 0.55))
    a = search(space, _landscape(space, [])(start), _landscape(space, full), 141, 0, jobs=1)
    b = search(space, _landscape(space, [])(start), _landscape(space, skipped), 141, 0,
               jobs=1, skip_slower=True)
    assert a.best.values == b.best.values and a.best.speed == b.best.speed
    passed_a = [e.values for e in a.evaluations if e.feasible]
    passed_b = [e.values for e in b.evaluations if e.feasible]
    assert set(passed_b) <= set(passed_a)
    assert len(skipped) < len(full), (len(skipped), len(full))


def test_the_kept_optimum_is_proven_by_the_walk_down_the_ladder():
    """A galloped optimum is exported again by the walk (its speed as ``export`` gives
    it); one that walked already is its own proof; a proof that fails gives way to the
    next fastest candidate."""
    from firmware_export.tuning.candidate import Evaluation
    from firmware_export.tuning.tuner import proven_best

    def ev(x, speed, galloped, feasible=True):
        return Evaluation((x,), feasible, speed if feasible else None, 1.0, "made up", "",
                          30.0, speed, 3, galloped)

    walked = {1.0: ev(1.0, 101.0, False), 2.0: ev(2.0, 0.0, False, feasible=False),
              3.0: ev(3.0, 95.0, False)}
    asked = []

    def walk(x, floor=None):
        asked.append(x[0])
        return walked[x[0]]

    start = ev(3.0, 95.0, False)
    # the galloped best walks to a faster rung: the walk's figure
    assert proven_best(walk, ev(1.0, 100.0, True), [start]).speed == 101.0
    assert asked == [1.0]
    # a best that fails its proof: the next fastest, the start, walked already
    asked.clear()
    got = proven_best(walk, ev(2.0, 120.0, True), [start, ev(2.0, 120.0, True)])
    assert got is start and asked == [2.0]
    # the start itself: no export again
    asked.clear()
    assert proven_best(walk, start, [start]) is start and asked == []
