"""The tool stack (cup, flange, camera housing) against tall neighbours: the wrist yaw at
the seal is chosen so that the camera clears them, an action no yaw clears is not
planned, plans record the yaw, the validator refuses a plan whose camera would hit."""
from __future__ import annotations

import json

import numpy as np
import pytest

from planning.actions import Action
from planning.arm.mounts import T_flange_camera
from planning.arm.phases import plan_action
from planning.arm.tool_stack import (CAMERA, DEFAULT_STACK, FLANGE, ToolStack, action_clearance,
                                     candidate_offsets, choose_wrist_yaw)
from planning.case_io import case_from_dict
from planning.cost import RobotTimeModel, action_tool_yaws
from planning.moves import MoveChecker
from planning.plan_io import Plan, actions_from_dict, plan_to_dict
from planning.planners import PlannerOptions, run_planner
from planning.validator import validate_actions, validate_plan_document

FLAT = [[-0.02, -0.02], [0.02, -0.02], [0.02, 0.02], [-0.02, 0.02]]
TALL = [[-0.02, -0.02], [0.02, -0.02], [0.02, 0.02], [-0.02, 0.02]]


def _case(tall_at, tall_height=0.15, flat_goal=(0.30, 0.20, 0.0)):
    """A 1 cm flat square to move from (0.15, 0.20) to ``flat_goal`` and a tall box that
    stays where it is (at ``tall_at``)."""
    return case_from_dict({
        "format": "remp-case/1", "name": "tall_neighbour",
        "workspace": {"x": [0.0, 0.6], "y": [0.0, 0.4]},
        "objects": [
            {"name": "flat", "primitives": ["pick_place"], "polygon": FLAT, "height": 0.01,
             "start": [0.15, 0.20, 0.0], "goal": list(flat_goal)},
            {"name": "tall", "primitives": ["pick_place"], "polygon": TALL,
             "height": tall_height, "start": list(tall_at), "goal": list(tall_at)},
        ]}, "tall_neighbour.yaml")


def _default_yaw(case, action):
    return float(action_tool_yaws(action.path, RobotTimeModel().home_yaw_for(case.workspace))[0])


def _housing_centre(case, action):
    """Where the camera housing is, seen from above, at the default yaw over the start."""
    poly = dict((n, p) for n, p, _ in DEFAULT_STACK.footprints(
        *action.path[0, :2], _default_yaw(case, action)))[CAMERA]
    return poly.centroid.x, poly.centroid.y


def test_housing_footprint_is_the_mount_box():
    # yaw 0: the camera 0.10 m along flange -x = tool -x = base -x; the 124 mm box spans
    # 38-162 mm behind the tip, 29 mm across; its lowest corner 80 mm above the tip
    parts = {n: (p, below) for n, p, below in DEFAULT_STACK.footprints(0.0, 0.0, 0.0)}
    x0, y0, x1, y1 = parts[CAMERA][0].bounds
    assert (x0, x1) == pytest.approx((-0.162, -0.038), abs=1e-9)
    assert (y0, y1) == pytest.approx((-0.0145, 0.0145), abs=1e-9)
    assert parts[CAMERA][1] == pytest.approx(-0.080, abs=1e-9)
    assert parts[FLANGE][1] == pytest.approx(-0.100, abs=1e-9)
    # a calibrated mount 20 mm further out moves the housing with it
    mount = T_flange_camera()
    mount[0, 3] -= 0.02
    moved = {n: p for n, p, _ in ToolStack(camera_mount=mount).footprints(0.0, 0.0, 0.0)}
    assert moved[CAMERA].bounds[0] == pytest.approx(-0.182, abs=1e-9)


def test_candidates_nearest_first():
    off = candidate_offsets()
    assert off[0] == 0.0 and len(off) == 24
    assert np.all(np.diff(np.abs(off)) >= -1e-12)
    assert np.isclose(np.abs(off).max(), np.pi)


