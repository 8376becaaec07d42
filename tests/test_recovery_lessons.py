"""Recovery that learns (issue 27, item 2): a seal miss with a deterministic cause is not
retried at the same point; the loop moves the seal point, changes the primitive or stops
with the reason. Loop tests use a kinematic stand-in robot whose cup seals only where
the seal point leaves a given margin (the loop layer alone); one test runs the simulator.
"""
from __future__ import annotations

import json

import numpy as np
import pytest
import shapely

from app.run.lessons import BELIEF_MISS_M, Lessons
from app.run.loop import Episode, RunSettings, TruthObserver
from app.run.record import RunRecorder
from app.run.recovery import RecoveryPolicy
from planning.actions import Action
from planning.case import Case, ObjectSpec, Tolerance, Workspace
from planning.cost import RobotTimeModel
from planning.planners import PlannerOptions
from planning.seal import (SEAL_TOLERANCE_M, action_seal_point, choose_seal_point,
                           seal_margin)
from robot.errors import SuctionMissError
from robot.interface import ExecutionResult

NO_WAIT = RecoveryPolicy(backoff_s=0.0, backoff_max_s=0.0)


def l_polygon(w: float, a: float) -> np.ndarray:
    v = np.array([[0, 0], [a, 0], [a, w], [w, w], [w, a], [0, a]], dtype=float)
    c = shapely.Polygon(v).centroid
    return v - [c.x, c.y]


def l_case(w=0.025, primitives=("push",)) -> Case:
    ell = ObjectSpec("ell", tuple(primitives), l_polygon(w, 0.08), 0.05)
    return Case(name="ell_case", workspace=Workspace(-0.36, 0.42, -0.76, -0.24),
                objects=(ell,), start=np.array([[0.0, -0.45, 0.3]]),
                goal=np.array([[0.15, -0.55, -0.4]]), tolerance=Tolerance())


def miss(cause=None, landed_xy=None):
    fault = SuctionMissError("the cup did not seal", obj="ell")
    fault.cause = cause
    fault.landed_xy = landed_xy
    return fault


# -- the lessons alone --------------------------------------------------------------------
def test_a_geometric_refusal_moves_the_seal_point_then_stops_with_the_reason():
    case = l_case()
    lessons = Lessons()
    first = choose_seal_point(case.objects[0])
    action = Action.push(0, [case.start[0], case.goal[0]], seal_point=tuple(first.point))
    lesson = lessons.after_miss(miss("geometry"), action, case, injected=False)
    assert lesson.change == "seal_point" and "refused by the geometry" in lesson.reason
    moved = lesson.case.objects[0].seal_point
    np.testing.assert_allclose(moved, first.best_point)      # the most margin
    assert seal_margin(case.objects[0], moved) > seal_margin(case.objects[0], first.point)
    # refused again there: no other point has more margin, the run stops saying why
    again = Action.push(0, action.path, seal_point=moved)
    stop = lessons.after_miss(miss("geometry"), again, lesson.case, injected=False)
    assert stop.change == "stop" and stop.case is None
    assert "'ell'" in stop.reason and "no other point" in stop.reason and "person" in stop.reason


def test_a_miss_of_unknown_cause_is_retried_once_as_it_is_then_learned_from():
    case = l_case()
    lessons = Lessons()
    action = Action.push(0, [case.start[0], case.goal[0]])
    assert lessons.after_miss(miss(), action, case, injected=False) is None
    lesson = lessons.after_miss(miss(), action, case, injected=False)   # the same point twice
    assert lesson.change == "seal_point" and "twice at the same point" in lesson.reason


def test_a_refusal_far_from_the_aimed_point_is_a_wrong_belief_not_a_lesson():
    """The cup came down beyond BELIEF_MISS_M from its seal point (the object was not
    where the loop believed, e.g. two look-alikes traded places): observe again and retry
    as it is; within it, the seal point is learned from."""
    case = l_case()
    first = tuple(choose_seal_point(case.objects[0]).point)
    action = Action.push(0, [case.start[0], case.goal[0]], seal_point=first)
    far = (first[0] + BELIEF_MISS_M * 1.5, first[1])
    lessons = Lessons()
    for _ in range(3):                       # never learned, however often
        assert lessons.after_miss(miss("geometry", far), action, case, injected=False) is None
    near = (first[0] + BELIEF_MISS_M * 0.5, first[1])
    lesson = Lessons().after_miss(miss("geometry", near), action, case, injected=False)
    assert lesson is not None and lesson.change == "seal_point"


