"""URScript programs for the two primitives, from the same timed phase plans the
simulator executes (:func:`planning.arm.phases.plan_action`).

A program is one ``def NAME():`` ... ``end`` block (the controller reports
``PROGRAM_XXX_STARTED NAME`` / ``PROGRAM_XXX_STOPPED NAME`` for it, which is how the
driver knows it ran). Every straight tool segment becomes ``movel(p[...], t=SECONDS)`` and
every joint-space transit (approach, return) ``movej([q1, ..., q6], t=SECONDS)`` with the
joints of the IK branch continuous with the joints before it (from the program's start
joints, the ones the controller reports at home): the durations come from the robot-time
model, so the real motion follows the planned timing (the controller's speed slider
still scales it). Suction is a tool digital output;
``suction_on`` / ``release`` set it and hold still for the phase's seconds.

Every program starts with ``set_tcp`` (the configured tool's TCP,
:class:`planning.arm.tool.Tool`) and, when the tool's mass is configured, the payload
(:func:`payload_statement`: ``set_target_payload`` on PolyScope 5.10 and later,
``set_payload`` before); an action's program sets the tool plus the object after the
seal when the object's mass is known, and the tool alone again after the release.

Units: URScript poses ``p[x, y, z, rx, ry, rz]`` in metres and a rotation vector (rad),
base frame; the TCP is the suction-cup tip (``set_tcp`` from the flange); masses in kg,
centres of gravity in the flange frame (m).
"""
from __future__ import annotations

import dataclasses
import re
from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation

from planning.arm.kinematics import fk, ik, tool_down_pose, tool_yaw
from planning.arm.kinematics_batch import follow_path
from planning.arm.phases import ATTACH, MOVE, RELEASE, SEAL_GAP, PhasePlan, Segment
from planning.arm.tool import Payload
from planning.arm.tool_motion import ToolWaypoint
from robot.errors import NoIKSolutionError

#: Program names the controller accepts (and reports back in key messages).
PROGRAM_NAME = re.compile(r"[A-Za-z_][A-Za-z0-9_]{0,30}")

#: Decimals written for poses (m, rad) and durations (s).
POSE_DECIMALS = 6
TIME_DECIMALS = 4
#: Tool acceleration (m/s^2) of the press's final approach (``action_program``).
PRESS_ACCEL = 0.5
#: PolyScope from which the payload is set with ``set_target_payload`` (``set_payload``
#: is deprecated there).
TARGET_PAYLOAD_SINCE = (5, 10)


def payload_function(version: tuple[int, ...] | None) -> str:
    """``set_target_payload`` for PolyScope ``version`` 5.10 and later, ``set_payload``
    before (and when the version is unknown: every PolyScope 5 accepts it)."""
    if version is not None and tuple(version[:2]) >= TARGET_PAYLOAD_SINCE:
        return "set_target_payload"
    return "set_payload"


def payload_statement(payload: Payload, version: tuple[int, ...] | None) -> str:
    """``set_target_payload(m, [cx, cy, cz])`` or ``set_payload(...)``
    (:func:`payload_function`): mass in kg, centre of gravity in the flange frame (m),
    ``POSE_DECIMALS`` decimals."""
    c = payload.cog_m
    return (f"{payload_function(version)}({payload.mass_kg:.{POSE_DECIMALS}f}, "
            f"[{c[0]:.{POSE_DECIMALS}f}, {c[1]:.{POSE_DECIMALS}f}, {c[2]:.{POSE_DECIMALS}f}])")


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
    values = [*T[:3, 3], *Rotation.from_matrix(T[:3, :3]).as_rotvec()]
    return "p[" + ", ".join(f"{v:.{POSE_DECIMALS}f}" for v in values) + "]"


def waypoint_pose(w: ToolWaypoint) -> str:
    """The URScript pose of a downward tool waypoint."""
    return urscript_pose(tool_down_pose(*w.xyz, w.yaw))