def test_default_yaw_hits_tall_neighbour_chosen_yaw_clears():
    probe = _case((0.45, 0.35, 0.0))
    action = Action.pick_place(0, probe.start[0], probe.goal[0])
    cx, cy = _housing_centre(probe, action)
    case = _case((cx, cy, 0.0))                     # the tall box where the camera goes down
    assert np.hypot(cx - 0.15, cy - 0.20) > 0.05    # beside the flat square, not over it
    first = action_clearance(action, case, case.start)
    assert not first.ok and first.hit[:2] == (CAMERA, "tall")
    assert "the arm's camera would hit 'tall'" in first.describe()
    choice = choose_wrist_yaw(action, case, case.start)
    assert choice.ok and abs(choice.yaw - _default_yaw(case, action)) > np.radians(10)
    chosen = Action.pick_place(0, case.start[0], case.goal[0], wrist_yaw=choice.yaw)
    assert action_clearance(chosen, case, case.start).ok
    # the same box 8 cm tall is below the housing (its lowest corner 9.2 cm above the table
    # at the seal: the 1 cm top, the 2 mm seal gap, 80 mm; less the 5 mm clearance): clear
    low = _case((cx, cy, 0.0), tall_height=0.08)
    assert action_clearance(action, low, low.start).ok
    # the tool follows the chosen yaw: the descent's waypoint has it, the place turns with
    # the object (no turn here)
    phases = {p.name: p for p in plan_action(chosen, case, RobotTimeModel())}
    assert phases["descend"].segments[0].end.yaw == pytest.approx(choice.yaw)
    assert phases["place"].segments[0].end.yaw == pytest.approx(choice.yaw)


def test_planner_records_the_clearing_yaw_and_the_validator_checks_it():
    probe = _case((0.45, 0.35, 0.0))
    action = Action.pick_place(0, probe.start[0], probe.goal[0])
    cx, cy = _housing_centre(probe, action)
    case = _case((cx, cy, 0.0))
    checker = MoveChecker(case)
    made = checker.make_action(case.start, 0, case.goal[0])
    assert made is not None and made.wrist_yaw is not None
    assert action_clearance(made, case, case.start).ok
    plan = run_planner("astar", case, PlannerOptions(budget_s=20.0, seed=0))
    assert plan.solved
    assert all(a.wrist_yaw is not None for a in plan.actions)
    assert validate_actions(case, plan.actions).valid
    # a hand-made plan at the default yaw: refused, naming the camera and the box
    report = validate_actions(case, [action])
    assert not report.valid
    assert "the arm's camera would hit 'tall'" in report.errors[0]
    assert "action 0 (pick_place flat)" in report.errors[0]


def test_action_no_yaw_clears_is_not_planned():
    # the tall box 25 mm from the square's goal: the flange (45 mm) meets it at every yaw
    case = _case((0.30, 0.265, 0.0), tall_height=0.20)
    action = Action.pick_place(0, case.start[0], case.goal[0])
    choice = choose_wrist_yaw(action, case, case.start)
    assert not choice.ok
    assert choice.default.hit[:2] == (FLANGE, "tall")
    assert MoveChecker(case).make_action(case.start, 0, case.goal[0]) is None
    # no planner places it there beside the tall box: greedy moves the box away, places
    # the square and puts the box back (the stack clears a 20 cm box's top); HBFS places it
    # inside the goal tolerance but farther from the box; A* and PMMR, whose move sets do
    # not move an object at its goal to make room for the tool, do not solve it
    solved = {}
    for planner in ("astar", "greedy", "hbfs", "pmmr"):
        plan = run_planner(planner, case, PlannerOptions(budget_s=10.0, seed=0))
        assert validate_actions(case, plan.actions).valid, planner
        state = case.start.copy()
        for a in plan.actions:
            beside = np.allclose(state[1], case.start[1])
            assert not (a.obj == 0 and beside and np.allclose(a.to_pose, case.goal[0])), planner
            state = a.apply(state)
        solved[planner] = (plan.solved, len(plan.actions))
    assert solved["greedy"] == (True, 3)
    # the same box 5 cm tall is no obstacle to the stack: planned
    low = _case((0.30, 0.265, 0.0), tall_height=0.05)
    assert run_planner("astar", low, PlannerOptions(budget_s=10.0, seed=0)).solved


