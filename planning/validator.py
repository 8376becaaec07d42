"""Independent plan validator: replays a plan with the true footprints.

It shares no code with the planners beyond the case model, the geometry
primitives and the swept-path sampler, and checks every rule of
``outputs.md``: each action moves an object that exists, with a primitive the
object allows, from the pose the object is at; a pick-n-place lands on a free
pose inside the workspace; no push segment turns by 179 degrees or more between
two waypoints (``sweep.MAX_SEGMENT_TURN``: at half a turn both arcs are the shorter
one, and a simulator or an arm may turn either way); every sampled pose of every
push segment is free; a recorded ``seal_point`` leaves the cup the margin the seal needs
(:mod:`planning.seal`: its distance to the flat top's outline, less the cup's reach, at
least the tolerance of the :class:`~planning.seal.SealCheck` given: the default cup's
unless the caller passes the configured one); the tool stack (the cup, the flange and
the camera housing at the camera mount of the :class:`~planning.arm.tool_stack.ToolStack`
given: the nominal mount unless the caller passes the configured or calibrated one) clears
every object through each action at its recorded ``wrist_yaw`` (the default yaw when it
has none); the declared ``solved`` flag, costs and totals are true. It shares the
seal-region geometry of :mod:`planning.seal` and the tool-stack geometry of
:mod:`planning.arm.tool_stack` too (the planners use the latter to choose the yaw).
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from planning.actions import Action
from planning.arm.tool_stack import DEFAULT_STACK, ToolStack, action_clearance
from planning.case import PICK_PLACE, Case
from planning.cost import action_cost
from planning.geometry import any_collision, inside_workspace, wrap_angle
from planning.motion.sweep import MAX_SEGMENT_TURN, SWEEP_STEP, first_collision, segment_turns
from planning.seal import DEFAULT_SEAL_CHECK, SealCheck, seal_margin

#: How far (m) an action's ``from`` may be from the object's current position.
FROM_POSITION_TOL = 1e-6
#: How far (rad) an action's ``from`` yaw may be from the object's current yaw.
FROM_YAW_TOL = 1e-6
#: Allowed difference between a declared and a recomputed cost (paper units).
COST_TOL = 1e-6
#: How far (m) a seal point's margin may fall short of the tolerance (rounding of the
#: recorded point).
SEAL_MARGIN_TOL = 1e-6


@dataclass
class ValidationReport:
    """Outcome of :func:`validate_actions`. ``errors`` are one-line messages."""

    valid: bool
    solved: bool
    final_state: np.ndarray
    errors: list[str] = field(default_factory=list)
    actions_checked: int = 0


def _check_action(case: Case, state: np.ndarray, k: int, action: Action,
                  max_step: float, seal: SealCheck, stack: ToolStack) -> str | None:
    err = _check_geometry(case, state, k, action, max_step, seal)
    if err is not None:
        return err
    clear = action_clearance(action, case, state, stack)
    if not clear.ok:
        yaw = "its wrist yaw" if action.wrist_yaw is None else \
            f"wrist yaw {np.degrees(action.wrist_yaw):.1f} deg"
        return (f"action {k} ({action.kind} {case.objects[action.obj].name}): at {yaw} "
                f"{clear.describe()}")
    return None


def _check_geometry(case: Case, state: np.ndarray, k: int, action: Action,
                    max_step: float, seal: SealCheck) -> str | None:
    obj = case.objects[action.obj]
    name = obj.name
    if action.kind not in obj.primitives:
        return (f"action {k} ({action.kind} {name}): object allows only "
                f"{', '.join(obj.primitives)}")
    if action.seal_point is not None:
        margin = seal_margin(obj, action.seal_point, seal)
        if margin < seal.tolerance_m - SEAL_MARGIN_TOL:
            x, y = (1000 * v for v in action.seal_point)
            return (f"action {k} ({action.kind} {name}): the seal point ({x:+.1f}, {y:+.1f}) "
                    f"mm leaves the {seal.cup_diameter_m * 1000:.0f} mm cup "
                    f"{margin * 1000:.1f} mm of margin on the flat top; the seal needs "
                    f"{seal.tolerance_m * 1000:.1f} mm")
    cur = state[action.obj]
    d_pos = float(np.max(np.abs(action.from_pose[:2] - cur[:2])))
    d_yaw = abs(float(wrap_angle(action.from_pose[2] - cur[2])))
    if d_pos > FROM_POSITION_TOL or d_yaw > FROM_YAW_TOL:
        return (f"action {k} ({action.kind} {name}): 'from' {np.round(action.from_pose, 6).tolist()} "
                f"is not where the object is, {np.round(cur, 6).tolist()}")
    others = [case.objects[j].footprint(state[j]) for j in range(case.n) if j != action.obj]
    if action.kind == PICK_PLACE:
        poly = obj.footprint(action.to_pose)
        if not inside_workspace(poly, case.workspace.bounds):
            return f"action {k} (pick_place {name}): 'to' pose leaves the workspace"
        if any_collision(np.array([poly], dtype=object), others)[0]:
            return f"action {k} (pick_place {name}): 'to' pose overlaps another object"
        return None
    turns = np.abs(segment_turns(action.path))
    wide = np.flatnonzero(turns >= MAX_SEGMENT_TURN)
    if len(wide):
        s = int(wide[0])
        return (f"action {k} (push {name}): segment {s} (waypoints {s} -> {s + 1}) turns by "
                f"{np.degrees(turns[s]):.2f} degrees; a segment must turn by less than "
                f"{np.degrees(MAX_SEGMENT_TURN):.0f} (at half a turn the direction of the "
                f"turn is ambiguous)")
    hit = first_collision(obj.polygon, action.path, others, case.workspace.bounds,
                          margin=0.0, max_step=max_step)
    if hit is not None:
        return (f"action {k} (push {name}): swept pose {hit[0]} along the path is in "
                f"{'collision' if hit[1] == 'collision' else 'the workspace border'}"
                f" ({hit[1]})")
    return None


def validate_actions(case: Case, actions: list[Action], start: np.ndarray | None = None,
                     max_step: float = SWEEP_STEP, seal: SealCheck | None = None,
                     stack: ToolStack | None = None) -> ValidationReport:
    """Replay ``actions`` from ``start`` (default: the case's start) with true footprints.

    ``seal``: the cup and tolerance recorded seal points are checked with (default: the
    default cup's, :data:`planning.seal.DEFAULT_SEAL_CHECK`). ``stack``: the tool stack
    checked against every object (default: the nominal camera mount and tool,
    :data:`planning.arm.tool_stack.DEFAULT_STACK`). Stops at the first invalid
    action; ``final_state`` is the state reached so far.
    """
    seal = DEFAULT_SEAL_CHECK if seal is None else seal
    stack = DEFAULT_STACK if stack is None else stack
    state = np.array(case.start if start is None else start, dtype=float)
    errors: list[str] = []
    checked = 0
    for k, action in enumerate(actions):
        if not 0 <= action.obj < case.n:
            errors.append(f"action {k}: object index {action.obj} out of range")
            break
        err = _check_action(case, state, k, action, max_step, seal, stack)
        checked += 1
        if err:
            errors.append(err)
            break
        state = action.apply(state)
    return ValidationReport(valid=not errors, solved=case.is_solved(state), final_state=state,
                            errors=errors, actions_checked=checked)


def validate_plan_document(case: Case, doc: dict[str, Any], actions: list[Action],
                           max_step: float = SWEEP_STEP, seal: SealCheck | None = None,
                           stack: ToolStack | None = None) -> ValidationReport:
    """Validate a parsed ``remp-plan/1`` document: geometry plus its declared facts
    (``seal``, ``stack``: as :func:`validate_actions`)."""
    report = validate_actions(case, actions, max_step=max_step, seal=seal, stack=stack)
    if doc.get("case") not in (None, case.name):
        report.errors.append(f"plan is for case {doc.get('case')!r}, not {case.name!r}")
    declared = doc.get("solved")
    if report.valid and declared is not None and bool(declared) != report.solved:
        report.errors.append(f"plan declares solved={declared} but the final state "
                             f"{'is' if report.solved else 'is not'} at the goal")
    for k, (entry, action) in enumerate(zip(doc.get("actions", []), actions)):
        if isinstance(entry, dict) and "cost" in entry:
            real = action_cost(action)
            if abs(float(entry["cost"]) - real) > COST_TOL:
                report.errors.append(f"action {k}: declared cost {entry['cost']} != {real:.6f}")
    totals = doc.get("totals")
    if isinstance(totals, dict) and "actions" in totals and totals["actions"] != len(actions):
        report.errors.append(f"totals.actions {totals['actions']} != {len(actions)} actions")
    report.valid = not report.errors
    return report