def urscript_joints(q: np.ndarray) -> str:
    """``[q1, ..., q6]`` of a joint configuration ``(6,)`` (rad)."""
    return "[" + ", ".join(f"{v:.{POSE_DECIMALS}f}" for v in np.asarray(q).reshape(6)) + "]"


def movej_joints(q: np.ndarray, seconds: float) -> str:
    """``movej([q], t=seconds)``: a joint-space move to ``q`` ``(6,)`` rad."""
    return f"movej({urscript_joints(q)}, t={max(seconds, 10 ** -TIME_DECIMALS):.{TIME_DECIMALS}f})"


#: Sampling (m, rad) of a straight tool line when following its joints.
LINE_STEP_M = 0.005
LINE_STEP_RAD = 0.02


def _joints_after(seg, previous: ToolWaypoint | None, q: np.ndarray,
                  T_flange_tcp: np.ndarray) -> np.ndarray:
    """``(6,)`` joints (rad) at the end of ``seg`` from joints ``q`` at ``previous``.

    A joint-space segment's target is the IK solution on ``q``'s branch closest to it
    (the arm keeps its posture); a straight line is followed sample by sample, as the controller moves
    along it, so that a long drag or turn ends on the branch the arm is really on (the
    solution closest to the start can be another branch, or the last wrist joint a turn
    away). Raises :class:`~robot.errors.NoIKSolutionError` when the line leaves the
    reachable set."""
    end = tool_down_pose(*seg.end.xyz, seg.end.yaw)
    if seg.joint or previous is None:
        turn = None if previous is None else seg.end.yaw - previous.yaw
        return ik(end, q, T_flange_tool=T_flange_tcp, keep_branch=True, yaw_turn=turn)
    d = float(np.linalg.norm(seg.end.xyz - previous.xyz))
    turn = abs(float(seg.end.yaw - previous.yaw))
    n = max(2, int(np.ceil(max(d / LINE_STEP_M, turn / LINE_STEP_RAD))) + 1)
    s = np.linspace(0.0, 1.0, n)
    poses = np.array([tool_down_pose(*(previous.xyz + si * (seg.end.xyz - previous.xyz)),
                                     previous.yaw + si * (seg.end.yaw - previous.yaw))
                      for si in s])
    path = follow_path(poses, q, T_flange_tool=T_flange_tcp)
    if path is None:
        raise NoIKSolutionError(f"the straight line to {np.round(seg.end.xyz, 3).tolist()} "
                                "leaves the arm's reach")
    return path[-1]


def action_program(name: str, phases: list[PhasePlan], T_flange_tcp: np.ndarray,
                   suction: SuctionIO = SuctionIO(), q_start: np.ndarray | None = None,
                   start_yaw: float | None = None,
                   payloads: tuple[str, str] | None = None,
                   press: tuple[float, float] | None = None) -> str:
    """The URScript program that executes ``phases`` (one action's timed phase plan).

    Args:
        name: the program's name (``PROGRAM_NAME``); the driver waits for it in the
            controller's key messages.
        phases: from :func:`planning.arm.phases.plan_action`.
        T_flange_tcp: ``(4, 4)`` the suction-cup tip in the flange frame (m).
        suction: the output that switches the cup.
        q_start: ``(6,)`` joints (rad) the program starts from (the arm at home); the
            joint targets of the transits follow the IK branch from there. Required
            when a phase has a joint segment.
        start_yaw: the tool yaw (rad) at ``q_start`` in the phase plan's unwrapped yaws
            (the home yaw :func:`planning.arm.phases.plan_action` planned from); the
            transits' last wrist joint then turns by exactly the planned yaw change.
            ``None``: the yaw of the plan's last waypoint (its return home).
        payloads: the payload statements (:func:`payload_statement`) of the tool alone,
            sent after ``set_tcp`` and after the release, and of the tool with the
            object, sent after the seal; ``None``: no payload is set.
        press: ``(depth m, speed m/s)``: after the descent (which stops ``SEAL_GAP`` above
            the grasp surface) a speed-limited final approach, ``movel(..., a=PRESS_ACCEL,
            v=speed)``, straight down to ``depth`` below the surface (the
            configuration's ``suction.press_depth_m``, ``suction.press_speed_mps``); the
            lift or the drag starts from there. ``None``: no press.

    Raises:
        ValueError: a name the controller would refuse, or joint segments without
            ``q_start``.
        robot.errors.OutOfReachError, NoIKSolutionError: a waypoint the arm cannot reach.
    """
    _check_name(name)
    body = _action_body(phases, T_flange_tcp, suction, q_start, start_yaw, payloads, press)
    head = [f"  set_tcp({urscript_pose(T_flange_tcp)})"]
    if payloads is not None:
        head.append(f"  {payloads[0]}")
    lines = [f"def {name}():", *head, *(line for _, part in body for line in part), "end"]
    return "\n".join(lines) + "\n"


