"""UR5e kinematics: FK against a real controller's joint/pose pair, IK round trips, and the
PyBullet model's link poses against the FK."""
from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from planning.arm import kinematics as K
from planning.arm.kinematics import fk, ik, tool_down_pose
from robot.errors import NoIKSolutionError, OutOfReachError

#: FK must reproduce the controller's TCP pose within this (m, and rad for the rotation);
#: the recorded joint angles carry 4 decimals, the pose 5.
FK_FIXTURE_TOL = 5e-5
#: IK o FK round trip tolerance (m / unitless matrix entries).
ROUND_TRIP_TOL = 1e-8

# The UR5e test vector of UniversalRobots/Universal_Robots_Client_Library
# (tests/test_primary_parser.cpp, a URSim 5.8 ROBOT_STATE message): joint data q_actual and
# the cartesian-info TCP pose (zero TCP offset), as published in that library.
Q_ACTUAL = [-1.6007, -1.7271, -2.2030, -0.8080, 1.5951, -0.0310]
TCP_POSE = [-0.14397, -0.43562, 0.20203, -0.00122, 3.11628, 0.03889]


def test_fk_matches_the_controller_test_vector():
    T = K.fk(Q_ACTUAL)
    assert np.allclose(T[:3, 3], TCP_POSE[:3], atol=FK_FIXTURE_TOL)
    R_ref = Rotation.from_rotvec(TCP_POSE[3:]).as_matrix()
    assert Rotation.from_matrix(R_ref.T @ T[:3, :3]).magnitude() < FK_FIXTURE_TOL


def test_ik_fk_round_trip_on_random_configurations():
    rng = np.random.default_rng(0)
    for _ in range(300):
        q = rng.uniform(-np.pi, np.pi, 6)
        T = K.fk(q)
        sols = K.ik_all(T)
        assert 1 <= len(sols) <= 8
        for s in sols:
            assert np.max(np.abs(K.fk(s)[:3] - T[:3])) < ROUND_TRIP_TOL
        # the configuration itself is among the solutions (modulo 2 pi)
        assert any(np.allclose(np.cos(s - q), 1.0, atol=1e-9) and
                   np.allclose(np.sin(s - q), 0.0, atol=1e-6) for s in sols)
        # the seeded solver returns the solution closest to the seed: the configuration
        # itself, unless near the elbow / wrist singularities another one is as close
        seed = q + rng.uniform(-0.05, 0.05, 6)
        s = K.ik(T, seed)
        assert np.max(np.abs(s - seed)) <= np.max(np.abs(q - seed)) + 1e-9
        if abs(np.sin(q[2])) > 0.1 and abs(np.sin(q[4])) > 0.1:
            assert np.allclose(s, q, atol=1e-6)


def test_ik_respects_joint_limits_and_tool_offset():
    T_tool = np.eye(4)
    T_tool[2, 3] = 0.1
    q = np.array([-1.6, -1.7, -2.2, -0.8, 1.6, 5.5])   # q6 near its +2 pi limit
    T = K.fk(q, T_flange_tool=T_tool)
    s = K.ik(T, q, T_flange_tool=T_tool)
    assert np.allclose(s, q, atol=1e-6)
    assert np.all(s <= K.UR5E_UPPER) and np.all(s >= K.UR5E_LOWER)


def test_ik_out_of_reach_and_branch_change():
    with pytest.raises(OutOfReachError):
        K.ik(K.tool_down_pose(1.2, -0.5, 0.1, 0.0), np.zeros(6))
    with pytest.raises(OutOfReachError):
        K.ik(K.tool_down_pose(0.0, -0.05, 0.3, 0.0), np.zeros(6))   # inside the shoulder offset
    q = np.array([-1.6, -1.7, -2.2, -0.8, 1.6, 0.0])
    T = K.fk(q)
    with pytest.raises(NoIKSolutionError):
        K.ik(T, q + 0.5, max_joint_step=0.1)