def test_plan_io_round_trips_wrist_yaw(tmp_path):
    case = _case((0.45, 0.35, 0.0))
    yaw = 3.7                                # not wrapped: the yaw the wrist turns to
    plan = Plan(case=case.name, planner="hand", params={}, solved=True, plan_time_s=0.0,
                actions=[Action.pick_place(0, case.start[0], case.goal[0], wrist_yaw=yaw)])
    doc = json.loads(json.dumps(plan_to_dict(plan, case, RobotTimeModel())))
    assert doc["actions"][0]["wrist_yaw"] == pytest.approx(yaw)
    back = actions_from_dict(doc, case)
    assert back[0].wrist_yaw == pytest.approx(yaw)
    assert validate_plan_document(case, doc, back).valid
    doc["actions"][0]["wrist_yaw"] = "north"
    from planning.errors import BadInputError
    with pytest.raises(BadInputError, match="wrist_yaw"):
        actions_from_dict(doc, case)
    del doc["actions"][0]["wrist_yaw"]
    assert actions_from_dict(doc, case)[0].wrist_yaw is None


def test_drag_checks_the_housing_along_the_path():
    probe = _case((0.45, 0.35, 0.0))
    push = Action.push(0, [probe.start[0], [0.22, 0.20, 0.0], probe.goal[0]])
    yaw = float(action_tool_yaws(push.path, RobotTimeModel().home_yaw_for(probe.workspace))[0])
    # the housing's centre half-way along the drag
    poly = {n: p for n, p, _ in DEFAULT_STACK.footprints(0.225, 0.20, yaw)}[CAMERA]
    case = case_from_dict({
        "format": "remp-case/1", "name": "drag_by_tall",
        "workspace": {"x": [0.0, 0.6], "y": [0.0, 0.4]},
        "objects": [
            {"name": "flat", "primitives": ["push"], "polygon": FLAT, "height": 0.01,
             "start": [0.15, 0.20, 0.0], "goal": [0.30, 0.20, 0.0]},
            {"name": "tall", "primitives": ["pick_place"], "polygon": TALL, "height": 0.15,
             "start": [poly.centroid.x, poly.centroid.y, 0.0],
             "goal": [poly.centroid.x, poly.centroid.y, 0.0]}]}, "drag.yaml")
    # at the default yaw the housing is 40 mm from the box at either end of the drag (the
    # seal and the release are clear) and over it half-way
    clear = action_clearance(push, case, case.start)
    assert clear.hit == (CAMERA, "tall", "drag")
    choice = choose_wrist_yaw(push, case, case.start)
    assert choice.ok
    assert action_clearance(Action.push(0, push.path, wrist_yaw=choice.yaw), case,
                            case.start).ok


def _reachable_case_dict(tall_at, tall_height=0.15):
    """The square and the tall box in front of the base, where the arm reaches them."""
    return {
        "format": "remp-case/1", "name": "tall_neighbour",
        "workspace": {"x": [0.0, 0.6], "y": [-0.65, -0.25]},
        "objects": [
            {"name": "flat", "primitives": ["pick_place"], "polygon": FLAT, "height": 0.01,
             "start": [0.15, -0.45, 0.0], "goal": [0.05, -0.50, 0.0]},
            {"name": "tall", "primitives": ["pick_place"], "polygon": TALL,
             "height": tall_height, "start": list(tall_at), "goal": list(tall_at)}]}