def test_an_injected_miss_is_never_a_lesson():
    case = l_case()
    lessons = Lessons()
    action = Action.push(0, [case.start[0], case.goal[0]])
    for _ in range(3):
        assert lessons.after_miss(miss("geometry"), action, case, injected=True) is None


def test_an_object_the_cup_cannot_lift_is_pushed_instead_or_stops():
    case = l_case(primitives=("pick_place", "push"))
    action = Action.pick_place(0, case.start[0], case.goal[0])
    lesson = Lessons().after_miss(miss("too_heavy"), action, case, injected=False)
    assert lesson.change == "primitive" and lesson.case.objects[0].primitives == ("push",)
    only_pick = l_case(primitives=("pick_place",))
    stop = Lessons().after_miss(miss("too_heavy"), action, only_pick, injected=False)
    assert stop.change == "stop" and "may not be pushed" in stop.reason


# -- the loop ------------------------------------------------------------------------------
class SealingRobot:
    """Kinematic stand-in: the cup seals only where the action's seal point leaves at least
    ``needs`` of margin on the true object (the same geometry as the simulator's check)."""

    name = "kinematic"

    def __init__(self, case: Case, needs: float):
        self.case = case
        self.state = case.start.copy()
        self.needs = needs
        self.tried: list[tuple[float, float]] = []
        self.stopped = self.closed = False

    def connect(self):
        pass

    def home(self):
        return 1.0

    def capture(self):
        raise NotImplementedError("no camera")

    def execute(self, action):
        point = action_seal_point(action, self.case)
        self.tried.append(point)
        if seal_margin(self.case.objects[action.obj], point) < self.needs:
            raise miss("geometry")
        self.state = action.apply(self.state)
        return ExecutionResult(action, 2.5, self.state.copy(), (("move", 2.5),))

    def retreat(self):
        return 0.5

    def stop(self):
        self.stopped = True

    def close(self):
        self.closed = True

    def true_poses(self):
        return self.state.copy()


def _run(tmp_path, robot, case):
    settings = RunSettings(planner="greedy", options=PlannerOptions(seed=0), replan="every",
                           max_actions=5)
    rec = RunRecorder(tmp_path / "run")
    episode = Episode(robot, case, settings, TruthObserver(), rec, RobotTimeModel(),
                      draw_steps=False, recovery=NO_WAIT)
    try:
        summary = episode.run()
    finally:
        rec.close()
    events = [json.loads(line) for line in (tmp_path / "run" / "events.jsonl").read_text()
              .splitlines()]
    return summary, events


def test_the_loop_seals_elsewhere_after_a_geometric_refusal_and_solves(tmp_path):
    case = l_case()
    best = choose_seal_point(case.objects[0]).best_margin_m
    # the cup lands so far off that the near-centroid point (3 mm of margin) fails
    robot = SealingRobot(case, needs=SEAL_TOLERANCE_M + 0.001)
    summary, events = _run(tmp_path, robot, case)
    assert summary["solved"] and summary["faults"]["count"] == 1
    assert len(robot.tried) == 2 and robot.tried[0] != robot.tried[1]
    recovery = next(e for e in events if e["event"] == "recovery")
    assert recovery["outcome"] == "replanned"
    assert recovery["learned"]["change"] == "seal_point"
    assert recovery["learned"]["margin_mm"] == pytest.approx(best * 1000, abs=0.01)
    started = [e for e in events if e["event"] == "action_started"]
    np.testing.assert_allclose(started[1]["seal_point"], robot.tried[1], atol=1e-5)  # events round