#: The programs an action is split into when the vacuum input is read
#: (:func:`action_programs`): their labels (in the program names) and the phase kinds or
#: names that open each one.
SEAL_PART, CARRY_PART, RELEASE_PART = "action", "carry", "release"


@dataclass(frozen=True)
class ProgramPart:
    """One of the programs of a split action (:func:`action_programs`).

    Attributes:
        label: ``SEAL_PART`` (approach, descent, press, seal), ``CARRY_PART`` (lift,
            transfer and place, or the drag: the object held) or ``RELEASE_PART``
            (release, retreat, return).
        phases: the names of its phases, in order.
        body: its statements (indented lines) after its ``set_tcp`` and payload.
        head: the ``set_tcp`` and payload lines it starts with.
        waypoints: ``(k, 3)`` the cup tip's positions (m, base frame) at its start and
            at the end of each of its straight or joint segments, and ``segment_phases``
            the phase each segment (from waypoint k to k + 1) belongs to: where a fault
            seen at some tool position happened (:meth:`phase_at`).
    """

    label: str
    phases: tuple[str, ...]
    head: tuple[str, ...]
    body: tuple[str, ...]
    waypoints: np.ndarray
    segment_phases: tuple[str, ...]

    def text(self, name: str) -> str:
        """The program, named ``name``."""
        _check_name(name)
        return "\n".join([f"def {name}():", *self.head, *self.body, "end"]) + "\n"

    def phase_at(self, xyz) -> str:
        """The phase of the segment nearest to the tool position ``xyz`` (m), or the
        part's last phase when it has no segment."""
        if not self.segment_phases:
            return self.phases[-1]
        p = np.asarray(xyz, dtype=float)
        a, b = self.waypoints[:-1], self.waypoints[1:]
        d = b - a
        length2 = np.maximum(np.einsum("ij,ij->i", d, d), 1e-18)
        s = np.clip(np.einsum("ij,ij->i", p - a, d) / length2, 0.0, 1.0)
        gap = np.linalg.norm(a + s[:, None] * d - p, axis=1)
        return self.segment_phases[int(np.argmin(gap))]


