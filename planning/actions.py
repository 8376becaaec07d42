"""Manipulation actions and how they change a state.

An :class:`Action` moves one object. Both primitives are stored as a path of
SE(2) poses ``(k, 3)`` in the case frame:

- ``pick_place``: ``path = [from, to]``; the object is lifted above everything,
  so only ``to`` must be free.
- ``push``: ``path = [from, w1, ..., to]``; the object stays on the table and moves
  along straight segments between waypoints (position and yaw interpolated
  linearly, yaw along the shorter arc); every intermediate pose must be free.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from planning.case import PICK_PLACE, PUSH
from planning.geometry import wrap_angle


@dataclass(frozen=True, eq=False)
class Action:
    """One primitive applied to object ``obj`` (its index in the case).

    Attributes:
        kind: ``"pick_place"`` or ``"push"``.
        obj: object index.
        path: ``(k, 3)`` poses ``[x, y, yaw]``; ``k == 2`` for pick-n-place.
        seal_point: ``(x, y)`` (m, object frame) where the cup holds the object, as the
            planner chose it (:mod:`planning.seal`; recorded as ``seal_point`` in plans),
            or ``None``: the object's own (:func:`planning.seal.action_seal_point`).
        wrist_yaw: the tool's yaw (rad, base frame, not wrapped: the yaw the wrist turns
            to) when the cup seals, chosen so that the camera housing and the flange clear
            every object (:func:`planning.arm.tool_stack.choose_wrist_yaw`; recorded as
            ``wrist_yaw`` in plans); the tool then turns with the object. ``None``: the
            default, the wrist's excursion centred on the home yaw
            (:func:`planning.cost.action_tool_yaws`).
    """

    kind: str
    obj: int
    path: np.ndarray
    seal_point: tuple[float, float] | None = None
    wrist_yaw: float | None = None

    def __post_init__(self):
        path = np.array(self.path, dtype=float).reshape(-1, 3)
        path[:, 2] = wrap_angle(path[:, 2])
        object.__setattr__(self, "path", path)
        if self.seal_point is not None:
            x, y = (float(v) for v in self.seal_point)
            object.__setattr__(self, "seal_point", (x, y))
        if self.wrist_yaw is not None:
            object.__setattr__(self, "wrist_yaw", float(self.wrist_yaw))
        if self.kind not in (PICK_PLACE, PUSH):
            raise ValueError(f"unknown action kind {self.kind!r}")
        if len(path) < 2:
            raise ValueError("an action needs at least a from and a to pose")

    @classmethod
    def pick_place(cls, obj: int, from_pose, to_pose, seal_point=None,
                   wrist_yaw=None) -> "Action":
        return cls(PICK_PLACE, obj, np.array([from_pose, to_pose], dtype=float), seal_point,
                   wrist_yaw)

    @classmethod
    def push(cls, obj: int, path, seal_point=None, wrist_yaw=None) -> "Action":
        return cls(PUSH, obj, np.asarray(path, dtype=float), seal_point, wrist_yaw)

    @property
    def from_pose(self) -> np.ndarray:
        return self.path[0]

    @property
    def to_pose(self) -> np.ndarray:
        return self.path[-1]

    def apply(self, state: np.ndarray) -> np.ndarray:
        """The state ``(n, 3)`` after this action (a new array)."""
        out = np.array(state, dtype=float, copy=True)
        out[self.obj] = self.to_pose
        return out


def translation_length(path: np.ndarray) -> float:
    """Sum of planar segment lengths (m) of a pose path ``(k, 3)``."""
    return float(np.sum(np.linalg.norm(np.diff(path[:, :2], axis=0), axis=1)))

