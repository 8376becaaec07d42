"""The UR5e + suction-cup body in a PyBullet world, under velocity-limited joint control.

Joint configurations ``q`` are ``(6,)`` radians (the DH angles of
:mod:`planning.arm.kinematics`). The body is :mod:`robot.sim.ur5e_urdf`'s (UR's description
and meshes, our camera housing and cup), loaded half a turn about z so that the world
frame is the controller's base frame. :meth:`Arm.servo` moves the joints one physics
step towards a commanded configuration, no joint faster than its velocity limit (the
description's, pi rad/s): a motion commanded faster than the arm can follow lags, and
takes the steps it takes. :meth:`Arm.set_joints` places the arm (connect, tests). Either
way the joints are set kinematically, with their velocities, and position targets hold
them through the physics step, so objects the arm touches feel contact forces and the
contacts are reported.
"""
from __future__ import annotations

import contextlib
import tempfile

import numpy as np

from planning.arm.mounts import CUP_RADIUS
from robot.errors import JointLimitError
from robot.sim.ur5e_urdf import BASE_YAW, CUP_LINK, JOINT_NAMES, TOOL_LINK, write_urdf

#: Motor force (N m) holding each joint at its target during a physics step.
HOLD_FORCE = 5000.0
#: Slack (rad) on the joint position limits (rounding of a commanded joint at its limit).
LIMIT_SLACK = 1e-6


class Arm:
    """The robot body loaded into ``client`` (a ``BulletClient``) at the world origin.

    Attributes:
        joints: PyBullet joint indices of the six revolute joints, in DH order.
        lower, upper: ``(6,)`` joint position limits (rad), from the description.
        max_velocity: ``(6,)`` joint velocity limits (rad/s), from the description.
        link_names: link index -> name (``-1`` the base link).
        mount_links: indices of the links no joint moves (the base, its fixed frames).
        q, qd: ``(6,)`` joint positions (rad) and velocities (rad/s).
    """

    def __init__(self, client, urdf_dir=None, cup_radius: float = CUP_RADIUS, tool=None):
        """Load the arm, with a cup of ``cup_radius`` (m) on ``tool``'s TCP (the
        configured :class:`~planning.arm.tool.Tool`; ``None``: nominal), into ``client``; its URDF is
        written to ``urdf_dir`` (kept), or to a temporary folder removed once PyBullet
        has read it (the meshes stay in the description's package)."""
        self.client = client
        with contextlib.ExitStack() as stack:
            folder = urdf_dir if urdf_dir is not None else stack.enter_context(
                tempfile.TemporaryDirectory(prefix="remp_ur5e_"))
            urdf_path = write_urdf(folder, cup_radius=cup_radius, tool=tool)
            self.body = client.loadURDF(str(urdf_path), basePosition=[0, 0, 0],
                                        baseOrientation=client.getQuaternionFromEuler(
                                            [0.0, 0.0, BASE_YAW]),
                                        useFixedBase=True,
                                        flags=client.URDF_ENABLE_CACHED_GRAPHICS_SHAPES)
        info = [client.getJointInfo(self.body, j) for j in range(client.getNumJoints(self.body))]
        names = {i[12].decode(): i[0] for i in info}
        joint_index = {i[1].decode(): i[0] for i in info}
        self.joints = [joint_index[n] for n in JOINT_NAMES]
        self.lower = np.array([info[j][8] for j in self.joints])
        self.upper = np.array([info[j][9] for j in self.joints])
        self.max_velocity = np.array([info[j][11] for j in self.joints])
        self.tool_link = names[TOOL_LINK]
        self.cup_link = names[CUP_LINK]
        self.link_names = {-1: client.getBodyInfo(self.body)[0].decode(),
                           **{i[0]: i[12].decode() for i in info}}
        #: links no joint moves (the base and the frames fixed to it): they stand on the
        #: table, which they may touch
        self.mount_links = {-1}
        for i in info:  # parents come before their children in PyBullet's link order
            if i[2] == client.JOINT_FIXED and i[16] in self.mount_links:
                self.mount_links.add(i[0])
        self.links = list(range(-1, client.getNumJoints(self.body)))
        self.q = np.zeros(6)
        self.qd = np.zeros(6)
        for j in range(client.getNumJoints(self.body)):
            client.changeDynamics(self.body, j, linearDamping=0.0, angularDamping=0.0)

    def set_joints(self, q) -> None:
        """Put the arm at ``q`` ``(6,)`` (rad), at rest, and hold it there."""
        self._apply(np.asarray(q, dtype=float).reshape(6), np.zeros(6))

    def servo(self, q_cmd, dt: float) -> np.ndarray:
        """One control step of ``dt`` s towards ``q_cmd`` ``(6,)`` (rad): each joint moves
        by what is left, at most its velocity limit times ``dt``. Returns what was left
        to go afterwards ``(6,)`` (rad; zero when the arm keeps up). Raises
        :class:`~robot.errors.JointLimitError` naming the joint when ``q_cmd`` lies
        outside a joint's position limits."""
        q_cmd = np.asarray(q_cmd, dtype=float).reshape(6)
        self.check_limits(q_cmd)
        step = np.clip(q_cmd - self.q, -self.max_velocity * dt, self.max_velocity * dt)
        self._apply(self.q + step, step / dt)
        return q_cmd - self.q

    def check_limits(self, q) -> None:
        """Raise :class:`~robot.errors.JointLimitError` when ``q`` ``(6,)`` (rad) passes a
        joint's position limits."""
        q = np.asarray(q, dtype=float).reshape(6)
        over = (q < self.lower - LIMIT_SLACK) | (q > self.upper + LIMIT_SLACK)
        if over.any():
            k = int(np.flatnonzero(over)[0])
            raise JointLimitError(f"{JOINT_NAMES[k]} commanded to {q[k]:.3f} rad, outside "
                                  f"[{self.lower[k]:.3f}, {self.upper[k]:.3f}]")

    def _apply(self, q: np.ndarray, qd: np.ndarray) -> None:
        p = self.client
        for j, v, w in zip(self.joints, q, qd):
            p.resetJointState(self.body, j, float(v), float(w))
        p.setJointMotorControlArray(self.body, self.joints, p.POSITION_CONTROL,
                                    targetPositions=q.tolist(), forces=[HOLD_FORCE] * 6)
        self.q = q.copy()
        self.qd = qd.copy()

    def link_transform(self, link: int) -> np.ndarray:
        """``(4, 4)`` world pose of ``link``'s URDF frame (not its inertial frame)."""
        s = self.client.getLinkState(self.body, link, computeForwardKinematics=True)
        T = np.eye(4)
        T[:3, :3] = np.asarray(self.client.getMatrixFromQuaternion(s[5])).reshape(3, 3)
        T[:3, 3] = s[4]
        return T

    def tool_transform(self) -> np.ndarray:
        """``(4, 4)`` world pose of the cup tip (TCP)."""
        return self.link_transform(self.tool_link)
