"""Paper costs and the robot-time model against hand-computed values."""
from __future__ import annotations

import math

import pytest

from planning.actions import Action
from planning.cost import RobotTimeModel, action_cost, trapezoid_time


def test_pick_cost_translation_and_rotation():
    a = Action.pick_place(0, [0, 0, 0], [0.3, 0.4, 0.1])
    assert action_cost(a) == pytest.approx(0.3 + 0.06 * 0.5)
    b = Action.pick_place(0, [0, 0, 0], [0.01, 0, 3.0])
    assert action_cost(b) == pytest.approx(0.3 + 0.06 * 0.6 * 3.0)


def test_push_cost_is_path_length():
    a = Action.push(0, [[0, 0, 0], [0.3, 0, 0], [0.3, 0.4, 1.0]])
    assert action_cost(a) == pytest.approx(0.2 + 0.1 * 0.7)


def test_trapezoid_time():
    # long move: cruise at 0.5 m/s, 0.5 s to accelerate and to brake
    assert trapezoid_time(1.0, 0.5, 1.0) == pytest.approx(1.0 / 0.5 + 0.5)
    # short move: triangular profile
    assert trapezoid_time(0.04, 0.5, 1.0) == pytest.approx(2 * math.sqrt(0.04))
    assert trapezoid_time(0.0, 0.5, 1.0) == 0.0


def test_robot_time_phases(small_case):
    model = RobotTimeModel()
    pick = Action.pick_place(0, small_case.start[0], small_case.goal[0])
    names = [n for n, _ in model.phases(pick, small_case)]
    assert names == ["approach", "descend", "suction_on", "lift", "transfer", "place", "release",
                     "retreat", "return"]
    push = Action.push(2, [small_case.start[2], small_case.goal[2]])
    phases = dict(model.phases(push, small_case))
    assert "drag" in phases and "transfer" not in phases
    # drag of 0.25 m at 0.1 m/s with 0.5 m/s^2: 0.25/0.1 + 0.1/0.5, or the 0.5 rad turn if longer
    assert phases["drag"] == pytest.approx(max(0.25 / 0.1 + 0.2, trapezoid_time(0.5, 1.5, 3.0)))
    assert model.action_time(push, small_case) == pytest.approx(sum(phases.values()))
    assert model.action_time(pick, small_case) == model.action_time(pick, small_case)
