"""URScript programs for the two primitives, from the same timed phase plans the
simulator executes (:func:`robot.sim.primitives.plan_action`).

A program is one ``def NAME():`` ... ``end`` block (the controller reports
``PROGRAM_XXX_STARTED NAME`` / ``PROGRAM_XXX_STOPPED NAME`` for it, which is how the
driver knows it ran). Every straight tool segment becomes ``movel(p[...], t=SECONDS)``:
the duration comes from the robot-time model, so the real motion follows the planned
timing (the controller's speed slider still scales it). Suction is a tool digital output;
``suction_on`` / ``release`` set it and hold still for the phase's seconds.

Units: URScript poses ``p[x, y, z, rx, ry, rz]`` in metres and a rotation vector (rad),
base frame; the TCP is the suction-cup tip (``set_tcp`` from the flange).
"""
from __future__ import annotations

import re
from dataclasses import dataclass

import numpy as np

from robot.sim.kinematics import matrix_to_rotvec, tool_down_pose
from robot.sim.motion import ToolWaypoint
from robot.sim.primitives import ATTACH, MOVE, RELEASE, PhasePlan

#: Program names the controller accepts (and reports back in key messages).
PROGRAM_NAME = re.compile(r"[A-Za-z_][A-Za-z0-9_]{0,30}")

#: Decimals written for poses (m, rad) and durations (s).
POSE_DECIMALS = 6
TIME_DECIMALS = 4


@dataclass(frozen=True)
class SuctionIO:
    """How the suction cup is switched: a tool digital output (or a standard one).

    Attributes:
        pin: the output number.
        tool: True for ``set_tool_digital_out``, False for ``set_standard_digital_out``.
        on_value: the output value that builds vacuum.
    """

    pin: int = 0
    tool: bool = True
    on_value: bool = True

    def command(self, on: bool) -> str:
        fn = "set_tool_digital_out" if self.tool else "set_standard_digital_out"
        value = self.on_value if on else not self.on_value
        return f"{fn}({self.pin}, {'True' if value else 'False'})"


def urscript_pose(T: np.ndarray) -> str:
    """``p[x, y, z, rx, ry, rz]`` of a ``(4, 4)`` pose (m, rotation vector rad)."""
    values = [*T[:3, 3], *matrix_to_rotvec(T[:3, :3])]
    return "p[" + ", ".join(f"{v:.{POSE_DECIMALS}f}" for v in values) + "]"


def waypoint_pose(w: ToolWaypoint) -> str:
    """The URScript pose of a downward tool waypoint."""
    return urscript_pose(tool_down_pose(*w.xyz, w.yaw))


def action_program(name: str, phases: list[PhasePlan], T_flange_tcp: np.ndarray,
                   suction: SuctionIO = SuctionIO()) -> str:
    """The URScript program that executes ``phases`` (one action's timed phase plan).

    Args:
        name: the program's name (``PROGRAM_NAME``); the driver waits for it in the
            controller's key messages.
        phases: from :func:`robot.sim.primitives.plan_action`.
        T_flange_tcp: ``(4, 4)`` the suction-cup tip in the flange frame (m).
        suction: the output that switches the cup.

    Raises:
        ValueError: a name the controller would refuse.
    """
    if not PROGRAM_NAME.fullmatch(name):
        raise ValueError(f"program name {name!r} must match {PROGRAM_NAME.pattern}")
    lines = [f"def {name}():", f"  set_tcp({urscript_pose(T_flange_tcp)})"]
    for phase in phases:
        lines.append(f"  # {phase.name}")
        if phase.kind == MOVE:
            for seg in phase.segments:
                lines.append(f"  movel({waypoint_pose(seg.end)}, "
                             f"t={max(seg.seconds, 10 ** -TIME_DECIMALS):.{TIME_DECIMALS}f})")
        elif phase.kind in (ATTACH, RELEASE):
            lines.append(f"  {suction.command(phase.kind == ATTACH)}")
            lines.append(f"  sleep({phase.seconds:.{TIME_DECIMALS}f})")
        else:
            raise ValueError(f"unknown phase kind {phase.kind!r} in phase {phase.name!r}")
    lines.append("end")
    return "\n".join(lines) + "\n"
