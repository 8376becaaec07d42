"""Plan shortening: a repeated move of one object is merged away when the rest still works."""
from __future__ import annotations

import time

import numpy as np

from planning.moves import MoveChecker
from planning.plan_shortening import realise, shorten
from planning.validator import validate_actions


def _actions(case, checker, moves):
    acts = realise(case, checker, moves, time.monotonic() + 60)
    assert acts is not None, "the hand-made plan must be executable"
    return acts


def test_a_detour_of_the_push_only_slab_is_merged(small_case):
    case = small_case
    checker = MoveChecker(case)
    a, b, slab = (case.index(n) for n in ("a", "b", "slab"))
    buffer_a = np.array([0.45, 0.15, 0.0])
    detour = np.array([0.33, 0.30, 0.0])
    moves = [(slab, detour), (a, buffer_a), (b, case.goal[b]), (a, case.goal[a]),
             (slab, case.goal[slab])]
    plan = _actions(case, checker, moves)
    assert len(plan) == 5 and validate_actions(case, plan).valid
    shorter = shorten(case, checker, plan, time.monotonic() + 60)
    assert len(shorter) == 4
    report = validate_actions(case, shorter)
    assert report.valid and report.solved
    # the swap of a and b still needs its buffer move: only the slab's detour went
    assert [act.obj for act in shorter].count(slab) == 1
    assert [act.obj for act in shorter].count(a) == 2


def test_nothing_is_dropped_from_a_plan_without_slack(small_case):
    case = small_case
    checker = MoveChecker(case)
    a, b, slab = (case.index(n) for n in ("a", "b", "slab"))
    moves = [(a, np.array([0.45, 0.15, 0.0])), (b, case.goal[b]), (a, case.goal[a]),
             (slab, case.goal[slab])]
    plan = _actions(case, checker, moves)
    assert len(shorten(case, checker, plan, time.monotonic() + 60)) == 4


def test_realise_rejects_an_occupied_target(small_case):
    case = small_case
    checker = MoveChecker(case)
    a, b = case.index("a"), case.index("b")
    # a straight onto b's start: occupied
    assert realise(case, checker, [(a, case.goal[a]), (b, case.goal[b])],
                   time.monotonic() + 60) is None
