"""``remp-app run``: the percept-plan-act loop, its run directory and its stop reasons.

The end-to-end tests run the real PyBullet backend headless. The fault and Ctrl-C tests
use a kinematic stand-in robot, to test the loop layer alone.
"""
from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest

from app.cli import main
from app.run.loop import Episode, RunSettings, TruthObserver
from app.run.record import RunRecorder
from planning.case_io import resolve_case
from planning.cost import RobotTimeModel
from planning.planners import PlannerOptions
from robot.errors import SuctionMissError, UnexpectedCollisionError
from robot.interface import ExecutionResult, Robot


def _events(run_dir):
    return [json.loads(line) for line in (run_dir / "events.jsonl").read_text().splitlines()]


def test_headless_run_of_a_four_object_case_is_solved(tmp_path):
    out = tmp_path / "run"
    code = main(["run", "--robot", "sim", "--case", "gen_4_a", "--planner", "hbfs",
                 "--seed", "0", "--out", str(out)])
    summary = json.loads((out / "summary.json").read_text())
    assert code == 0
    assert summary["format"] == "remp-run/1"
    assert summary["solved"] and summary["stop_reason"] == "solved"
    assert summary["robot"] == "sim" and summary["perception"] == "rgbd"
    case = resolve_case("gen_4_a")
    assert set(summary["final_errors"]) == set(case.names)
    tol = case.tolerance
    for err in summary["final_errors"].values():
        assert abs(err["dx"]) <= tol.position and abs(err["dy"]) <= tol.position
        assert abs(err["dyaw_deg"]) <= tol.angle_deg
    events = _events(out)
    kinds = [e["event"] for e in events]
    assert kinds[0] == "start" and kinds[-1] == "stop"
    assert kinds.count("action_finished") == summary["actions"] >= 1
    assert kinds.count("observation") == summary["actions"] + 1
    # robot time is simulated and accumulates monotonically over the events
    times = [e["robot_time_s"] for e in events]
    assert times == sorted(times) and times[-1] == pytest.approx(summary["robot_time_s"], abs=1e-5)
    assert summary["robot_time_s"] > 0
    assert (out / "run.gif").exists()
    steps = sorted((out / "steps").glob("step_*.png"))
    assert len(steps) == summary["actions"] + 1
    # the D455 model by default; perception judged against the simulator's truth
    assert summary["camera"] == "d455" and events[0]["camera"] == "d455"
    observed = [e for e in events if e["event"] == "observation"]
    assert all(0 < e["perception_error"]["max_mm"] < 10 for e in observed)
    assert summary["perception_error"]["observations"] == len(observed)
    # each step picture: the camera image, the masks, then the plot (three panels)
    from PIL import Image
    one_panel = tmp_path / "one.png"
    from app.render import render_step
    render_step(case, case.start, one_panel)
    assert Image.open(steps[0]).size[0] > 2.5 * Image.open(one_panel).size[0]
    plans = [e for e in events if e["event"] == "plan"]
    fresh = [e for e in plans if not e.get("reused")]
    assert len(plans) == summary["actions"] and len(fresh) >= 1
    assert len(list((out / "plans").glob("step_*.json"))) == len(fresh)


def test_replan_never_plans_once_and_verifies(tmp_path):
    out = tmp_path / "run"
    code = main(["run", "--robot", "sim", "--case", "gen_4_a", "--replan", "never",
                 "--perception", "truth", "--no-images", "--out", str(out)])
    summary = json.loads((out / "summary.json").read_text())
    kinds = [e["event"] for e in _events(out)]
    assert code == 0 and summary["solved"]
    assert kinds.count("plan") == 1
    # one observation at the start, and one after every action to verify it
    assert kinds.count("observation") == summary["actions"] + 1
    assert "fault" not in kinds
    assert not (out / "run.gif").exists()
    # truth perception has nothing to judge; the ideal camera when asked
    assert "perception_error" not in summary


def test_camera_ideal_is_recorded_and_the_real_cell_refuses_a_camera_model(tmp_path, capsys):
    out = tmp_path / "run"
    # 4 actions: gen_4_a's sound lower bound (a limit below it is refused, exit 2)
    assert main(["run", "--robot", "sim", "--case", "gen_4_a", "--camera", "ideal",
                 "--max-actions", "4", "--no-images", "--out", str(out)]) in (0, 1)
    summary = json.loads((out / "summary.json").read_text())
    assert summary["camera"] == "ideal" and summary["perception_error"]["max_mm"] < 10
    capsys.readouterr()
    assert main(["run", "--robot", "ur5e", "--host", "127.0.0.1", "--camera", "ideal",
                 "--out", str(tmp_path / "real")]) == 2
    err = capsys.readouterr().err.strip()
    assert "--camera" in err and len(err.splitlines()) == 1
    assert not (tmp_path / "real").exists()  # refused before the run directory