def test_the_loop_stops_with_the_reason_instead_of_retrying_the_same_refusal(tmp_path):
    case = l_case()
    robot = SealingRobot(case, needs=1.0)          # never seals
    summary, events = _run(tmp_path, robot, case)
    assert summary["stop_reason"] == "recovery_failed" and not summary["solved"]
    # two attempts at two different points, not three at the same one
    assert len(robot.tried) == 2 and robot.tried[0] != robot.tried[1]
    assert "no other point" in summary["error"] and "'ell'" in summary["error"]
    gave_up = [e for e in events if e["event"] == "recovery" and e["outcome"] == "gave_up"]
    assert len(gave_up) == 1 and "retreated" in " ".join(gave_up[0]["steps"])
    assert robot.stopped and robot.closed


def test_the_simulator_says_a_refused_seal_is_the_geometry(tmp_path):
    """A seal point the simulator's cup overhangs at (the 43 mm L's centroid, its origin)
    is a ``suction_miss`` whose cause is the geometry."""
    from robot.sim.backend import SimRobot

    ell = ObjectSpec("ell", ("push",), l_polygon(0.043, 0.0902), 0.05)
    case = Case(name="l43", workspace=Workspace(-0.36, 0.42, -0.76, -0.24), objects=(ell,),
                start=np.array([[0.0, -0.45, 0.3]]), goal=np.array([[0.1, -0.5, 0.3]]),
                tolerance=Tolerance())
    with SimRobot(case) as robot:
        with pytest.raises(SuctionMissError) as caught:
            robot.execute(Action.push(0, [case.start[0], case.goal[0]], seal_point=(0.0, 0.0)))
        assert caught.value.cause == "geometry" and "overhangs" in str(caught.value)
        # where the cup came down, in the object's true frame: at the origin it aimed at
        np.testing.assert_allclose(caught.value.landed_xy, (0.0, 0.0), atol=0.002)
        robot.retreat()
        # at the chosen seal point it seals and drags the object to where it was sent
        chosen = tuple(choose_seal_point(ell).point)
        result = robot.execute(Action.push(0, [robot.true_poses()[0], case.goal[0]],
                                           seal_point=chosen))
        assert np.hypot(*(result.poses_after[0, :2] - case.goal[0, :2])) < 0.002


def test_a_simulated_run_learns_a_seal_point_when_the_first_has_no_margin(tmp_path):
    """``suction.seal_tolerance_m: 0`` puts the first seal at the edge of enough: the RGB-D
    pose error lands the cup over the L's edge, the simulator refuses the seal by the
    geometry, and the run seals at the most-margin point instead and solves the case."""
    import yaml

    from app.cli import main

    case = l_case()
    doc = {"format": "remp-case/1", "name": "ell_case",
           "workspace": {"x": [-0.36, 0.42], "y": [-0.76, -0.24]},
           "objects": [{"name": "ell", "primitives": ["push"],
                        "polygon": case.objects[0].polygon.round(6).tolist(), "height": 0.05,
                        "start": case.start[0].tolist(), "goal": case.goal[0].tolist()}]}
    (tmp_path / "ell.yaml").write_text(yaml.safe_dump(doc, sort_keys=False))
    (tmp_path / "cell.yaml").write_text("suction:\n  seal_tolerance_m: 0.0\n")
    out = tmp_path / "run"
    assert main(["run", "--robot", "sim", "--case", str(tmp_path / "ell.yaml"), "--config",
                 str(tmp_path / "cell.yaml"), "--seed", "0", "--no-images",
                 "--out", str(out)]) == 0
    summary = json.loads((out / "summary.json").read_text())
    events = [json.loads(line) for line in (out / "events.jsonl").read_text().splitlines()]
    assert summary["solved"] and summary["faults"]["by_kind"].get("suction_miss", 0) >= 1
    faults = [e for e in events if e["event"] == "fault"]
    assert all(e["kind"] == "suction_miss" and e["cause"] == "geometry" for e in faults)
    learned = [e["learned"] for e in events if e["event"] == "recovery"]
    assert len(learned) == len(faults) and all(x["change"] == "seal_point" for x in learned)
    last = [e for e in events if e["event"] == "action_started"][-1]["seal_point"]
    best = choose_seal_point(case.objects[0]).best_point
    np.testing.assert_allclose(last, best, atol=1e-4)
