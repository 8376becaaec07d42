"""``UR5eRobot`` on the loopback controller: the Robot interface over real sockets."""
from __future__ import annotations

import numpy as np
import pytest

from perception.frame import D455_848x480, Frame
from planning.actions import Action
from planning.arm.kinematics import fk
from planning.case_io import resolve_case
from planning.cell_layout import OBSERVE_CAMERA_HEIGHT
from planning.cost import RobotTimeModel
from robot.errors import ProtectiveStopError, RobotFault
from robot.interface import CameraSource, Robot
from robot.ur.backend import UR5eRobot
from robot.ur.loopback import LoopbackController, LoopbackSettings
from robot.ur.settings import UR5eSettings

#: Position agreement (m) of commanded and reported poses (IK residuals are ~1e-9).
POSE_TOL = 1e-6


class RecordingCamera:
    """A camera source for this layer's test: a blank frame stamped with the given pose."""

    def __init__(self):
        self.poses = []

    def capture(self, T_base_camera, timestamp=0.0, name="frame") -> Frame:
        self.poses.append(np.array(T_base_camera))
        k = D455_848x480
        return Frame(np.zeros((k.height, k.width, 3), np.uint8),
                     np.zeros((k.height, k.width), np.float32), k, np.array(T_base_camera),
                     timestamp=timestamp, source="test", name=name)


@pytest.fixture
def cell():
    case = resolve_case("demo")
    with LoopbackController(state_hz=50.0, realtime_hz=0.0, settings=LoopbackSettings(
            power_on_delay_s=0.0, brake_release_delay_s=0.0, unlock_lockout_s=0.0)) as controller:
        settings = UR5eSettings(host="127.0.0.1", primary_port=controller.ports["primary"],
                                dashboard_port=controller.ports["dashboard"], suction_pin=1,
                                start_timeout_s=2.0, program_timeout_s=10.0)
        robot = UR5eRobot(case, settings=settings, camera=RecordingCamera(), power_on=True)
        yield case, controller, robot
        robot.close()


def test_is_a_robot_and_powers_the_arm_up_with_power_on(cell):
    case, controller, robot = cell
    assert isinstance(robot, Robot) and isinstance(robot.camera, CameraSource)
    controller.state.power_on = controller.state.brakes_released = False
    robot.connect()
    assert controller.state.power_on and controller.state.brakes_released


def test_executes_a_pick_and_a_push_with_the_time_model_timing(cell):
    case, controller, robot = cell
    model = RobotTimeModel()
    pick = next(i for i, o in enumerate(case.objects) if o.can_pick)
    push = next(i for i, o in enumerate(case.objects) if o.push_only)
    actions = [Action.pick_place(pick, case.start[pick], case.goal[pick]),
               Action.push(push, np.stack([case.start[push], case.goal[push]]))]
    robot.connect()
    robot.home()
    clock = controller.clock_s
    for action in actions:
        result = robot.execute(action)
        assert [name for name, _ in result.phases] == [n for n, _ in model.phases(action, case)]
    expected = sum(model.action_time(a, case) for a in actions)
    assert controller.clock_s - clock == pytest.approx(expected, abs=1e-3)
    outputs = [args for _, fn, args in controller.executed if fn == "set_tool_digital_out"]
    assert outputs == [(1, True), (1, False)] * 2
    np.testing.assert_allclose((fk(controller.state.q) @ robot.T_flange_tcp)[:3, 3],
                               model.home_for(case.workspace), atol=POSE_TOL)


def test_protective_stop_names_the_action_and_recovers(cell):
    case, controller, robot = cell
    pick = next(i for i, o in enumerate(case.objects) if o.can_pick)
    action = Action.pick_place(pick, case.start[pick], case.goal[pick])
    robot.connect()
    robot.home()
    controller.inject("protective_stop", after_statements=3)
    with pytest.raises(ProtectiveStopError) as info:
        robot.execute(action)
    assert info.value.action_index == 0 and info.value.obj == case.objects[pick].name
    assert "action 0" in str(info.value) and case.objects[pick].name in str(info.value)
    robot.stop()
    robot.recover_protective_stop()
    robot.execute(action)  # the same action again, after recovery
    assert not controller.state.protective_stopped


def test_capture_stamps_the_frame_with_the_reported_camera_pose(cell):
    case, controller, robot = cell
    frame = robot.capture()
    T = robot.camera.poses[-1]
    np.testing.assert_allclose(T, fk(controller.state.q) @ robot.T_flange_cam, atol=POSE_TOL)
    ws = case.workspace
    np.testing.assert_allclose(T[:3, 3], [(ws.x_min + ws.x_max) / 2, (ws.y_min + ws.y_max) / 2,
                                          OBSERVE_CAMERA_HEIGHT], atol=POSE_TOL)
    assert frame.name == "frame_0001"


def test_capture_without_a_camera_source_is_a_fault(cell):
    case, controller, robot = cell
    robot.camera = None
    with pytest.raises(RobotFault, match="no camera source"):
        robot.capture()


def test_unreachable_controller_is_a_connection_fault():
    case = resolve_case("demo")
    with LoopbackController() as controller:
        port = controller.ports["primary"]
    robot = UR5eRobot(case, settings=UR5eSettings(host="127.0.0.1", primary_port=port,
                                                  dashboard_port=port, connect_timeout_s=1.0))
    with pytest.raises(RobotFault, match="cannot connect"):
        robot.connect()
