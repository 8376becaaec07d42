"""HBFS: solves small and generated cases with valid plans, deterministic with one worker."""
from __future__ import annotations

import numpy as np
import pytest

from planning.case_io import resolve_case
from planning.hbfs.params import HBFSParams
from planning.hbfs.search import plan_hbfs
from planning.robust_dependency import robust_lower_bound
from planning.validator import validate_actions


def assert_valid_solution(case, plan):
    report = validate_actions(case, plan.actions)
    assert report.valid, report.errors
    assert plan.solved and report.solved
    # the sound bound (tolerance-robust dependencies), which no plan undercuts
    assert len(plan.actions) >= robust_lower_bound(case).actions >= robust_lower_bound(case).off_goal


def test_solves_small_case(small_case):
    plan = plan_hbfs(small_case, HBFSParams(seed=0, restarts=2))
    assert_valid_solution(small_case, plan)
    kinds = {(a.kind, small_case.objects[a.obj].name) for a in plan.actions}
    assert ("push", "slab") in kinds


@pytest.mark.parametrize("name", ["demo", "gen_6_a"])
def test_solves_generated_cases(name):
    case = resolve_case(name)
    plan = plan_hbfs(case, HBFSParams(seed=0, restarts=3))
    assert_valid_solution(case, plan)


def test_deterministic_with_one_worker():
    case = resolve_case("demo")
    a = plan_hbfs(case, HBFSParams(seed=7, restarts=2))
    b = plan_hbfs(case, HBFSParams(seed=7, restarts=2))
    assert len(a.actions) == len(b.actions)
    for x, y in zip(a.actions, b.actions):
        assert x.kind == y.kind and x.obj == y.obj and np.array_equal(x.path, y.path)


def test_parallel_restarts_give_valid_plan():
    case = resolve_case("demo")
    plan = plan_hbfs(case, HBFSParams(seed=1, restarts=4, workers=2))
    assert_valid_solution(case, plan)
    assert plan.extra["restarts_run"] >= 1


def test_stops_at_max_actions(small_case):
    plan = plan_hbfs(small_case, HBFSParams(seed=0, restarts=1, max_actions=2))
    assert len(plan.actions) <= 2 and not plan.solved
