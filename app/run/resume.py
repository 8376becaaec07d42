"""Where a killed run stopped, read back from its run directory (``remp-app run --resume``).

A run directory is appended and flushed event by event (``app.run.record``), so after a
``kill -9`` or a power cut ``events.jsonl`` says what finished: every ``action_finished``
event is an action that must never be executed again. :func:`read_resume_point` turns
the directory into a :class:`ResumePoint`: the run's settings (its ``start`` event), the
finished actions in order (their paths from the matching ``action_started`` events), the
clocks so far, the landing errors, the state the robot believed in (the last observation
plus the commanded poses of the actions finished after it) and, where the backend knows
the truth (``sim``, ``ur5e-loopback``), the true object poses after the last finished
action, which a new simulator is started from. An action that started but did not
finish is not replayed: the resumed run observes first and plans from what it sees.
Faults and recoveries recorded before the kill (``fault``, ``recovery`` events) count in
the resumed run's summary and in its recovery limits; the true poses a recovery event
recorded (after a dropped object settled) are where a new simulator starts.

Units: metres, radians, seconds; poses ``[x, y, yaw]`` in the robot base frame.
"""
from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from planning.actions import Action
from planning.case import Case
from planning.errors import BadInputError

#: The ``start`` event fields a resumed run takes over.
START_FIELDS = ("robot", "planner", "perception", "replan", "max_actions", "seed")


@dataclass
class ResumePoint:
    """What a killed run had done (module docstring).

    Attributes:
        start: the ``start`` event's settings (``START_FIELDS``).
        actions: the finished actions, in execution order.
        robot_time_s, plan_time_s, perception_time_s: the clocks so far (s).
        landing_errors: the ``landing_error`` of each finished action that has one.
        perception_errors: the ``perception_error`` of each observation that has one.
        belief: ``(n, 3)`` the poses the robot believed in when it stopped.
        true_poses: ``(n, 3)`` true poses after the last finished action, or ``None``
            (a real cell; or no action finished: the case's start).
        in_flight: the object of an action started but not finished, or ``None``.
        events: how many complete event lines the directory holds.
        attempts: action attempts started (finished or faulted).
        faults: one ``{"kind", "index", "injected", "recovered"}`` per fault event.
        recovered: recoveries that succeeded (``outcome: replanned``).
        next_step: the step after the last one recorded.
        camera: the ``start`` event's simulated camera model, ``None`` when it has none
            (the real cell, or a run from before it was recorded).
    """

    start: dict
    actions: list[Action] = field(default_factory=list)
    robot_time_s: float = 0.0
    plan_time_s: float = 0.0
    perception_time_s: float = 0.0
    landing_errors: list[dict] = field(default_factory=list)
    perception_errors: list[dict] = field(default_factory=list)
    belief: np.ndarray | None = None
    true_poses: np.ndarray | None = None
    in_flight: str | None = None
    events: int = 0
    attempts: int = 0
    faults: list[dict] = field(default_factory=list)
    recovered: int = 0
    next_step: int = 0
    camera: str | None = None


def read_events(path: Path) -> list[dict]:
    """The complete events of ``events.jsonl``; a last line cut short by a kill is left
    out. Raises :class:`BadInputError` naming the file and the line for a broken line
    before the last."""
    if not path.is_file():
        raise BadInputError("no events.jsonl: not a run directory", source=str(path.parent),
                            field="--resume")
    lines = path.read_text(encoding="utf-8", errors="replace").splitlines()
    events = []
    for number, line in enumerate(lines, 1):
        try:
            record = json.loads(line)
            if not isinstance(record, dict) or "event" not in record:
                raise ValueError("not an event")
        except ValueError:
            if number == len(lines):
                break               # the line being written when the run was killed
            raise BadInputError(f"line {number} is not an event", source=str(path),
                                field="events") from None
        events.append(record)
    return events


def _poses(case: Case, mapping: dict, base: np.ndarray, source: str, what: str) -> np.ndarray:
    out = np.array(base, dtype=float, copy=True)
    for name, pose in mapping.items():
        if name not in case.names:
            raise BadInputError(f"{what} names an object the case does not have", source=source,
                                obj=name, field=what)
        out[case.index(name)] = np.asarray(pose, dtype=float)
    return out


def read_resume_point(run_dir: str | Path, case: Case) -> ResumePoint:
    """Read a killed run's directory (module docstring); ``case`` is its ``case.yaml``.

    Raises:
        BadInputError: no events, no ``start`` event, a finished run (``summary.json``),
            a run whose case was built from images, or events that name objects the
            case does not have.
    """
    run_dir = Path(run_dir)
    source = str(run_dir / "events.jsonl")
    if (run_dir / "summary.json").exists():
        raise BadInputError("the run has finished (summary.json is there): nothing to resume",
                            source=str(run_dir), field="--resume")
    events = read_events(run_dir / "events.jsonl")
    starts = [e for e in events if e["event"] == "start"]
    if not starts:
        raise BadInputError("no start event: the run never started", source=source,
                            field="start")
    if any(e["event"] == "case_built" for e in events):
        raise BadInputError("a run whose case was built from images cannot be resumed yet",
                            source=source, field="case_built")
    start = {k: starts[0].get(k) for k in START_FIELDS}
    point = ResumePoint(start=start, events=len(events), belief=case.start.copy(),
                        camera=starts[0].get("camera"))
    started: dict[int, dict] = {}
    for e in events:
        kind = e["event"]
        point.robot_time_s = max(point.robot_time_s, float(e.get("robot_time_s", 0.0)))
        if "step" in e:
            point.next_step = max(point.next_step, int(e["step"]) + 1)
        if kind == "observation":
            point.perception_time_s += float(e.get("seconds", 0.0))
            point.belief = _poses(case, e.get("poses", {}), point.belief, source, "poses")
            if "perception_error" in e:
                point.perception_errors.append(e["perception_error"])
        elif kind == "plan":
            point.plan_time_s += float(e.get("plan_time_s", 0.0))
        elif kind == "action_started":
            started[int(e["index"])] = e
            point.in_flight = e["object"]
            point.attempts += 1
        elif kind == "fault":
            point.faults.append({"kind": e.get("kind"), "index": e.get("index"),
                                 "injected": e.get("injected")})
            point.in_flight = None
        elif kind == "recovery":
            if e.get("outcome") == "replanned":
                point.recovered += 1
                if point.faults:
                    point.faults[-1]["recovered"] = True
            if "true_poses" in e:
                point.true_poses = _poses(case, e["true_poses"], case.start, source,
                                          "true_poses")
        elif kind == "action_finished":
            begun = started.get(int(e["index"]))
            if begun is None:
                raise BadInputError(f"action {e['index']} finished without starting",
                                    source=source, field="action_finished")
            if begun["object"] not in case.names:
                raise BadInputError("the action names an object the case does not have",
                                    source=source, obj=begun["object"], field="object")
            obj = case.index(begun["object"])
            path = np.asarray(begun["path"], dtype=float)
            point.actions.append(Action(begun["type"], obj, path))
            point.belief = point.belief.copy()
            point.belief[obj] = path[-1]
            if "landing_error" in e:
                point.landing_errors.append(e["landing_error"])
            if "true_poses" in e:
                point.true_poses = _poses(case, e["true_poses"], case.start, source,
                                          "true_poses")
            point.in_flight = None
    return point
