"""The UR socket clients against the loopback controller: real sockets on 127.0.0.1,
the real wire formats, URScript from real plans, and injected faults."""
from __future__ import annotations

import socket

import numpy as np
import pytest

from planning.actions import Action
from planning.arm.kinematics import fk, tool_down_pose
from planning.arm.mounts import T_flange_tool
from planning.arm.phases import plan_action
from planning.case_io import resolve_case
from planning.cost import RobotTimeModel
from robot.errors import ConnectionLostError, ProtectiveStopError, RobotFault
from robot.ur import realtime
from robot.ur.dashboard import DashboardClient
from robot.ur.loopback import DEFAULT_Q, LoopbackController, LoopbackSettings
from robot.ur.primary_client import PrimaryClient
from robot.ur.script import SuctionIO, action_program, urscript_pose

#: Position / rotation agreement (m, rad) between a commanded and a reported TCP pose.
POSE_TOL = 1e-6
#: No power-on, brake-release or unlock delays (those are tested in test_ur_bring_up).
NO_DELAYS = LoopbackSettings(power_on_delay_s=0.0, brake_release_delay_s=0.0,
                             unlock_lockout_s=0.0)


@pytest.fixture
def controller():
    with LoopbackController(state_hz=50.0, realtime_hz=50.0, settings=NO_DELAYS) as c:
        yield c


@pytest.fixture
def client(controller):
    with PrimaryClient("127.0.0.1", controller.ports["primary"]) as c:
        yield c


def test_connect_reads_version_and_state(controller, client):
    assert client.version.project == "URControl" and client.version.major == 5
    np.testing.assert_allclose(client.state.joints.q_actual, DEFAULT_Q)
    # the reported TCP pose is the forward kinematics of the reported joints
    T = fk(client.state.joints.q_actual)
    np.testing.assert_allclose(client.state.cartesian.tcp_pose[:3], T[:3, 3], atol=POSE_TOL)


def test_movel_program_reaches_its_pose(controller, client):
    T = tool_down_pose(0.05, -0.45, 0.25, 0.3)
    program = f"def reach_1():\n  movel({urscript_pose(T)}, t=2.0)\n  textmsg(\"at\", \"pose\")\nend\n"
    report = client.run_program("reach_1", program)
    assert report.texts == ["atpose"]
    np.testing.assert_allclose(client.state.cartesian.tcp_pose[:3], T[:3, 3], atol=POSE_TOL)
    np.testing.assert_allclose(fk(client.state.joints.q_actual), T, atol=POSE_TOL)
    assert controller.clock_s == pytest.approx(2.0)  # the movel's t, in controller time


def test_action_program_from_a_real_plan(controller, client):
    """A pick-n-place of the demo case, planned by the time model, runs on the loopback:
    every tool pose is reachable, suction goes on then off, the arm ends at home, and the
    controller's clock advances by the time model's duration of the action."""
    case = resolve_case("demo")
    model = RobotTimeModel()
    obj = next(i for i, o in enumerate(case.objects) if o.can_pick)
    action = Action.pick_place(obj, case.start[obj], case.goal[obj])
    phases = plan_action(action, case, model)
    suction = SuctionIO(pin=1)
    text = action_program("remp_action_0", phases, T_flange_tool(), suction,
                          q_start=client.state.joints.q_actual)
    assert text.count("movej([") == 2   # the approach and return transits, in joints
    client.run_program("remp_action_0", text)
    tool_calls = [args for _, fn, args in controller.executed if fn == "set_tool_digital_out"]
    assert tool_calls == [(1, True), (1, False)]
    assert controller.state.tool_outputs == 0
    home = model.home_for(case.workspace)
    np.testing.assert_allclose(client.state.cartesian.tcp_pose[:3], home, atol=POSE_TOL)
    assert controller.clock_s == pytest.approx(model.action_time(action, case), abs=1e-3)


