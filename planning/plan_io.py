"""Plans: the planner's result type and the ``remp-plan/1`` JSON format (``outputs.md``)."""
from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from planning.actions import Action
from planning.case import PICK_PLACE, PRIMITIVES, Case
from planning.cost import RobotTimeModel, action_cost
from planning.errors import PlanFormatError
from planning.input_numbers import is_finite_number, number_problem

FORMAT = "remp-plan/1"


@dataclass
class Plan:
    """What a planner returns.

    Attributes:
        case: the case's name.
        planner: planner name, e.g. ``"hbfs"``.
        params: the planner's parameters (JSON-serialisable).
        actions: executed actions in order.
        solved: whether the final state satisfies the goal test.
        plan_time_s: wall-clock planning time of all steps together (s).
        max_step_time_s: longest single planning step (s).
        extra: more JSON-serialisable facts (lower bound, restarts, certificate, ...).
    """

    case: str
    planner: str
    params: dict[str, Any]
    actions: list[Action]
    solved: bool
    plan_time_s: float
    max_step_time_s: float = 0.0
    extra: dict[str, Any] = field(default_factory=dict)


def _pose(p) -> list[float]:
    return [float(v) for v in p]


def plan_to_dict(plan: Plan, case: Case, model: RobotTimeModel) -> dict[str, Any]:
    """The ``remp-plan/1`` document of ``plan`` (costs and robot times computed here)."""
    actions = []
    total_cost = total_time = 0.0
    for a in plan.actions:
        cost = action_cost(a)
        t = model.action_time(a, case)
        total_cost += cost
        total_time += t
        entry: dict[str, Any] = {"type": a.kind, "object": case.objects[a.obj].name}
        if a.kind == PICK_PLACE:
            entry["from"] = _pose(a.from_pose)
            entry["to"] = _pose(a.to_pose)
        else:
            entry["path"] = [_pose(p) for p in a.path]
        if a.seal_point is not None:
            entry["seal_point"] = [float(v) for v in a.seal_point]
        if a.wrist_yaw is not None:
            entry["wrist_yaw"] = float(a.wrist_yaw)
        entry["cost"] = cost
        entry["robot_time_s"] = t
        actions.append(entry)
    out = {
        "format": FORMAT,
        "case": plan.case,
        "planner": plan.planner,
        "params": plan.params,
        "solved": bool(plan.solved),
        "plan_time_s": float(plan.plan_time_s),
        "max_step_time_s": float(plan.max_step_time_s),
        "actions": actions,
        "totals": {"actions": len(actions), "cost": total_cost, "robot_time_s": total_time},
    }
    if plan.extra:
        out["extra"] = plan.extra
    return out


def write_plan(plan: Plan, case: Case, model: RobotTimeModel, path: str | Path) -> Path:
    """Write the ``remp-plan/1`` JSON of ``plan`` to ``path``."""
    return write_plan_document(plan_to_dict(plan, case, model), path)


def write_plan_document(doc: dict[str, Any], path: str | Path) -> Path:
    """Write a ``remp-plan/1`` document made by :func:`plan_to_dict` to ``path`` (the one
    place that fixes the file's layout, wherever the document was computed)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(doc, indent=1) + "\n")
    return path


def _fail(source: str, reason: str, index: int | None = None, obj: str | None = None,
          field_name: str | None = None):
    where = f"actions[{index}]" if index is not None else None
    if where and field_name:
        field_name = f"{where}.{field_name}"
    elif where:
        field_name = where
    raise PlanFormatError(reason, source=source, obj=obj, field=field_name)


def _pose_field(value: Any, source: str, index: int, obj: str, name: str) -> np.ndarray:
    if (not isinstance(value, (list, tuple)) or len(value) != 3
            or not all(is_finite_number(v) for v in value)):
        _fail(source, f"expected a pose [x, y, yaw] of 3 finite numbers, got {value!r}",
              index, obj, name)
    return np.asarray(value, dtype=float)


def actions_from_dict(doc: Any, case: Case, source: str = "<plan>") -> list[Action]:
    """Parse the actions of a ``remp-plan/1`` document against ``case``'s objects.

    Only structure is checked here (format, fields, names, poses, the optional
    ``seal_point`` and ``wrist_yaw``); geometry, a seal point's margin included, is the validator's job
    (:mod:`planning.validator`).
    """
    if not isinstance(doc, dict):
        _fail(source, "a plan must be a JSON object")
    if doc.get("format") != FORMAT:
        _fail(source, f"unknown format {doc.get('format')!r} (expected {FORMAT!r})",
              field_name="format")
    raw = doc.get("actions")
    if not isinstance(raw, list):
        _fail(source, "missing required field", field_name="actions")
    out = []
    for k, entry in enumerate(raw):
        if not isinstance(entry, dict):
            _fail(source, "each action must be an object", k)
        kind = entry.get("type")
        name = entry.get("object")
        if kind not in PRIMITIVES:
            _fail(source, f"unknown action type {kind!r}", k, name, "type")
        if name not in case.names:
            _fail(source, f"no object {name!r} in case {case.name}", k, None, "object")
        obj = case.index(name)
        problem = number_problem(entry.get("cost", 0.0))   # checked, not used
        if problem is not None:
            _fail(source, problem, k, name, "cost")
        seal = entry.get("seal_point")
        if seal is not None and (not isinstance(seal, (list, tuple)) or len(seal) != 2
                                 or not all(is_finite_number(v) for v in seal)):
            _fail(source, f"expected a seal point [x, y] of 2 finite numbers (m, object "
                          f"frame), got {seal!r}", k, name, "seal_point")
        wrist = entry.get("wrist_yaw")
        if wrist is not None and not is_finite_number(wrist):
            _fail(source, f"expected a wrist yaw of 1 finite number (rad, base frame), got "
                          f"{wrist!r}", k, name, "wrist_yaw")
        wrist = None if wrist is None else float(wrist)
        if kind == PICK_PLACE:
            src = _pose_field(entry.get("from"), source, k, name, "from")
            dst = _pose_field(entry.get("to"), source, k, name, "to")
            out.append(Action.pick_place(obj, src, dst, seal, wrist))
        else:
            path = entry.get("path")
            if not isinstance(path, list) or len(path) < 2:
                _fail(source, "a push needs a path of at least 2 poses", k, name, "path")
            poses = [_pose_field(p, source, k, name, f"path[{i}]") for i, p in enumerate(path)]
            if "from" in entry:
                src = _pose_field(entry["from"], source, k, name, "from")
                if not np.allclose(src, poses[0], atol=1e-9):
                    _fail(source, "'from' differs from path[0]", k, name, "from")
            out.append(Action.push(obj, np.array(poses), seal, wrist))
    return out


def read_plan_document(path: str | Path) -> dict[str, Any]:
    """Read a plan JSON file; errors name the file."""
    path = Path(path)
    try:
        return json.loads(path.read_text())
    except OSError as exc:
        raise PlanFormatError(f"cannot read file ({exc.strerror})", source=str(path)) from exc
    except UnicodeDecodeError as exc:
        raise PlanFormatError(f"not UTF-8 text (byte {exc.start})", source=str(path)) from exc
    except json.JSONDecodeError as exc:
        raise PlanFormatError(f"not valid JSON (line {exc.lineno})", source=str(path)) from exc