def action_programs(phases: list[PhasePlan], T_flange_tcp: np.ndarray,
                    suction: SuctionIO = SuctionIO(), q_start: np.ndarray | None = None,
                    start_yaw: float | None = None,
                    payloads: tuple[str, str] | None = None,
                    press: tuple[float, float] | None = None) -> list[ProgramPart]:
    """The statements of :func:`action_program` split at the seal and at the release
    into three programs (``ur5e.vacuum_input``: the driver reads the vacuum input from
    the robot state between them and watches it during the middle one): up to the end
    of the seal phase (the cup switched on and its wait), the carry (lift, transfer and
    place, or the drag) and the rest (release, retreat, return). Each starts with
    ``set_tcp`` and, with ``payloads``, the payload of what the cup holds at its start
    (the tool alone, then the tool and the object). The statements are those of the
    single program, in the same order; arguments as :func:`action_program`'s."""
    body = _action_body(phases, T_flange_tcp, suction, q_start, start_yaw, payloads, press)
    tips = _segment_tips(phases, T_flange_tcp, q_start, press)
    kinds = {p.name: p.kind for p in phases}
    labels, label = [], SEAL_PART
    for phase in phases:
        if label == SEAL_PART and labels and kinds[labels[-1][0]] == ATTACH:
            label = CARRY_PART
        if phase.kind == RELEASE:
            label = RELEASE_PART
        labels.append((phase.name, label))
    parts = []
    for k, part in enumerate((SEAL_PART, CARRY_PART, RELEASE_PART)):
        names = tuple(n for n, lab in labels if lab == part)
        lines = tuple(line for n, chunk in body if n in names for line in chunk)
        head = [f"  set_tcp({urscript_pose(T_flange_tcp)})"]
        if payloads is not None:
            head.append(f"  {payloads[0] if k == 0 else payloads[1]}")
        idx = [i for i, (n, _) in enumerate(tips) if n in names]
        if idx and idx[0] > 0:  # the part starts where the segment before it ended
            points, segment_phases = [tips[idx[0] - 1][1]] + [tips[i][1] for i in idx], \
                [tips[i][0] for i in idx]
        else:
            points, segment_phases = [tips[i][1] for i in idx], [tips[i][0] for i in idx[1:]]
        parts.append(ProgramPart(part, names, tuple(head), lines,
                                 np.array(points, dtype=float).reshape(-1, 3),
                                 tuple(segment_phases)))
    return parts


def _check_name(name: str) -> None:
    if not PROGRAM_NAME.fullmatch(name):
        raise ValueError(f"program name {name!r} must match {PROGRAM_NAME.pattern}")


def _segment_tips(phases: list[PhasePlan], T_flange_tcp: np.ndarray,
                  q_start: np.ndarray | None, press: tuple[float, float] | None):
    """``[(phase name or None for the start, (3,) cup-tip position m)]``: the program's
    start (home, from ``q_start``) and the end of every segment, in order."""
    tips = []
    if q_start is not None:
        q = np.asarray(q_start, dtype=float).reshape(6)
        tips.append((None, (fk(q) @ T_flange_tcp)[:3, 3].copy()))
    for phase in phases:
        if phase.kind == MOVE and phase.name == "descend" and press is not None:
            phase = _with_press(phase, *press)
        for seg in phase.segments if phase.kind == MOVE else ():
            tips.append((phase.name, np.asarray(seg.end.xyz, dtype=float).copy()))
    return tips


def _action_body(phases: list[PhasePlan], T_flange_tcp: np.ndarray, suction: SuctionIO,
                 q_start: np.ndarray | None, start_yaw: float | None,
                 payloads: tuple[str, str] | None,
                 press: tuple[float, float] | None) -> list[tuple[str, list[str]]]:
    """``[(phase name, its indented lines)]`` of an action's program, after the
    ``set_tcp`` and payload it starts with (:func:`action_program`)."""
    q = None if q_start is None else np.asarray(q_start, dtype=float).reshape(6)
    previous: ToolWaypoint | None = None
    if q is not None:
        if start_yaw is None:
            # a phase plan starts and ends at home: its last waypoint has the home yaw
            moves = [p for p in phases if p.kind == MOVE and p.segments]
            start_yaw = moves[-1].segments[-1].end.yaw if moves else tool_yaw(fk(q) @ T_flange_tcp)
        previous = ToolWaypoint((fk(q) @ T_flange_tcp)[:3, 3].copy(), float(start_yaw))
    out = []
    for phase in phases:
        lines = [f"  # {phase.name}"]
        out.append((phase.name, lines))
        if phase.kind == MOVE and phase.name == "descend" and press is not None:
            phase = _with_press(phase, *press)
        if phase.kind == MOVE:
            for seg in phase.segments:
                if q is not None:
                    q = _joints_after(seg, previous, q, T_flange_tcp)
                previous = seg.end
                if seg.joint:
                    if q is None:
                        raise ValueError(f"phase {phase.name!r} is a joint move: q_start is needed")
                    lines.append(f"  {movej_joints(q, seg.seconds)}")
                elif isinstance(seg, PressSegment):  # speed-limited, timed by the controller
                    lines.append(f"  movel({waypoint_pose(seg.end)}, a={PRESS_ACCEL}, "
                                 f"v={seg.speed:.{TIME_DECIMALS + 2}f})")
                else:
                    lines.append(f"  movel({waypoint_pose(seg.end)}, "
                                 f"t={max(seg.seconds, 10 ** -TIME_DECIMALS):.{TIME_DECIMALS}f})")
        elif phase.kind in (ATTACH, RELEASE):
            lines.append(f"  {suction.command(phase.kind == ATTACH)}")
            lines.append(f"  sleep({phase.seconds:.{TIME_DECIMALS}f})")
            if payloads is not None:
                lines.append(f"  {payloads[1] if phase.kind == ATTACH else payloads[0]}")
        else:
            raise ValueError(f"unknown phase kind {phase.kind!r} in phase {phase.name!r}")
    return out


