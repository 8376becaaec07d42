"""Paper costs and the robot-time model against hand-computed values."""
from __future__ import annotations

import math

import numpy as np
import pytest

from planning.actions import Action
from planning.case_io import resolve_case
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


@pytest.mark.parametrize("a, b, turn", [
    ((0.25, -0.05), (-0.05, -0.25), 0.0),     # sweeping past the base at 0.2 m
    ((0.30, -0.30), (0.10, -0.35), 2.5),      # near the base while the tool turns
    ((0.00, -0.45), (0.00, -0.75), 0.3),      # radial: only the shoulder offset term
])
def test_line_joint_floor_bounds_the_pan_and_the_last_wrist_joint(a, b, turn):
    """Joints followed along the line (the IK branch continuous from home): at the floor's
    duration and the worst rest-to-rest progress rate (2 / t), no joint of the pan and the
    last wrist turns faster than ``max_joint_rate``."""
    from planning.arm.kinematics import ik, tool_down_pose
    from planning.arm.kinematics_batch import follow_path
    from planning.arm.mounts import T_flange_tool

    model = RobotTimeModel()
    floor = model.line_joint_floor(a, b, turn)
    assert floor > 0.0
    z, yaw0 = 0.15, np.pi
    q0 = model.home_joints_for(resolve_case("demo").workspace)
    s = np.linspace(0.0, 1.0, 801)
    poses = np.array([tool_down_pose(a[0] + si * (b[0] - a[0]), a[1] + si * (b[1] - a[1]), z,
                                     yaw0 + si * turn) for si in s])
    q_start = ik(poses[0], q0, T_flange_tool=T_flange_tool())
    path = follow_path(poses, q_start, T_flange_tool=T_flange_tool())
    assert path is not None
    dq_ds = np.abs(np.diff(path, axis=0)) / np.diff(s)[:, None]
    peak = dq_ds[:, [0, 5]].max() * 2.0 / floor
    assert peak <= model.max_joint_rate * (1 + LINE_RATE_TOL)
    # and the bound is not loose by more than a factor of three
    assert peak >= model.max_joint_rate / 3


#: Relative tolerance of the finite-difference joint rates against the floor's bound.
LINE_RATE_TOL = 0.01


def test_transits_are_slowed_to_the_tool_speed_floor():
    """A transit that swings the cup far from the base: at its duration and the worst
    rest-to-rest progress rate (2 / t), the tip never exceeds ``max_transit_tool_speed``;
    a slower limit lengthens it."""
    from planning.arm.kinematics import fk
    from planning.arm.mounts import T_flange_tool
    from planning.arm.transit import tool_down_joints

    ws = resolve_case("demo").workspace
    model = RobotTimeModel()
    target, yaw = np.array([0.42, -0.76, 0.13]), np.pi + 1.5
    seconds = model.transit_time(ws, target, yaw)
    q0 = model.home_joints_for(ws)
    q1 = tool_down_joints(target, yaw, q0, seed_yaw=model.home_yaw_for(ws))
    s = np.linspace(0.0, 1.0, 2001)
    tips = np.array([fk(q0 + si * (q1 - q0), T_flange_tool=T_flange_tool())[:3, 3] for si in s])
    dp_ds = np.linalg.norm(np.diff(tips, axis=0), axis=1) / np.diff(s)
    assert dp_ds.max() * 2.0 / seconds <= model.max_transit_tool_speed * (1 + LINE_RATE_TOL)
    slow = RobotTimeModel(max_transit_tool_speed=0.3)
    assert slow.transit_time(ws, target, yaw) > seconds
