"""Bring-up of the UR5e driver as UR users expect, over real sockets on 127.0.0.1 against
the loopback controller: the dashboard checks before the primary port is opened
(software version, Remote Control, safety status, robot mode), power-on only behind
``power_on`` (``--power-on``), the confirmation before the first motion and the first
move straight up, ``ur5e.speed_fraction`` in every program, and the cup kept on through
a protective stop; the first frame checked against the configured table height and
stamped in the table frame."""
from __future__ import annotations

import io
import json

import numpy as np
import pytest

from app.cli import main
from app.options import FirstMotionPrompt
from planning.actions import Action
from planning.arm.kinematics import fk, ik, tool_down_pose
from planning.arm.mounts import T_flange_tool
from planning.case_io import resolve_case
from planning.cost import RobotTimeModel
from planning.errors import BadInputError
from robot.errors import RobotFault
from robot.ur.backend import UR5eRobot
from robot.ur.dashboard import DashboardClient
from robot.ur.loopback import LoopbackController, LoopbackSettings
from robot.ur.script import scale_motions
from robot.ur.settings import UR5eSettings

#: Delays short enough for a test and long enough to be waited for.
QUICK = dict(power_on_delay_s=0.05, brake_release_delay_s=0.05, unlock_lockout_s=0.0)


def _cell(settings: LoopbackSettings, version=(5, 12, 6, 1102099), q_start=None, **robot):
    """A started controller and a UR5eRobot for it (the caller closes both)."""
    model = RobotTimeModel()
    case = resolve_case("demo")
    q = model.home_joints_for(case.workspace) if q_start is None else q_start
    controller = LoopbackController(q_start=q, state_hz=50.0, realtime_hz=0.0,
                                    version=version, settings=settings).start()
    ur = dict(robot.pop("ur5e", {}))
    s = UR5eSettings(host="127.0.0.1", primary_port=controller.ports["primary"],
                     dashboard_port=controller.ports["dashboard"], connect_timeout_s=2.0,
                     start_timeout_s=2.0, program_timeout_s=10.0, **ur)
    return controller, UR5eRobot(case, settings=s, time_model=model, **robot)


@pytest.fixture
def closing():
    """Closes what the test opened."""
    opened = []
    yield opened.append
    for thing in reversed(opened):
        thing.close()


def _opened(closing, controller, robot):
    closing(controller)
    closing(robot)
    return controller, robot


def test_local_mode_is_refused_before_the_primary_port_is_opened(closing):
    controller, robot = _opened(closing, *_cell(LoopbackSettings(remote_control=False)))
    with pytest.raises(BadInputError, match="not in remote control") as info:
        robot.connect()
    assert "Remote Control" in info.value.one_line() and "\n" not in info.value.one_line()
    assert robot.primary is None and controller.scripts == []
    # what Local mode does to a client that tries anyway: the primary port drops it
    from robot.errors import ConnectionLostError
    from robot.ur.primary_client import PrimaryClient
    with pytest.raises(ConnectionLostError):
        PrimaryClient("127.0.0.1", controller.ports["primary"], 1.0).connect()
    with DashboardClient("127.0.0.1", controller.ports["dashboard"]) as dash:
        with pytest.raises(RobotFault, match="Remote Control mode"):
            dash.command("power on")


def test_a_local_mode_controller_is_exit_2_naming_remote_control(tmp_path, capsys):
    """The done-when check through the command line: exit 2, one line naming remote
    control (the backend test above shows no program was sent)."""
    config = tmp_path / "cell.yaml"
    config.write_text("loopback:\n  remote_control: false\n")
    code = main(["run", "--robot", "ur5e-loopback", "--perception", "truth", "--no-images",
                 "--config", str(config), "--out", str(tmp_path / "run"), "--yes"])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1 and "remote control" in err[0]
    assert "Remote Control" in err[0]


