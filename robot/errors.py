"""Typed robot faults (the CLI maps every :class:`RobotFault` to exit code 3).

The base and the faults the arm model can tell (no IK solution, joint limits) are
:mod:`planning.arm.errors`; this module adds what only a robot can report.

Each fault names the action (its index in the run) and the object when it concerns one.
"""
from __future__ import annotations

from planning.arm.errors import JointLimitError, NoIKSolutionError, OutOfReachError, RobotFault

__all__ = ["RobotFault", "NoIKSolutionError", "OutOfReachError", "JointLimitError",
           "SuctionLostError", "SuctionMissError", "ObjectDroppedError",
           "ObjectLeftWorkspaceError", "UnexpectedCollisionError", "ConnectionLostError",
           "ProtectiveStopError", "ProtocolError", "EnvelopeViolation"]


class SuctionLostError(RobotFault):
    """The suction cup lost (or never made) its grip on the object."""


class SuctionMissError(SuctionLostError):
    """The cup did not seal on the object (no vacuum): the object was not lifted.

    Attributes:
        cause: why, where the backend can tell: ``"geometry"`` (the cup overhangs the
            flat top or the top is tilted where it came down: trying the same point
            again gives the same refusal), ``"too_heavy"`` (sealed, but the cup cannot
            lift the object); ``None``: unknown (no vacuum, an injected miss). The run
            loop re-plans a deterministic cause differently (``docs/recovery.md``).
        landed_xy: where the cup's axis came down, ``(x, y)`` (m) in the object's true
            frame, where the backend knows it (the simulator); ``None`` otherwise.
    """

    cause: str | None = None
    landed_xy: tuple[float, float] | None = None


class ObjectDroppedError(SuctionLostError):
    """The object fell from the cup (or the seal broke) after it had been gripped."""


class ObjectLeftWorkspaceError(RobotFault):
    """An object ended outside the workspace (fell off, was dragged out)."""


class UnexpectedCollisionError(RobotFault):
    """The arm or the carried object touched something it should not have.

    Attributes:
        link: the arm's link that touched (``forearm_link``, ``camera``, ...), or ``None``
            when it was the carried object.
        hit: what it touched (an object's name, or ``table``).
    """

    def __init__(self, reason: str, obj: str | None = None, action_index: int | None = None,
                 link: str | None = None, hit: str | None = None):
        self.link, self.hit = link, hit
        super().__init__(reason, obj=obj, action_index=action_index)


class ConnectionLostError(RobotFault):
    """The connection to the robot controller dropped."""


class ProtectiveStopError(RobotFault):
    """The controller entered a protective stop."""


class ProtocolError(RobotFault):
    """The controller sent bytes that do not frame or parse (names the message and field)."""


class EnvelopeViolation(RobotFault):
    """A program leaves the configured safety envelope, or cannot be checked against it
    (:mod:`robot.ur.envelope`); it was not sent.

    Attributes:
        program: the program's name (its ``def`` line).
        line: the statement's line number in the program text (1 is the ``def`` line).
        statement: the statement's text (shortened when long).
        what: what was exceeded, with the value and the limit, or why the statement
            cannot be checked.
    """

    def __init__(self, program: str, line: int, statement: str, what: str,
                 obj: str | None = None, action_index: int | None = None):
        self.program, self.line, self.statement, self.what = program, int(line), statement, what
        super().__init__(f"program {program}, line {self.line} {statement}: {what}", obj,
                         action_index)

    def __reduce__(self):
        return (type(self), (self.program, self.line, self.statement, self.what, self.obj,
                             self.action_index))
