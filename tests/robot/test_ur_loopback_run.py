"""``remp-app run --robot ur5e-loopback``: the whole percept-plan-act loop over real
sockets (URScript to the loopback controller, its kinematic world seen by the rendered
wrist camera, perception, planning), no hardware."""
from __future__ import annotations

import json

import numpy as np
import pytest

from app.cli import main
from planning.arm.kinematics import tool_down_pose
from planning.arm.phases import SEAL_GAP
from planning.case_io import resolve_case
from planning.cost import RobotTimeModel
from robot.ur.loopback_world import LoopbackWorld


def test_run_solves_the_demo_over_sockets(tmp_path):
    out = tmp_path / "run"
    assert main(["run", "--robot", "ur5e-loopback", "--out", str(out), "--no-images",
                 "--yes"]) == 0
    summary = json.loads((out / "summary.json").read_text())
    assert summary["solved"] and summary["stop_reason"] == "solved"
    assert summary["actions"] >= 5 and summary["robot_time_s"] > 0
    events = [json.loads(line) for line in (out / "events.jsonl").read_text().splitlines()]
    assert sum(e["event"] == "action_finished" for e in events) == summary["actions"]


def test_world_moves_only_the_object_under_the_cup():
    case = resolve_case("demo")
    model = RobotTimeModel()
    world = LoopbackWorld(case, table_z=model.table_z, suction_pin=0)
    i = 0
    pose = case.start[i]
    top = model.table_z + case.objects[i].height + SEAL_GAP
    world.on_suction(0, True, tool_down_pose(5.0, 5.0, top, 0.0))  # over nothing
    assert world.held is None
    world.on_suction(0, True, tool_down_pose(pose[0], pose[1], top, 0.3))
    assert world.held == i
    world.on_motion(tool_down_pose(pose[0] + 0.1, pose[1], top + 0.1, 0.3 + np.pi / 2))
    np.testing.assert_allclose(world.poses[i][:2], [pose[0] + 0.1, pose[1]], atol=1e-12)
    assert np.isclose(np.angle(np.exp(1j * (world.poses[i][2] - pose[2] - np.pi / 2))), 0.0)
    world.on_suction(0, False, tool_down_pose(0, 0, 0, 0))
    world.on_motion(tool_down_pose(0.0, -0.5, 0.3, 0.0))
    np.testing.assert_allclose(world.poses[i][:2], [pose[0] + 0.1, pose[1]], atol=1e-12)
    np.testing.assert_array_equal(world.poses[1:], case.start[1:])


@pytest.mark.parametrize("kind, error", [("protective_stop", "ProtectiveStopError"),
                                         ("drop", "ConnectionLostError")])
def test_faults_mid_run_are_recorded_with_the_action(tmp_path, kind, error):
    """With recovery off, a protective stop or a dropped connection in the third action's
    program stops the run as a robot fault; the run directory names the fault and keeps
    the steps done."""
    from app.run.loop import Episode, RunSettings, TruthObserver
    from app.run.record import RunRecorder
    from app.run.recovery import RecoveryPolicy
    from planning.planners import PlannerOptions
    from robot.ur.loopback_world import create

    case = resolve_case("demo")
    model = RobotTimeModel()
    robot = create(case, time_model=model)
    actions = []
    send = robot._run

    def arm_before_the_third_action(text_for, label):
        """Arms the fault just before the third action's program is sent."""
        if label == "action":
            actions.append(label)
            if len(actions) == 3:
                robot.controller.inject(kind, after_statements=4)
        return send(text_for, label)

    robot._run = arm_before_the_third_action
    recorder = RunRecorder(tmp_path / "run")
    settings = RunSettings(planner="astar", options=PlannerOptions(), replan="every",
                           max_actions=20)
    summary = Episode(robot, case, settings, TruthObserver(), recorder, model,
                      draw_steps=False, recovery=RecoveryPolicy(enabled=False)).run()
    recorder.close()
    assert summary["stop_reason"] == "robot_fault" and error in summary["error"]
    assert "action 2" in summary["error"]
    assert summary["actions"] == 2
    events = [json.loads(line) for line in (tmp_path / "run" / "events.jsonl").read_text()
              .splitlines()]
    assert [e["event"] for e in events][-2:] == ["error", "stop"]
