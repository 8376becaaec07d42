"""The UR5e + suction-cup body in a PyBullet world, driven kinematically.

Joint configurations ``q`` are ``(6,)`` radians. :meth:`Arm.set_joints` resets the six
joints to ``q`` and sets position-control targets at ``q`` with a high force, so the
arm holds its pose during the next physics step (the motion is kinematic; objects the
arm touches feel contact forces and the contacts are reported).
"""
from __future__ import annotations

import numpy as np

from robot.sim.ur5e_urdf import CUP_LINK, JOINT_NAMES, TOOL_LINK, write_urdf

#: Motor force (N m) holding each joint at its target during a physics step.
HOLD_FORCE = 5000.0


class Arm:
    """The robot body loaded into ``client`` (a ``BulletClient``) at the world origin."""

    def __init__(self, client, urdf_dir=None):
        self.client = client
        self.urdf_path = write_urdf(urdf_dir)
        self.body = client.loadURDF(str(self.urdf_path), basePosition=[0, 0, 0],
                                    useFixedBase=True)
        names = {client.getJointInfo(self.body, j)[12].decode(): j
                 for j in range(client.getNumJoints(self.body))}
        joint_names = {client.getJointInfo(self.body, j)[1].decode(): j
                       for j in range(client.getNumJoints(self.body))}
        self.joints = [joint_names[n] for n in JOINT_NAMES]
        self.tool_link = names[TOOL_LINK]
        self.cup_link = names[CUP_LINK]
        self.links = list(range(-1, client.getNumJoints(self.body)))
        self.q = np.zeros(6)
        for j in range(client.getNumJoints(self.body)):
            client.changeDynamics(self.body, j, linearDamping=0.0, angularDamping=0.0)

    def set_joints(self, q) -> None:
        """Put the arm at ``q`` ``(6,)`` (rad) and hold it there."""
        q = np.asarray(q, dtype=float).reshape(6)
        p = self.client
        for j, v in zip(self.joints, q):
            p.resetJointState(self.body, j, float(v), 0.0)
        p.setJointMotorControlArray(self.body, self.joints, p.POSITION_CONTROL,
                                    targetPositions=q.tolist(), forces=[HOLD_FORCE] * 6)
        self.q = q.copy()

    def link_transform(self, link: int) -> np.ndarray:
        """``(4, 4)`` world pose of ``link``'s frame (= its inertial frame here)."""
        s = self.client.getLinkState(self.body, link, computeForwardKinematics=True)
        T = np.eye(4)
        T[:3, :3] = np.asarray(self.client.getMatrixFromQuaternion(s[5])).reshape(3, 3)
        T[:3, 3] = s[4]
        return T

    def tool_transform(self) -> np.ndarray:
        """``(4, 4)`` world pose of the cup tip (TCP)."""
        return self.link_transform(self.tool_link)
