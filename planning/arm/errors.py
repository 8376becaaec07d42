"""The faults of a commanded arm motion that the UR5e model itself can tell.

:class:`RobotFault` is the base of every robot fault (the CLI maps it to exit code 3); it
lives here, in the bottom layer, because a pose the arm model cannot reach is a robot
fault wherever it is found (the planners' robot-time model, the reach checks, the
simulator, the URScript driver). :mod:`robot.errors` builds the rest of the hierarchy
(suction, collisions, connections, protective stops) on it.
"""
from __future__ import annotations

from planning.errors import RempError


class RobotFault(RempError):
    """The robot could not carry out a command.

    Each fault names the action (its index in the run) and the object when it concerns one.

    Attributes:
        reason: what went wrong, in a few words.
        obj: the object's name, when the fault concerns one.
        action_index: index of the action in the run, when known.
    """

    def __init__(self, reason: str, obj: str | None = None, action_index: int | None = None):
        self.reason = reason
        self.obj = obj
        self.action_index = action_index
        #: robot seconds the interrupted command had run when it failed (backends that
        #: know it set it; the run loop adds it to the run's robot time)
        self.robot_time_s = 0.0
        super().__init__(self.one_line())

    def one_line(self) -> str:
        where = []
        if self.action_index is not None:
            where.append(f"action {self.action_index}")
        if self.obj:
            where.append(f"object '{self.obj}'")
        return f"{', '.join(where)}: {self.reason}" if where else self.reason


class NoIKSolutionError(RobotFault):
    """No joint configuration reaches the commanded tool pose."""


class OutOfReachError(NoIKSolutionError):
    """The commanded tool pose lies outside the arm's reach."""


class JointLimitError(RobotFault):
    """A motion commands a joint past its position limits (names the joint)."""