def test_tool_down_pose_yaw():
    for yaw in (-3.0, -1.0, 0.0, 0.7, 3.1):
        T = K.tool_down_pose(0.1, -0.5, 0.2, yaw)
        assert np.allclose(T[:3, 2], [0, 0, -1])
        assert np.isclose(K.tool_yaw(T), yaw)
        assert np.isclose(np.linalg.det(T[:3, :3]), 1.0)


def test_pybullet_model_matches_fk():
    pb = pytest.importorskip("pybullet")
    from pybullet_utils import bullet_client

    from planning.arm.mounts import T_flange_tool
    from robot.sim.arm import Arm

    client = bullet_client.BulletClient(connection_mode=pb.DIRECT)
    try:
        arm = Arm(client)
        rng = np.random.default_rng(1)
        flange = [client.getJointInfo(arm.body, j)[12].decode()
                  for j in range(client.getNumJoints(arm.body))].index("tool0")
        for _ in range(10):
            q = rng.uniform(-np.pi, np.pi, 6)
            arm.set_joints(q)
            dp, dr = K.pose_error(arm.link_transform(flange), K.fk(q))
            assert dp < 1e-6 and dr < 1e-6
            dp, dr = K.pose_error(arm.tool_transform(), K.fk(q, T_flange_tool=T_flange_tool()))
            assert dp < 1e-6 and dr < 1e-6
    finally:
        client.disconnect()


def test_transit_keeps_the_branch_and_turns_the_wrist_as_planned():
    """case_5_4 of the paper: a push whose tool turns a whole turn, so the grasp yaw lies
    half a turn from home. The IK solution nearest home in the joints swings the shoulder
    over (another branch); the transit keeps home's branch, and with the planned yaw
    change the last wrist joint lands where the turn still fits its +-2 pi range."""
    from planning.arm.kinematics import branch_of
    from planning.arm.mounts import T_flange_tool

    tool = T_flange_tool()
    q_home = ik(tool_down_pose(0.03, -0.50, 0.45, np.pi), [-1.6, -1.73, -2.2, -0.81, 1.6, 0.0],
                T_flange_tool=tool)
    grasp_yaw = np.pi + np.pi          # centred on home for a -2 pi excursion
    target = tool_down_pose(-0.185, -0.530, 0.13, grasp_yaw)
    nearest = ik(target, q_home, T_flange_tool=tool)
    assert branch_of(nearest) != branch_of(q_home)
    kept = ik(target, q_home, T_flange_tool=tool, keep_branch=True,
              yaw_turn=grasp_yaw - np.pi)
    assert branch_of(kept) == branch_of(q_home)
    np.testing.assert_allclose(fk(kept, T_flange_tool=tool), target, atol=1e-9)
    # tool yaw = q1 - q6 + const on a branch: q6 follows the planned (unwrapped) turn
    assert kept[5] == pytest.approx(q_home[5] + (kept[0] - q_home[0]) - (grasp_yaw - np.pi))
    # so the whole -2 pi drag that follows stays inside the joint's range
    assert -2 * np.pi <= kept[5] + 2 * np.pi <= 2 * np.pi


def test_the_arm_leaves_no_urdf_folder_behind_and_its_cup_is_the_configured_one(
        tmp_path, monkeypatch):
    pb = pytest.importorskip("pybullet")
    import tempfile

    from pybullet_utils import bullet_client

    from robot.sim.arm import Arm
    from robot.sim.ur5e_urdf import urdf_text

    monkeypatch.setattr(tempfile, "tempdir", str(tmp_path))  # this test's own temp folder
    radius = 0.012  # m: a 24 mm cup
    assert '<cylinder radius="0.012000"' in urdf_text(cup_radius=radius)
    client = bullet_client.BulletClient(connection_mode=pb.DIRECT)
    try:
        Arm(client, cup_radius=radius)
    finally:
        client.disconnect()
    assert list(tmp_path.glob("remp_ur5e_*")) == []
