"""The release's greedy baseline (rules a-d on hand-worked tables) and planner variants
(``PLANNER:VARIANT``)."""
from __future__ import annotations

import numpy as np
import pytest

from planning.case import Case, ObjectSpec, Workspace
from planning.errors import BadInputError
from planning.greedy import STEP_M, GreedyParams, greedy_step, plan_greedy
from planning.moves import MoveChecker
from planning.planners import PlannerOptions, run_planner, split_planner, variant_options

SQUARE = np.array([[-0.02, -0.02], [0.02, -0.02], [0.02, 0.02], [-0.02, 0.02]])
WORKSPACE = Workspace(-0.36, 0.42, -0.76, -0.24)


def square(name):
    return ObjectSpec(name, ("pick_place",), SQUARE, 0.04, 4)


def test_rule_a_moves_the_cheapest_object_whose_goal_is_free():
    case = Case("two", WORKSPACE, (square("near"), square("far")),
                np.array([[0.0, -0.5, 0.0], [0.0, -0.4, 0.0]]),
                np.array([[0.10, -0.5, 0.0], [0.30, -0.3, 0.0]]))
    action, rule = greedy_step(case, MoveChecker(case), case.start, np.random.default_rng(0))
    assert rule == "a" and action.obj == 0
    assert np.allclose(action.to_pose, case.goal[0])


def test_rule_b_steps_a_blocker_towards_its_goal_until_it_clears_the_blocked_goal():
    # a swap: each object stands on the other's goal, so no direct move is free
    start = np.array([[0.0, -0.5, 0.0], [0.2, -0.5, 0.0]])
    case = Case("swap", WORKSPACE, (square("a"), square("b")), start, start[::-1].copy())
    checker = MoveChecker(case)
    action, rule = greedy_step(case, checker, case.start, np.random.default_rng(0))
    assert rule == "b"
    moved, pose = action.obj, action.to_pose
    other = 1 - moved
    # along its own line to its goal, a whole number of steps ...
    travel = case.start[moved, :2] - pose[:2]
    direction = case.goal[moved, :2] - case.start[moved, :2]
    cross = travel[0] * direction[1] - travel[1] * direction[0]
    assert abs(cross) < 1e-9 and np.dot(travel, direction) < 0
    steps = np.linalg.norm(travel) / STEP_M
    assert abs(steps - round(steps)) < 1e-6
    # ... the first step that takes it more than the margin away from the other's goal
    goal_fp = case.objects[other].footprint(case.goal[other])
    assert case.objects[moved].footprint(pose).distance(goal_fp) > checker.margin
    shorter = case.start[moved].copy()
    shorter[:2] += (round(steps) - 1) * STEP_M * direction / np.linalg.norm(direction)
    assert case.objects[moved].footprint(shorter).distance(goal_fp) <= checker.margin


def test_greedy_solves_the_swap_and_is_seeded():
    start = np.array([[0.0, -0.5, 0.0], [0.2, -0.5, 0.0]])
    case = Case("swap", WORKSPACE, (square("a"), square("b")), start, start[::-1].copy())
    plan = plan_greedy(case, GreedyParams(seed=3))
    # one blocker steps clear of the other's goal (beyond the margin), then both go home
    assert plan.solved and plan.extra["rules"] == ["b", "a", "a"]
    again = plan_greedy(case, GreedyParams(seed=3))
    assert [a.to_pose.tolist() for a in again.actions] == [a.to_pose.tolist() for a in plan.actions]


def test_variants_name_their_settings_and_unknown_ones_are_refused():
    assert split_planner("pmmr") == ("pmmr", "ours")
    assert split_planner("pmmr:paper") == ("pmmr", "paper")
    name, options = variant_options("pmmr:paper", PlannerOptions())
    assert name == "pmmr"
    assert options.extra["action_set"] == "paper" and options.extra["follow_incumbent"] is False
    assert options.extra["anytime"] is False and options.extra["plan_wait"] == 1.0
    assert variant_options("hbfs:paper", PlannerOptions())[1].extra == {"published": True}
    with pytest.raises(BadInputError, match="unknown variant 'fast' of hbfs"):
        split_planner("hbfs:fast")
    with pytest.raises(BadInputError, match="pmmr:paper sets action_set"):
        variant_options("pmmr:paper", PlannerOptions(extra={"action_set": "targeted"}))


def test_a_variant_is_recorded_in_the_plan():
    start = np.array([[0.0, -0.5, 0.0]])
    case = Case("one", WORKSPACE, (square("a"),), start, np.array([[0.2, -0.5, 0.0]]))
    plan = run_planner("pmmr:paper", case, PlannerOptions(budget_s=5.0,
                                                          extra={"iterations": 20}))
    assert plan.solved and plan.planner == "pmmr:paper" and plan.params["variant"] == "paper"
    assert plan.params["action_set"] == "paper" and plan.params["follow_incumbent"] is False