@dataclass(frozen=True)
class PressSegment(Segment):
    """The press's final approach: a straight line at ``speed`` (m/s), untimed (the
    controller's trapezoid at ``PRESS_ACCEL``)."""

    speed: float = 0.0


def _with_press(phase: PhasePlan, depth: float, speed: float) -> PhasePlan:
    """``phase`` (the descent) followed by the press: straight down to ``depth`` (m)
    below the grasp surface at ``speed`` (m/s)."""
    end = phase.segments[-1].end
    pressed = ToolWaypoint.at(end.xyz[0], end.xyz[1], end.xyz[2] - SEAL_GAP - depth, end.yaw)
    press = PressSegment(pressed, 0.0, 0.0, speed=speed)
    return dataclasses.replace(phase, segments=phase.segments + (press,))


_MOTION = re.compile(r"^(\s*)(movel|movej)\((.*)\)\s*$")
_KEYWORD = re.compile(r"\b([atv])=([0-9.eE+-]+)")


def scale_motions(text: str, fraction: float) -> str:
    """``text`` with every ``movel``/``movej`` slowed to ``fraction`` (0 < f <= 1) of its
    speed (``ur5e.speed_fraction``): a timed motion's ``t`` (s) divided by ``f`` (its
    speeds scale by f, its accelerations by f^2), an untimed one's ``v`` multiplied by
    ``f`` and its ``a`` by f^2. Other statements (sleeps, outputs) are unchanged.

    Raises:
        ValueError: ``fraction`` outside (0, 1], or an untimed motion without explicit
            ``a`` and ``v`` (this driver sends none).
    """
    if not 0.0 < fraction <= 1.0:
        raise ValueError(f"speed fraction {fraction!r} outside (0, 1]")
    if fraction == 1.0:
        return text

    def scaled(key: str, value: str) -> str:
        x = float(value)
        if key == "t":
            return f"t={x / fraction:.{TIME_DECIMALS}f}"
        return f"{key}={x * (fraction if key == 'v' else fraction ** 2):.{TIME_DECIMALS + 2}f}"

    lines = []
    for line in text.split("\n"):
        m = _MOTION.match(line)
        if m is not None:
            keys = {k for k, _ in _KEYWORD.findall(m.group(3))}
            if "t" not in keys and not {"a", "v"} <= keys:
                raise ValueError(f"cannot scale an untimed motion without a= and v=: {line.strip()}")
            timed = "t" in keys
            line = _KEYWORD.sub(lambda g: scaled(g.group(1), g.group(2))
                                if (g.group(1) == "t") == timed else g.group(0), line)
        lines.append(line)
    return "\n".join(lines)