def test_remp_app_validate_refuses_a_plan_whose_camera_would_hit(tmp_path, capsys):
    import yaml

    from app.cli import main
    probe = case_from_dict(_reachable_case_dict((0.45, -0.30, 0.0)), "probe.yaml")
    action = Action.pick_place(0, probe.start[0], probe.goal[0])
    cx, cy = _housing_centre(probe, action)
    case_path = tmp_path / "case.yaml"
    case_path.write_text(yaml.safe_dump(_reachable_case_dict((cx, cy, 0.0))))
    case = case_from_dict(_reachable_case_dict((cx, cy, 0.0)), str(case_path))
    hand = Plan(case=case.name, planner="hand", params={}, solved=False, plan_time_s=0.0,
                actions=[action])
    plan_path = tmp_path / "plan.json"
    plan_path.write_text(json.dumps(plan_to_dict(hand, case, RobotTimeModel())))
    assert main(["validate", str(case_path), str(plan_path)]) == 1
    err = capsys.readouterr().err
    assert "action 0 (pick_place flat)" in err and "the arm's camera would hit 'tall'" in err
    # the same move at a wrist yaw that turns the camera away: valid and solved
    yaw = choose_wrist_yaw(action, case, case.start).yaw
    hand.actions = [Action.pick_place(0, case.start[0], case.goal[0], wrist_yaw=yaw)]
    hand.solved = True
    plan_path.write_text(json.dumps(plan_to_dict(hand, case, RobotTimeModel())))
    assert main(["validate", str(case_path), str(plan_path)]) == 0
    # a calibrated mount (the UR5e cells' ur5e.calibration) is the one checked: the
    # nominal mount turned about the flange axis by the chosen yaw's offset puts the
    # housing at the chosen yaw where the nominal one was at the default (Rz(yaw) Rx(pi)
    # Rz(off) = Rz(yaw - off) Rx(pi)): over the box again
    off = yaw - _default_yaw(case, action)
    Rz = np.eye(4)
    Rz[:2, :2] = [[np.cos(off), -np.sin(off)], [np.sin(off), np.cos(off)]]
    turned = Rz @ T_flange_camera()
    assert not action_clearance(hand.actions[0], case, case.start,
                                ToolStack(camera_mount=turned)).ok
    calib = tmp_path / "calibration.yaml"
    calib.write_text(yaml.safe_dump({"format": "remp-calibration/1",
                                     "T_flange_camera": np.round(turned, 12).tolist()}))
    cfg = tmp_path / "cell.yaml"
    cfg.write_text(yaml.safe_dump({"ur5e": {"calibration": str(calib)}}))
    assert main(["validate", str(case_path), str(plan_path), "--robot", "ur5e-loopback",
                 "--config", str(cfg)]) == 1
    assert "the arm's camera would hit 'tall'" in capsys.readouterr().err


def test_the_simulator_and_the_ur_programs_turn_the_wrist_to_the_chosen_yaw(tmp_path):
    """In the simulator the default yaw's camera hits the tall box (a fault naming both);
    the chosen yaw moves the same object cleanly. The UR5e program of the chosen yaw
    differs from the default's in the tool's rotation only."""
    from robot.errors import UnexpectedCollisionError
    from robot.sim.backend import SimRobot
    from robot.ur.script import action_program

    probe = case_from_dict(_reachable_case_dict((0.45, -0.30, 0.0)), "probe.yaml")
    action = Action.pick_place(0, probe.start[0], probe.goal[0])
    cx, cy = _housing_centre(probe, action)
    case = case_from_dict(_reachable_case_dict((cx, cy, 0.0)), "tall.yaml")
    chosen = Action.pick_place(
        0, case.start[0], case.goal[0],
        wrist_yaw=choose_wrist_yaw(action, case, case.start).yaw)
    with SimRobot(case) as robot:
        with pytest.raises(UnexpectedCollisionError) as fault:
            robot.execute(action)
    assert fault.value.link == "camera" and fault.value.hit == "tall"
    with SimRobot(case) as robot:
        result = robot.execute(chosen)
    assert np.allclose(result.poses_after[0][:2], case.goal[0][:2], atol=0.003)
    model = RobotTimeModel()
    ws = case.workspace
    programs = [action_program("remp_action", plan_action(a, case, model),
                               DEFAULT_STACK.tool.T_flange_tcp(),
                               q_start=model.home_joints_for(ws),
                               start_yaw=model.home_yaw_for(ws)) for a in (action, chosen)]
    assert programs[0] != programs[1]
    # the same number of statements: the same phases, other tool poses
    assert len(programs[0].splitlines()) == len(programs[1].splitlines())
