"""Joint-space transit of the UR5e between tool-down poses: which joints, and how long.

The long moves of an action (home -> above the pick, above the place -> home) and the
moves between home and the observe pose are joint-space motions (URScript ``movej``): all
joints start and stop together, the slowest one at ``joint_speed`` / ``joint_accel`` on a
trapezoidal profile, so the move lasts ``trapezoid_time(max |q1 - q0|, speed, accel)``.
The joints come from the analytic inverse kinematics of :mod:`planning.arm.kinematics` (pure
numpy) for the configured cup tip (:class:`planning.arm.tool.Tool`: the TCP's full pose in
the flange frame, the nominal 0.10 m straight tool by default), the branch chosen for
continuity: home is solved from a seed that turns with the workspace (:func:`home_seed`),
every other pose from home.

This is the one place the planner's robot-time model, the simulator, the loopback and the
real-arm programs get transit joints from, so they agree. Units: metres, radians, seconds;
positions in the robot base frame.
"""
from __future__ import annotations

from functools import lru_cache

import numpy as np

from planning.arm.kinematics import fk, ik, tool_down_pose
from planning.arm.tool import DEFAULT_TOOL, Tool
from planning.case import Workspace
from planning.cell_layout import workspace_azimuth
from planning.geometry import wrap_angle

#: Home joints (rad) of the paper's cell (workspace centre at ``PAPER_AZIMUTH``): elbow up,
#: wrist down, the shoulder turned towards the table.
PAPER_HOME_SEED = (-1.60, -1.73, -2.20, -0.81, 1.60, 0.0)
#: Direction (rad) of the paper's workspace centre ``(0.03, -0.50)`` from the base axis.
PAPER_AZIMUTH = float(np.arctan2(-0.50, 0.03))


def home_seed(workspace: Workspace) -> np.ndarray:
    """``(6,)`` IK seed (rad) for home over ``workspace``: the paper's home posture with
    the shoulder pan turned by the workspace's azimuth."""
    q = np.array(PAPER_HOME_SEED, dtype=float)
    q[0] += wrap_angle(workspace_azimuth(workspace) - PAPER_AZIMUTH)
    return q


@lru_cache(maxsize=4096)
def _tool_down_joints(x: float, y: float, z: float, yaw: float, seed: tuple,
                      tool: Tool, yaw_turn: float | None) -> tuple:
    q = ik(tool_down_pose(x, y, z, yaw), np.asarray(seed), T_flange_tool=tool.T_flange_tcp(),
           keep_branch=True, yaw_turn=yaw_turn)
    return tuple(float(v) for v in q)


def tool_down_joints(xyz, yaw: float, seed, tool: Tool = DEFAULT_TOOL,
                     seed_yaw: float | None = None) -> np.ndarray:
    """``(6,)`` joints (rad) of ``tool``'s cup tip (its TCP) at ``xyz`` (m) with the TCP's
    z axis pointing down at ``yaw`` (rad), the solution on ``seed``'s IK branch (shoulder,
    elbow, wrist) closest to it: a transit keeps the arm's posture. ``seed_yaw`` (rad, unwrapped like ``yaw``) is the tool yaw at
    ``seed``: the last wrist joint then turns by exactly the planned yaw change
    (:func:`planning.arm.kinematics.ik`'s ``yaw_turn``). Memoised on rounded inputs (1e-9).

    Raises :class:`robot.errors.OutOfReachError` / :class:`~robot.errors.NoIKSolutionError`.
    """
    r = lambda v: round(float(v), 9)  # noqa: E731 - a key normaliser
    turn = None if seed_yaw is None else r(yaw - seed_yaw)
    return np.array(_tool_down_joints(r(xyz[0]), r(xyz[1]), r(xyz[2]), r(yaw),
                                      tuple(r(v) for v in np.asarray(seed).reshape(6)),
                                      tool, turn))


def home_joints(workspace: Workspace, home_xyz, home_yaw: float,
                tool: Tool = DEFAULT_TOOL) -> np.ndarray:
    """``(6,)`` joints (rad) at home (``home_xyz`` m, ``home_yaw`` rad) over ``workspace``
    for ``tool``'s cup tip."""
    return tool_down_joints(home_xyz, home_yaw, home_seed(workspace), tool)


#: Samples of a joint interpolation used to bound the tool's speed along it.
TOOL_SPEED_SAMPLES = 32


@lru_cache(maxsize=4096)
def _tool_rate(q0: tuple, q1: tuple, tool: Tool) -> float:
    T_tool = tool.T_flange_tcp()
    a, b = np.asarray(q0), np.asarray(q1)
    s = np.linspace(0.0, 1.0, TOOL_SPEED_SAMPLES + 1)
    tips = np.array([fk(a + si * (b - a), T_flange_tool=T_tool)[:3, 3] for si in s])
    return float(np.max(np.linalg.norm(np.diff(tips, axis=0), axis=1)) * TOOL_SPEED_SAMPLES)


def tool_rate(q0, q1, tool: Tool = DEFAULT_TOOL) -> float:
    """Largest ``|dp/ds|`` (m per unit progress) of ``tool``'s cup tip along the joint
    interpolation ``q0 -> q1`` ``(6,)`` rad: the tool's peak speed is at most this times
    the peak progress rate. Finite differences over ``TOOL_SPEED_SAMPLES`` steps;
    memoised on rounded joints."""
    r = lambda q: tuple(round(float(v), 9) for v in np.asarray(q).reshape(6))  # noqa: E731
    return _tool_rate(r(q0), r(q1), tool)


def joint_spread(q0, q1) -> float:
    """Largest joint change ``max |q1 - q0|`` (rad)."""
    return float(np.max(np.abs(np.asarray(q1, dtype=float) - np.asarray(q0, dtype=float))))