def test_old_software_is_refused_naming_its_version(closing):
    controller, robot = _opened(closing, *_cell(LoopbackSettings(), version=(5, 4, 3, 0)))
    with pytest.raises(BadInputError, match=r"URSoftware 5\.4\.3.*PolyScope 5\.6 or later"):
        robot.connect()
    assert controller.scripts == []


def test_an_active_protective_stop_is_refused_with_what_to_do(closing):
    controller, robot = _opened(closing, *_cell(LoopbackSettings()))
    controller.protective_stop()
    with pytest.raises(BadInputError, match="safety status PROTECTIVE_STOP.*unlock it on "
                                            "the pendant"):
        robot.connect()


@pytest.mark.parametrize("mode", ["POWER_OFF", "IDLE"])
def test_an_arm_that_is_not_running_needs_power_on(closing, mode):
    controller, robot = _opened(closing, *_cell(LoopbackSettings(robot_mode=mode, **QUICK)))
    with pytest.raises(BadInputError, match=f"robot mode {mode}.*--power-on"):
        robot.connect()
    assert controller.state.robot_mode != 7 and controller.scripts == []


def test_power_on_waits_for_each_robot_mode_and_a_reconnect_powers_nothing(closing):
    controller, robot = _opened(closing, *_cell(LoopbackSettings(robot_mode="POWER_OFF",
                                                                 **QUICK), power_on=True))
    robot.connect()  # returns once RUNNING: power on, IDLE, brake release, RUNNING
    assert controller.state.robot_mode == 7
    # the arm switched off behind the driver's back: a reconnect does not power it on
    controller.dashboard_reply("power off")
    robot.reconnect()
    assert controller.state.robot_mode == 3
    assert robot.controller_state()["robot_mode"] == "POWER_OFF"


def test_power_on_that_never_reaches_the_mode_times_out(closing):
    controller, robot = _opened(closing, *_cell(
        LoopbackSettings(robot_mode="POWER_OFF", power_on_delay_s=30.0), power_on=True,
        ur5e={"power_on_timeout_s": 0.2}))
    with pytest.raises(RobotFault, match=r"robot mode POWER_ON 0\.2 s after 'power on'"):
        robot.connect()


def _low_start(model: RobotTimeModel, case):
    """Joints with the cup 3 cm above the table, off home."""
    T = tool_down_pose(0.05, -0.45, model.table_z + 0.03, 0.0)
    return ik(T, model.home_joints_for(case.workspace), T_flange_tool=T_flange_tool())


def _run_unlocking(robot, case, model: RobotTimeModel, run_dir) -> dict:
    """The run loop on ``robot`` with recovery allowed to unlock a protective stop (no
    waits); the run's summary."""
    from app.run.loop import Episode, RunSettings, TruthObserver
    from app.run.record import RunRecorder
    from app.run.recovery import RecoveryPolicy
    from planning.planners import PlannerOptions

    recorder = RunRecorder(run_dir)
    policy = RecoveryPolicy(backoff_s=0.0, backoff_max_s=0.0, protective_stop_wait_s=0.0,
                            unlock_protective_stops=True)
    try:
        return Episode(robot, case, RunSettings(planner="astar", options=PlannerOptions()),
                       TruthObserver(), recorder, model, draw_steps=False,
                       recovery=policy).run()
    finally:
        recorder.close()


def test_the_first_motion_is_confirmed_and_leaves_straight_up(closing):
    model, case = RobotTimeModel(), resolve_case("demo")
    answers, shown = io.StringIO("yes\n"), io.StringIO()
    prompt = FirstMotionPrompt(stdin=answers, stderr=shown)
    controller, robot = _opened(closing, *_cell(LoopbackSettings(),
                                                q_start=_low_start(model, case),
                                                confirm=prompt))
    start = fk(controller.state.q) @ robot.T_flange_tcp
    robot.connect()
    robot.home()
    text = shown.getvalue()
    assert "controller: 127.0.0.1" in text and "workspace: x" in text
    assert "speed: 100 %" in text and "straight up (movel)" in text and "movej" in text
    # the first program lifts the cup straight up to the approach height, then home
    lift, move = controller.scripts[0], controller.scripts[1]
    assert "remp_lift_" in lift and "movel(" in lift and "movej" not in lift
    assert "remp_move_" in move and "movej(" in move
    after_lift = [args for name, fn, args in controller.executed
                  if name.startswith("remp_lift") and fn == "movel"][0][0]
    np.testing.assert_allclose(after_lift[:2], start[:2, 3], atol=1e-6)
    assert after_lift[2] == pytest.approx(model.table_z + model.approach_height, abs=1e-6)
    robot.move_tool(tool_down_pose(0.0, -0.5, 0.3, 0.0))  # later motions: no question
    assert text == shown.getvalue() and answers.read() == ""


