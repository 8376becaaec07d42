"""Tool-motion plans of the two primitives, timed by the robot-time model (no PyBullet).

:func:`plan_action` turns an :class:`~planning.actions.Action` into the phases that
:meth:`planning.cost.RobotTimeModel.phases` lists, in the same order and with the same
durations (s), each phase carrying the tool waypoints it moves through:

- pick-n-place: approach (home -> above the object, a joint-space transit), descend (to the top), suction_on,
  lift (to the transfer height: clear of the tallest object + ``lift_clearance`` with the
  object hanging below the cup), transfer (straight to above the goal while the wrist
  turns by the wrapped yaw change), place (down to the table), release, retreat (up to
  the approach height), return (-> home, a joint-space transit);
- push: approach, descend, suction_on, drag (through every waypoint at the top height,
  object on the table, wrist yaw following the path), release, retreat, return.

Where the cup goes: its axis at the action's seal point (:mod:`planning.seal`; object
frame, carried to the case frame by each pose, :func:`planning.seal.cup_path`), not the
object's origin; on a drag with an off-origin seal point each segment carries the held
object's origin as its ``pivot``, so that the object, not the cup, moves straight.

Tool heights: the cup tip is ``SEAL_GAP`` above the object's grasp surface
(:attr:`~planning.case.ObjectSpec.grasp_height`: its top, or a bowl's inside bottom) when
it seals, so the object hangs from the cup in the pose it had on the table. Tool yaw: the
cup is round, so the grasp yaw is free: the action's ``wrist_yaw`` when the planner chose one
so that the camera clears its neighbours (:mod:`planning.arm.tool_stack`), else the one that
centres the wrist's excursion on the home yaw (:func:`planning.cost.tool_yaws_of`). Segments flagged ``joint`` (approach and
return) are joint-space moves to their end pose (``movej``); the others are straight
tool lines (``movel``). Poses: metres and radians in the base frame.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from planning.actions import Action
from planning.arm.tool_motion import ToolWaypoint, pivot_pieces
from planning.case import PICK_PLACE, Case
from planning.cost import RobotTimeModel, tool_yaws_of, trapezoid_time
from planning.geometry import wrap_angle
from planning.seal import action_seal_point, cup_path

#: Height (m) of the cup tip above an object's grasp surface when the cup seals.
SEAL_GAP = 0.002

MOVE, ATTACH, RELEASE = "move", "attach", "release"
#: Largest wrist turn (rad) of one straight tool line of :func:`tip_lines`: a tool tip
#: 15 mm from the pivot then leaves the pivot's path by at most 0.015 mm.
PIVOT_PIECE_TURN = np.radians(5.0)


@dataclass(frozen=True)
class Segment:
    """A tool motion to ``end`` lasting ``seconds``, ramps of ``t_acc`` seconds: a straight
    tool line, or a joint-space move when ``joint``.

    ``pivot``: on a drag whose seal point is off the object's origin, ``(2,)`` the held
    object's origin in the tool frame (m): the object's origin, not the cup, moves on
    the straight line while the wrist turns (:func:`planning.arm.tool_motion.segment_samples`),
    so the object follows its planned path exactly; ``None``: the cup moves straight."""

    end: ToolWaypoint
    seconds: float
    t_acc: float
    joint: bool = False
    pivot: tuple[float, float] | None = None


@dataclass(frozen=True)
class PhasePlan:
    """One timed phase: ``kind`` is ``move`` (through ``segments``), ``attach`` or ``release``
    (the tool holds still for ``seconds``)."""

    name: str
    seconds: float
    kind: str
    segments: tuple[Segment, ...] = ()


def plan_action(action: Action, case: Case, model: RobotTimeModel) -> list[PhasePlan]:
    """The timed phases of ``action``; durations equal ``model.phases(action, case)``.

    Home and its yaw are the model's for the case's workspace."""
    obj = case.objects[action.obj]
    timing = model.phases(action, case)
    seconds = dict(timing)
    top = model.table_z + obj.grasp_height + SEAL_GAP
    above = model.table_z + model.approach_height
    home = model.home_for(case.workspace)
    home_yaw = model.home_yaw_for(case.workspace)
    tool_yaws = tool_yaws_of(action, home_yaw)
    grasp_yaw = float(tool_yaws[0])
    dyaw_total = tool_yaws - grasp_yaw
    seal = action_seal_point(action, case)
    cup = cup_path(action.path, seal)      # where the cup's axis is at each pose
    fx, fy = cup[0, :2]
    tx, ty = cup[-1, :2]
    free_acc = model.tool_speed / model.tool_accel
    rot_acc = model.wrist_speed / model.wrist_accel
    push_acc = model.push_speed / model.push_accel
    joint_acc = model.joint_speed / model.joint_accel

    def seg(x, y, z, yaw, name, t_acc=free_acc, joint=False):
        return Segment(ToolWaypoint.at(x, y, z, yaw), seconds[name], t_acc, joint)

    phases = [PhasePlan("approach", seconds["approach"], MOVE,
                        (seg(fx, fy, above, grasp_yaw, "approach", joint_acc, True),)),
              PhasePlan("descend", seconds["descend"], MOVE,
                        (seg(fx, fy, top, grasp_yaw, "descend"),)),
              PhasePlan("suction_on", seconds["suction_on"], ATTACH)]
    end_yaw = float(tool_yaws[-1])
    if action.kind == PICK_PLACE:
        tallest = max(o.height for o in case.objects)
        transfer_z = max(above, model.table_z + tallest + obj.grasp_height
                         + model.lift_clearance)
        transfer_z += SEAL_GAP
        d_xy = float(np.hypot(tx - fx, ty - fy))
        acc = free_acc if trapezoid_time(d_xy, model.tool_speed, model.tool_accel) >= \
            trapezoid_time(abs(dyaw_total[-1]), model.wrist_speed, model.wrist_accel) else rot_acc
        phases += [PhasePlan("lift", seconds["lift"], MOVE,
                             (seg(fx, fy, transfer_z, grasp_yaw, "lift"),)),
                   PhasePlan("transfer", seconds["transfer"], MOVE,
                             (Segment(ToolWaypoint.at(tx, ty, transfer_z, end_yaw),
                                      seconds["transfer"], acc),)),
                   PhasePlan("place", seconds["place"], MOVE,
                             (seg(tx, ty, top, end_yaw, "place"),)),
                   PhasePlan("release", seconds["release"], RELEASE)]
    else:
        segs = []
        pivot = None
        if seal != (0.0, 0.0):
            # the object's origin in the tool frame: R(tool yaw)^T (origin - cup), constant
            # while held (the tool turns with the object)
            rel = -np.array(seal)
            c = float(tool_yaws[0] - action.path[0, 2])     # tool yaw - object yaw
            pivot = (float(np.cos(c) * rel[0] + np.sin(c) * rel[1]),
                     float(-np.sin(c) * rel[0] + np.cos(c) * rel[1]))
        for k in range(1, len(action.path)):
            a, b = cup[k - 1], cup[k]
            d = float(np.linalg.norm(b[:2] - a[:2]))
            r = abs(float(tool_yaws[k] - tool_yaws[k - 1]))
            t_lin = trapezoid_time(d, model.push_speed, model.push_accel)
            t_rot = trapezoid_time(r, model.wrist_speed, model.wrist_accel)
            # the same floor as the time model's (wrapped turn: equal to r here)
            t_joint = model.line_joint_floor(a, b, abs(float(wrap_angle(b[2] - a[2]))))
            segs.append(Segment(ToolWaypoint.at(b[0], b[1], top, float(tool_yaws[k])),
                                max(t_lin, t_rot, t_joint),
                                push_acc if t_lin >= max(t_rot, t_joint) else rot_acc,
                                pivot=pivot))
        phases += [PhasePlan("drag", seconds["drag"], MOVE, tuple(segs)),
                   PhasePlan("release", seconds["release"], RELEASE)]
    phases += [PhasePlan("retreat", seconds["retreat"], MOVE,
                         (seg(tx, ty, above, end_yaw, "retreat"),)),
               PhasePlan("return", seconds["return"], MOVE,
                         (seg(home[0], home[1], home[2], home_yaw, "return", joint_acc, True),))]
    names = [p.name for p in phases]
    if names != [n for n, _ in timing]:
        raise ValueError(f"phase plan {names} does not match the time model {[n for n, _ in timing]}")
    return phases


def tip_lines(phases: list[PhasePlan], max_turn: float = PIVOT_PIECE_TURN) -> list[PhasePlan]:
    """``phases`` for a controller whose straight lines move the tool tip (URScript's
    ``movel``): every segment with a ``pivot`` becomes straight tip lines through the
    pivot's path (:func:`planning.arm.tool_motion.pivot_pieces`), each turning by at most
    ``max_turn`` rad and lasting its share of the segment's seconds. Phases without a
    pivot come back as they are."""
    out = []
    previous: ToolWaypoint | None = None
    for phase in phases:
        if phase.kind != MOVE or not phase.segments:
            out.append(phase)
            continue
        segments = []
        for seg in phase.segments:
            if seg.pivot is None or seg.joint or previous is None:
                segments.append(seg)
            else:
                ends = pivot_pieces(previous, seg.end, seg.pivot, max_turn)
                share = seg.seconds / len(ends)
                segments += [Segment(end, share, min(seg.t_acc, share / 2.0)) for end in ends]
            previous = seg.end
        out.append(PhasePlan(phase.name, phase.seconds, phase.kind, tuple(segments)))
    return out
