"""The suction cup: a fixed PyBullet constraint between the cup tip and an object.

:meth:`Suction.attach` looks for the object's surface within ``SEAL_RANGE`` of the cup
(PyBullet closest points) and, when found, fixes the object to the tool link in its
current relative pose; :meth:`Suction.release` removes the constraint. Distances in
metres, forces in newtons.
"""
from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

from robot.errors import ObjectDroppedError, SuctionMissError

#: The cup seals when an object's surface is within this distance (m) of the cup.
SEAL_RANGE = 0.004
#: Largest force (N) the vacuum constraint applies.
SUCTION_MAX_FORCE = 800.0
#: Error reduction parameter of the constraint (unitless, 0..1).
SUCTION_ERP = 0.8
#: Drift (m) of the object from its attached pose beyond which the grip counts as lost.
SUCTION_DRIFT_TOL = 0.01


def _T(pos, quat, client) -> np.ndarray:
    T = np.eye(4)
    T[:3, :3] = np.asarray(client.getMatrixFromQuaternion(quat)).reshape(3, 3)
    T[:3, 3] = pos
    return T


class Suction:
    """The vacuum gripper of ``arm`` (a :class:`robot.sim.arm.Arm`) in ``client``."""

    def __init__(self, client, arm):
        self.client = client
        self.arm = arm
        self.constraint: int | None = None
        self.held: int | None = None
        self._T_tool_obj: np.ndarray | None = None

    def _body_T(self, body: int) -> np.ndarray:
        pos, quat = self.client.getBasePositionAndOrientation(body)
        return _T(pos, quat, self.client)

    def in_contact(self, body: int) -> bool:
        """True when ``body`` is within ``SEAL_RANGE`` of the cup."""
        pts = self.client.getClosestPoints(self.arm.body, body, SEAL_RANGE,
                                           linkIndexA=self.arm.cup_link)
        return len(pts) > 0

    def attach(self, body: int, name: str | None = None) -> None:
        """Seal on ``body``; raises :class:`SuctionMissError` when it is not under the cup."""
        if self.held is not None:
            self.release()
        if not self.in_contact(body):
            raise SuctionMissError("no object under the suction cup", obj=name)
        T_tool = self.arm.tool_transform()
        T_tool_obj = np.linalg.inv(T_tool) @ self._body_T(body)
        q = Rotation.from_matrix(T_tool_obj[:3, :3]).as_quat().tolist()
        p = self.client
        self.constraint = p.createConstraint(
            self.arm.body, self.arm.tool_link, body, -1, p.JOINT_FIXED, [0, 0, 0],
            parentFramePosition=T_tool_obj[:3, 3].tolist(), childFramePosition=[0, 0, 0],
            parentFrameOrientation=q, childFrameOrientation=[0, 0, 0, 1])
        p.changeConstraint(self.constraint, maxForce=SUCTION_MAX_FORCE, erp=SUCTION_ERP)
        self.held = body
        self._T_tool_obj = T_tool_obj

    def drift(self) -> float:
        """Distance (m) of the held object from where the constraint holds it (0 if none)."""
        if self.held is None:
            return 0.0
        want = self.arm.tool_transform() @ self._T_tool_obj
        return float(np.linalg.norm(self._body_T(self.held)[:3, 3] - want[:3, 3]))

    def check(self, name: str | None = None) -> None:
        """Raise :class:`ObjectDroppedError` when the held object slipped from the cup."""
        if self.held is None:
            raise ObjectDroppedError("the suction cup holds nothing", obj=name)
        d = self.drift()
        if d > SUCTION_DRIFT_TOL:
            raise ObjectDroppedError(f"object slipped {d * 1000:.1f} mm from the cup", obj=name)

    def release(self) -> None:
        """Switch the vacuum off (idempotent)."""
        if self.constraint is not None:
            self.client.removeConstraint(self.constraint)
        self.constraint = None
        self.held = None
        self._T_tool_obj = None