def test_goal_from_image_plans_against_the_perceived_goal(tmp_path):
    out = tmp_path / "run"
    code = main(["run", "--robot", "sim", "--case", "gen_4_a", "--goal-from-image",
                 "--planner", "astar", "--no-images", "--out", str(out)])
    summary = json.loads((out / "summary.json").read_text())
    events = _events(out)
    assert code == 0 and summary["solved"]
    assert events[0]["event"] == "goal_perceived"
    case = resolve_case("gen_4_a")
    # the perceived goal is close to the case's own (perception tolerance: 4 mm)
    for name, err in events[0]["perceived_goal_errors"].items():
        assert abs(err["dx"]) < 0.004 and abs(err["dy"]) < 0.004, name
    assert (out / "goal_frame" / "frame.json").exists()
    assert set(events[0]["goal"]) == set(case.names)


class KinematicRobot:
    """Stand-in robot for loop tests: applies actions exactly; can fail at one action."""

    name = "kinematic"

    def __init__(self, case, fail_at: int | None = None, fault=None):
        self.case = case
        self.state = case.start.copy()
        self.fail_at = fail_at
        self.fault = fault
        self.executed = 0
        self.stopped = self.closed = False

    def connect(self):
        pass

    def home(self):
        return 1.0

    def capture(self):
        raise NotImplementedError("no camera")

    def execute(self, action):
        if self.fail_at is not None and self.executed == self.fail_at:
            raise self.fault
        self.state = action.apply(self.state)
        self.executed += 1
        return ExecutionResult(action, 2.5, self.state.copy(), (("move", 2.5),))

    def stop(self):
        self.stopped = True

    def close(self):
        self.closed = True

    def true_poses(self):
        return self.state.copy()


def _episode(tmp_path, robot, case, recovery=None):
    settings = RunSettings(planner="hbfs", options=PlannerOptions(seed=0), replan="every",
                           max_actions=20)
    rec = RunRecorder(tmp_path / "run")
    ep = Episode(robot, case, settings, TruthObserver(), rec, RobotTimeModel(), draw_steps=False,
                 recovery=recovery)
    try:
        return ep.run()
    finally:
        rec.close()


def test_the_kinematic_stand_in_satisfies_the_robot_protocol():
    assert isinstance(KinematicRobot(resolve_case("gen_4_a")), Robot)


def test_a_failed_action_is_reported_not_hidden(tmp_path):
    """A fault that is never retried (an unexpected collision may be a bug) ends the run."""
    case = resolve_case("gen_4_a")
    robot = KinematicRobot(case, fail_at=1, fault=UnexpectedCollisionError("hit o2", obj="x"))
    summary = _episode(tmp_path, robot, case)
    assert summary["stop_reason"] == "robot_fault" and not summary["solved"]
    assert "UnexpectedCollisionError" in summary["error"] and "hit o2" in summary["error"]
    assert summary["actions"] == 1
    assert robot.stopped and robot.closed
    events = _events(tmp_path / "run")
    assert [e["event"] for e in events][-4:] == ["fault", "recovery", "error", "stop"]
    assert events[-3]["outcome"] == "gave_up" and events[-4]["kind"] == "collision"
    started = [e for e in events if e["event"] == "action_started"]
    assert len(started) == 2  # the failed action was started, and only one finished
    assert json.loads((tmp_path / "run" / "summary.json").read_text())["stop_reason"] \
        == "robot_fault"


def test_with_recovery_off_a_suction_miss_ends_the_run(tmp_path):
    from app.run.recovery import RecoveryPolicy

    case = resolve_case("gen_4_a")
    robot = KinematicRobot(case, fail_at=1, fault=SuctionMissError("no vacuum", obj="x"))
    summary = _episode(tmp_path, robot, case, recovery=RecoveryPolicy(enabled=False))
    assert summary["stop_reason"] == "robot_fault" and "no vacuum" in summary["error"]
    assert summary["faults"] == {"count": 1, "recovered": 0, "by_kind": {"suction_miss": 1}}


def test_ctrl_c_stops_the_robot_and_still_writes_the_summary(tmp_path):
    case = resolve_case("gen_4_a")
    robot = KinematicRobot(case, fail_at=0, fault=KeyboardInterrupt())
    summary = _episode(tmp_path, robot, case)
    assert summary["stop_reason"] == "interrupted" and summary["actions"] == 0
    assert robot.stopped and robot.closed
    written = json.loads((tmp_path / "run" / "summary.json").read_text())
    assert written["stop_reason"] == "interrupted"


class DriftingRobot(KinematicRobot):
    """Lands the first moved object 5 cm beside its target: the plan's rest must be replanned."""

    def execute(self, action):
        result = super().execute(action)
        if self.executed == 1:
            self.state[action.obj, 0] += 0.05
        return result


def test_the_rest_of_a_plan_is_reused_only_while_it_still_holds(tmp_path):
    case = resolve_case("gen_4_a")
    summary = _episode(tmp_path / "exact", KinematicRobot(case), case)
    plans = [e for e in _events(tmp_path / "exact" / "run") if e["event"] == "plan"]
    assert summary["solved"] and not plans[0].get("reused")
    assert all(e.get("reused") for e in plans[1:])
    summary = _episode(tmp_path / "drift", DriftingRobot(case), case)
    plans = [e for e in _events(tmp_path / "drift" / "run") if e["event"] == "plan"]
    assert summary["solved"]
    assert not plans[1].get("reused")  # the observed state broke the old plan: replanned