def test_a_refused_confirmation_moves_nothing(closing):
    prompt = FirstMotionPrompt(stdin=io.StringIO("no\n"), stderr=io.StringIO())
    model, case = RobotTimeModel(), resolve_case("demo")
    controller, robot = _opened(closing, *_cell(LoopbackSettings(),
                                                q_start=_low_start(model, case),
                                                confirm=prompt))
    with pytest.raises(BadInputError, match="--yes"):
        robot.home()
    assert controller.scripts == [] and controller.executed == []


def test_without_a_terminal_and_without_yes_the_run_is_refused(tmp_path, capsys, monkeypatch):
    monkeypatch.setattr("sys.stdin", io.StringIO(""))
    code = main(["run", "--robot", "ur5e-loopback", "--out", str(tmp_path / "run")])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1 and "--yes" in err[0]
    assert not (tmp_path / "run").exists()
    # --yes is accepted with every --robot; --power-on only on the UR5e cells
    assert main(["run", "--robot", "sim", "--power-on", "--out", str(tmp_path / "sim")]) == 2
    assert "--power-on" in capsys.readouterr().err


def test_speed_fraction_scales_every_program(closing):
    case = resolve_case("demo")
    pick = next(i for i, o in enumerate(case.objects) if o.can_pick)
    action = Action.pick_place(pick, case.start[pick], case.goal[pick])
    clocks = {}
    for fraction in (1.0, 0.5):
        controller, robot = _opened(closing, *_cell(LoopbackSettings(),
                                                    ur5e={"speed_fraction": fraction}))
        robot.connect()
        before = controller.clock_s
        robot.execute(action)
        clocks[fraction] = controller.clock_s - before
        assert controller.executed[-1][1] == "movej"
    sleeps = sum(seconds for name, seconds in RobotTimeModel().phases(action, case)
                 if name in ("suction_on", "release"))
    # motions take twice as long; the suction's sleeps do not change
    assert clocks[0.5] - sleeps == pytest.approx(2 * (clocks[1.0] - sleeps), rel=1e-3)


def test_scale_motions_rewrites_only_motions():
    text = ("def p():\n  movel(p[0, 0, 0.3, 0, 3.14, 0], t=1.0000)\n"
            "  movej([0, 0, 0, 0, 0, 0], a=1.4, v=1.05)\n  sleep(0.5000)\nend\n")
    out = scale_motions(text, 0.5)
    assert "t=2.0000" in out and "a=0.350000" in out and "v=0.525000" in out
    assert "sleep(0.5000)" in out and scale_motions(text, 1.0) == text
    with pytest.raises(ValueError):
        scale_motions("def p():\n  movel(p[0, 0, 0.3, 0, 3.14, 0])\nend\n", 0.5)


