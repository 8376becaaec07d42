"""The independent validator catches what it must: collisions, wrong from, lies."""
from __future__ import annotations

import numpy as np

from planning.actions import Action
from planning.cost import RobotTimeModel
from planning.plan_io import Plan, actions_from_dict, plan_to_dict
from planning.validator import validate_actions, validate_plan_document


def swap_plan(case):
    s, g = case.start, case.goal
    buffer_a = [0.2, 0.25, 0.0]
    return [Action.pick_place(0, s[0], buffer_a),
            Action.pick_place(1, s[1], g[1]),
            Action.pick_place(0, buffer_a, g[0]),
            Action.push(2, [s[2], [0.45, 0.2, 0.0], [0.2, 0.2, 0.5], g[2]])]


def test_correct_plan_is_valid_and_solved(small_case):
    report = validate_actions(small_case, swap_plan(small_case))
    assert report.valid and report.solved, report.errors


def test_catches_colliding_push(small_case):
    s = small_case.start
    # the slab dragged straight through box b at (0.3, 0.1)
    bad = [Action.push(2, [s[2], [0.3, 0.1, 0.0]])]
    report = validate_actions(small_case, bad)
    assert not report.valid and "push slab" in report.errors[0]


def test_catches_push_through_obstacle_with_free_endpoints(small_case):
    s = small_case.start
    # both ends free, the middle crosses b
    bad = [Action.push(2, [s[2], [0.3, 0.2, 0.0], [0.3, 0.02, 0.0]])]
    assert not validate_actions(small_case, bad).valid
    bad2 = [Action.push(2, [s[2], [0.45, 0.1, 0.0], [0.15, 0.1, 0.0]])]
    assert not validate_actions(small_case, bad2).valid


def test_catches_wrong_from(small_case):
    plan = swap_plan(small_case)
    plan[1] = Action.pick_place(1, [0.31, 0.1, 0.0], small_case.goal[1])
    report = validate_actions(small_case, plan)
    assert not report.valid and "'from'" in report.errors[0]


def test_catches_place_in_collision_and_wrong_primitive(small_case):
    s = small_case.start
    assert not validate_actions(small_case, [Action.pick_place(0, s[0], s[1])]).valid
    report = validate_actions(small_case, [Action.pick_place(2, s[2], [0.2, 0.3, 0])])
    assert not report.valid and "allows only push" in report.errors[0]


def test_catches_leaving_workspace(small_case):
    s = small_case.start
    report = validate_actions(small_case, [Action.pick_place(0, s[0], [0.59, 0.2, 0.0])])
    assert not report.valid and "workspace" in report.errors[0]


def test_document_checks_declared_facts(small_case):
    plan = Plan("small", "test", {}, swap_plan(small_case), True, 0.1)
    doc = plan_to_dict(plan, small_case, RobotTimeModel())
    actions = actions_from_dict(doc, small_case)
    assert validate_plan_document(small_case, doc, actions).valid
    doc["actions"][0]["cost"] += 0.01
    doc["solved"] = True
    lied = validate_plan_document(small_case, doc, actions)
    assert not lied.valid and "declared cost" in lied.errors[0]
    doc2 = plan_to_dict(Plan("small", "t", {}, swap_plan(small_case)[:2], True, 0.1),
                        small_case, RobotTimeModel())
    report = validate_plan_document(small_case, doc2, actions_from_dict(doc2, small_case))
    assert not report.valid and "solved=True" in report.errors[0]


def test_plan_json_round_trip(small_case):
    plan = Plan("small", "test", {"seed": 1}, swap_plan(small_case), True, 0.1)
    doc = plan_to_dict(plan, small_case, RobotTimeModel())
    assert doc["format"] == "remp-plan/1" and doc["totals"]["actions"] == 4
    assert doc["actions"][3]["type"] == "push" and len(doc["actions"][3]["path"]) == 4
    back = actions_from_dict(doc, small_case)
    for a, b in zip(plan.actions, back):
        assert a.kind == b.kind and a.obj == b.obj and np.array_equal(a.path, b.path)


def test_refuses_a_push_segment_that_turns_by_half_a_turn(small_case):
    """At exactly pi both arcs are the shorter one: the plan is ambiguous and refused; the
    same turn cut into two quarter turns is accepted."""
    s = small_case.start
    half = [Action.push(2, [s[2], [0.45, 0.3, s[2][2] + np.pi]])]
    report = validate_actions(small_case, half)
    assert not report.valid
    assert "segment 0 (waypoints 0 -> 1) turns by 180.00 degrees" in report.errors[0]
    assert "push slab" in report.errors[0]
    quarters = [Action.push(2, [s[2], [0.45, 0.3, np.pi / 2], [0.45, 0.3, np.pi]])]
    assert validate_actions(small_case, quarters).valid
    nearly = [Action.push(2, [s[2], [0.45, 0.3, np.radians(179.2)]])]
    assert "turns by 179.20 degrees" in validate_actions(small_case, nearly).errors[0]
    assert validate_actions(small_case, [Action.push(2, [s[2], [0.45, 0.3, 3.12]])]).valid


def test_plan_document_with_a_half_turn_is_refused(small_case):
    """The yaws of issue 27 (-0.7695 -> 2.3721 rad), read from a remp-plan/1 document: a
    first push turns the slab to -0.7695, the second turns it by pi on the spot."""
    x, y, yaw = (float(v) for v in small_case.start[2])
    doc = {"format": "remp-plan/1", "case": "small", "solved": False, "actions": [
        {"type": "push", "object": "slab", "path": [[x, y, yaw], [x, y, -0.7695]]},
        {"type": "push", "object": "slab", "path": [[x, y, -0.7695], [x, y, 2.3721]]}]}
    actions = actions_from_dict(doc, small_case)
    report = validate_plan_document(small_case, doc, actions)
    assert not report.valid and report.actions_checked == 2
    assert "action 1 (push slab): segment 0 (waypoints 0 -> 1) turns by 180.00" in report.errors[0]