def test_pmmr_searches_again_after_every_action(tmp_path):
    case = resolve_case("gen_4_a")
    settings = RunSettings(planner="pmmr", options=PlannerOptions(seed=0, extra={"iterations": 40}),
                           replan="every", max_actions=12)
    rec = RunRecorder(tmp_path / "run")
    try:
        summary = Episode(KinematicRobot(case), case, settings, TruthObserver(), rec,
                          RobotTimeModel(), draw_steps=False).run()
    finally:
        rec.close()
    plans = [e for e in _events(tmp_path / "run") if e["event"] == "plan"]
    assert summary["solved"]
    assert len(plans) == summary["actions"] and not any(e.get("reused") for e in plans)


def test_the_loop_says_what_it_is_doing_while_it_observes_and_plans(tmp_path):
    """The progress line (``on_step``) names each observation before it runs, so a slow
    segmenter (SAM on a CPU) is not a silent wait; then the planning."""
    case = resolve_case("gen_4_a")
    lines: list[str] = []
    rec = RunRecorder(tmp_path / "run")
    try:
        summary = Episode(KinematicRobot(case), case,
                          RunSettings(planner="astar", options=PlannerOptions(seed=0)),
                          TruthObserver(), rec, RobotTimeModel(), on_step=lines.append,
                          draw_steps=False).run()
    finally:
        rec.close()
    observing = [t for t in lines if "observing (truth)" in t]
    assert summary["solved"] and len(observing) == summary["actions"] + 1
    assert lines.index(observing[0]) < lines.index(next(t for t in lines if "planning" in t))


def test_the_loop_counts_robot_time_from_the_robot(tmp_path):
    case = resolve_case("gen_4_a")
    robot = KinematicRobot(case)
    summary = _episode(tmp_path, robot, case)
    assert summary["solved"]
    # home (1 s) + 2.5 s per action, as the stand-in reports
    assert summary["robot_time_s"] == pytest.approx(1.0 + 2.5 * summary["actions"])
    assert np.allclose(robot.state, robot.true_poses())


def test_unknown_robot_is_a_one_line_usage_error(tmp_path, capsys):
    code = main(["run", "--robot", "nope", "--out", str(tmp_path / "r")])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2
    assert err[-1].startswith("remp-app: error: --robot") and "sim" in err[-1]


def test_a_finished_run_directory_is_not_overwritten(tmp_path, capsys):
    out = tmp_path / "r"
    out.mkdir()
    (out / "summary.json").write_text("{}")
    code = main(["run", "--robot", "sim", "--out", str(out)])
    assert code == 2
    assert str(out) in capsys.readouterr().err
    assert (out / "summary.json").read_text() == "{}"


class BiasedObserver:
    """A perception stand-in: the true poses with one object's yaw seen ``bias`` rad off
    (a perception error within ``PERCEPTION_POSE_ERROR``)."""

    name = "rgbd"

    def __init__(self, obj: int, bias: float):
        self.obj, self.bias = obj, bias

    def observe(self, robot, case, expected):
        state = robot.true_poses()
        state[self.obj, 2] += self.bias
        return state, {}


def test_a_true_error_at_the_tolerance_edge_is_corrected_not_declared_done(tmp_path):
    """An object 10.8 degrees off its goal in truth, seen at 9.3 degrees (inside the
    10-degree tolerance, perception 1.5 degrees off): the loop must not stop "solved"; it
    stops once the perceived error is inside the tolerance less the perception's measured
    error, with the true object at its goal."""
    from planning.pose_uncertainty import PERCEPTION_POSE_ERROR, inner_tolerance

    base = resolve_case("gen_4_a")
    k = int(np.argmax([o.symmetry == 1 for o in base.objects]))
    start = base.goal.copy()
    start[k, 2] += np.radians(10.8)
    case = dataclasses.replace(base, start=start)
    seen = start.copy()
    seen[k, 2] -= np.radians(1.5)
    assert case.is_solved(seen)           # what the camera sees passes the case's own test
    assert not case.is_solved(start)
    inner = inner_tolerance(case.tolerance)
    assert inner.angle_deg == pytest.approx(case.tolerance.angle_deg - PERCEPTION_POSE_ERROR.angle_deg)
    robot = KinematicRobot(case)
    settings = RunSettings(planner="astar", options=PlannerOptions(seed=0), max_actions=20)
    rec = RunRecorder(tmp_path / "run")
    try:
        summary = Episode(robot, case, settings, BiasedObserver(k, np.radians(-1.5)), rec,
                          RobotTimeModel(), draw_steps=False).run()
    finally:
        rec.close()
    assert summary["solved"] and summary["actions"] >= 1
    assert case.is_solved(robot.true_poses())
    # poses read from the simulator need no margin: the goal test is the case's own
    rec2 = RunRecorder(tmp_path / "run2")
    try:
        truth_like = Episode(KinematicRobot(case), case, settings, TruthObserver(), rec2,
                             RobotTimeModel(), draw_steps=False)
    finally:
        rec2.close()
    assert truth_like.goal_case is case