def test_a_stop_with_the_cup_on_keeps_the_vacuum_on(tmp_path):
    """A protective stop after the seal, with unlocking allowed: the run ends anyway (the
    object is not released where the arm stopped), the suction output stays on through
    the stop and the end of the run, and the message says the object is left for the
    person."""
    from robot.ur.loopback_world import create

    case = resolve_case("demo")
    model = RobotTimeModel()
    robot = create(case, time_model=model)
    send = robot._run
    armed = []

    def stop_after_the_seal(text_for, label):
        if label == "action" and not armed:
            armed.append(label)
            # set_tcp, approach, descent, suction on, its sleep: then the stop
            robot.controller.inject("protective_stop", after_statements=5)
        return send(text_for, label)

    robot._run = stop_after_the_seal
    summary = _run_unlocking(robot, case, model, tmp_path / "run")
    assert summary["stop_reason"] == "robot_fault" and summary["actions"] == 0
    assert "the vacuum is kept on" in summary["error"] and "left for you" in summary["error"]
    assert robot.controller.state.tool_outputs & 1  # still on after the run's stop
    assert robot.world.held is not None
    events = [json.loads(line) for line in (tmp_path / "run" / "events.jsonl").read_text()
              .splitlines()]
    gave_up = [e for e in events if e["event"] == "recovery"]
    assert [e["outcome"] for e in gave_up] == ["gave_up"] and gave_up[0]["cup"] == "on"


def test_a_stop_that_reports_a_collision_ends_the_run(tmp_path):
    """Unlocking allowed, but the controller's report names a collision: the run ends."""
    from robot.ur.loopback_world import create

    case = resolve_case("demo")
    model = RobotTimeModel()
    robot = create(case, time_model=model)
    send = robot._run

    def collide(text_for, label):
        if label == "action":
            robot.controller.inject("protective_stop", after_statements=2, cause="collision")
        return send(text_for, label)

    robot._run = collide
    summary = _run_unlocking(robot, case, model, tmp_path / "run")
    assert summary["stop_reason"] == "robot_fault"
    assert "collision" in summary["error"] and "points at a collision" in summary["error"]
    assert "the cup is off" in summary["error"]


def test_a_protective_stop_that_is_not_raised_by_the_backend_is_unaffected():
    """The simulator's cells (no ``protective_stops_want_a_person``) keep unlocking."""
    from app.run.recovery import Recovery, RecoveryPolicy

    class Arm:
        name = "fake"

        def stop(self):
            pass

        def unlock_protective_stop(self):
            self.unlocked = True

    arm = Arm()
    events = []
    Recovery(RecoveryPolicy(protective_stop_wait_s=0.0), arm,
             lambda name, **f: events.append(f)).handle("protective_stop", 0, "stop")
    assert arm.unlocked and events[-1]["outcome"] == "replanned"


def _loopback(case, model, world_table_z):
    """A loopback cell whose world's table lies at ``world_table_z`` while the robot's
    time model says ``model.table_z``."""
    from robot.ur.loopback_world import LoopbackUR5e, LoopbackWorld, WorldCamera

    world = LoopbackWorld(case, table_z=world_table_z)
    controller = LoopbackController(q_start=model.home_joints_for(case.workspace),
                                    world=world).start()
    return LoopbackUR5e(case, controller, world, time_model=model,
                        camera=WorldCamera(world))


def test_a_table_below_the_base_is_seen_in_the_table_frame(closing):
    """``robot_time.table_z`` below the base: the frames are stamped in the table frame,
    so perception finds every object where the world holds it."""
    import dataclasses

    from perception.pipeline import perceive, poses_for_case

    case = resolve_case("demo")
    model = dataclasses.replace(RobotTimeModel(), table_z=-0.2)
    robot = _loopback(case, model, -0.2)
    closing(robot)
    frame = robot.capture()
    true_camera = fk(robot.joints()) @ robot.T_flange_cam
    assert frame.T_base_camera[2, 3] == pytest.approx(true_camera[2, 3] + 0.2, abs=1e-9)
    poses = poses_for_case(perceive(frame, case), case)
    np.testing.assert_allclose(poses[:, :2], robot.true_poses()[:, :2], atol=0.01)


def test_a_table_that_is_not_where_configured_is_refused(closing):
    case = resolve_case("demo")
    robot = _loopback(case, RobotTimeModel(), -0.03)  # configured 0, truly 3 cm lower
    closing(robot)
    with pytest.raises(BadInputError, match=r"robot_time\.table_z.*30 mm from the configured"):
        robot.capture()