def test_unknown_function_is_a_script_error_and_runs_nothing(controller, client):
    program = "def bad_2():\n  movel(p[0.1, -0.4, 0.3, 0, 3.14, 0], t=1)\n  vg10_grip(1)\nend\n"
    with pytest.raises(RobotFault, match="line 3.*vg10_grip"):
        client.run_program("bad_2", program, start_timeout_s=2.0)
    assert controller.executed == []


def test_protective_stop_fails_the_program_and_unlocks(controller, client):
    T = tool_down_pose(0.05, -0.45, 0.25, 0.0)
    program = (f"def stopped_3():\n  movel({urscript_pose(T)}, t=1)\n"
               f"  movel({urscript_pose(T)}, t=1)\nend\n")
    controller.inject("protective_stop", after_statements=1)
    with pytest.raises(ProtectiveStopError):
        client.run_program("stopped_3", program)
    assert len(controller.executed) == 1
    with DashboardClient("127.0.0.1", controller.ports["dashboard"]) as dash:
        assert dash.safety_status() == "PROTECTIVE_STOP"
        dash.command("unlock protective stop")
        assert dash.safety_status() == "NORMAL"
        assert dash.robot_mode() == "RUNNING"
    client.run_program("stopped_3", program)  # runs again once unlocked
    assert len(controller.executed) == 3


def test_program_refused_while_protective_stopped(controller, client):
    controller.protective_stop()
    with pytest.raises(RobotFault):
        client.run_program("refused_4", "def refused_4():\n  sleep(0.1)\nend\n",
                           start_timeout_s=2.0)
    assert controller.executed == []


def test_dropped_connection_is_reported(controller, client):
    controller.inject("drop", after_statements=0)
    with pytest.raises(ConnectionLostError):
        client.run_program("dropped_5", "def dropped_5():\n  sleep(1)\nend\n")
    assert not client.connected
    with pytest.raises(ConnectionLostError):
        client.send_script("textmsg(\"again\")")
    # the controller still listens: a new client connects
    with PrimaryClient("127.0.0.1", controller.ports["primary"]) as again:
        again.run_program("after_6", "def after_6():\n  sleep(0.5)\nend\n")


def test_connect_to_a_closed_port_is_a_connection_error():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]  # bound but not listening
        with pytest.raises(ConnectionLostError, match="cannot connect"):
            PrimaryClient("127.0.0.1", port, connect_timeout_s=1.0).connect()


def test_plain_state_commands(controller, client):
    with DashboardClient("127.0.0.1", controller.ports["dashboard"]) as dash:
        client.send_script("power off")
        with pytest.raises(RobotFault):
            client.run_program("off_7", "def off_7():\n  sleep(0.1)\nend\n", start_timeout_s=2.0)
        assert dash.robot_mode() == "POWER_OFF"
        dash.command("power on")
        dash.command("brake release")
        assert dash.robot_mode() == "RUNNING"
        assert dash.command("no such command").startswith("could not understand")


def test_realtime_port_streams_the_joint_state(controller, client):
    T = tool_down_pose(0.0, -0.5, 0.3, 0.0)
    client.run_program("rt_8", f"def rt_8():\n  movel({urscript_pose(T)}, t=1)\nend\n")
    with socket.create_connection(("127.0.0.1", controller.ports["realtime"]), timeout=5) as s:
        buffer, states = b"", []
        while not states:
            chunk = s.recv(4096)
            assert chunk, "real-time port closed"
            states, buffer = realtime.split_messages(buffer + chunk)
    assert states[0].size == realtime.LENGTH_5_10
    np.testing.assert_allclose(states[0].q_actual, controller.state.q)
    np.testing.assert_allclose(states[0].tool_vector_actual[:3], T[:3, 3], atol=POSE_TOL)


def test_fault_armed_for_a_later_program(controller, client):
    controller.inject("protective_stop", after_statements=0, after_programs=1)
    client.run_program("first_9", "def first_9():\n  sleep(0.1)\nend\n")
    with pytest.raises(ProtectiveStopError):
        client.run_program("second_10", "def second_10():\n  sleep(0.1)\nend\n")
    assert [fn for name, fn, _ in controller.executed] == ["sleep"]
