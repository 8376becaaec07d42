"""``UR5eRobot``: a real UR5e behind the :class:`robot.interface.Robot` API, over plain
sockets (the primary interface for URScript and state, the dashboard for power and
protective-stop recovery; no RTDE).

Each action becomes one URScript program (:func:`robot.ur.script.action_program`) built
from the same timed phase plan the simulator executes, so the real arm moves through the
same tool waypoints with the same durations; the program's name carries the action's
index (``remp_action_<k>``) and the call returns when the controller reports it stopped.
Robot time is wall-clock here (the controller's speed slider stretches it).

Faults: the client's typed faults (protective stop, dropped connection, script error,
timeout) propagate with the action's index and object name filled in; :meth:`stop`
sends ``stop program`` and switches the cup off, on any state. What the run loop's
recovery needs (:mod:`app.run.recovery`): :meth:`retreat` (cup off, straight up to the
approach height), :meth:`unlock_protective_stop` (dashboard), :meth:`reconnect` (one
attempt) and :meth:`controller_state` (robot mode and program state as reported).

The frames come from a :class:`~robot.interface.CameraSource` (``camera``): the pose it is
stamped with is the forward kinematics of the reported joints and the flange-camera
transform (the hand-eye calibration). Without a source, :meth:`capture` raises a fault.
:func:`create` builds the backend of ``--robot ur5e``: the configuration's ``ur5e``
settings and a :class:`~robot.realsense.RealSenseCamera`.
"""
from __future__ import annotations

import time

import numpy as np

from perception.frame import Frame
from planning.actions import Action
from planning.arm.kinematics import fk, ik, tool_yaw
from planning.arm.mounts import T_flange_camera, T_flange_tool
from planning.arm.phases import plan_action
from planning.case import Case
from planning.cell_layout import OBSERVE_CAMERA_HEIGHT
from planning.cost import RobotTimeModel, trapezoid_time
from planning.errors import BadInputError
from planning.geometry import wrap_angle
from robot.cell_poses import home_pose, observe_height_of, observe_pose
from robot.errors import ConnectionLostError, RobotFault
from robot.interface import CameraSource, ExecutionResult
from robot.ur.dashboard import DashboardClient
from robot.ur.envelope import SafetyEnvelope, check_program
from robot.ur.primary import ROBOT_MODE_NAMES, ROBOT_MODE_RUNNING
from robot.ur.primary_client import PrimaryClient
from robot.ur.script import SuctionIO, action_program, movej_joints, urscript_pose
from robot.ur.settings import UR5eSettings

#: Joint speed (rad/s) and acceleration (rad/s^2) of :meth:`UR5eRobot.reach`.
MOVEJ_SPEED = 1.05
MOVEJ_ACCEL = 1.4
#: Largest difference (m, and rotation-matrix entries) of a pose counted as reached.
AT_POSE_TOL = 1e-6
#: Largest joint difference (rad) counted as reached: the joints a program sends are
#: rounded to ``POSE_DECIMALS`` (1e-6 rad), which moves the tool by about a micrometre.
AT_JOINTS_TOL = 1e-5


class UR5eRobot:
    """A UR5e cell reached over sockets.

    Args:
        case: the case (object names for faults, the workspace for the observe pose).
        settings: controller address, ports, suction output, timeouts.
        camera: the wrist camera source, or ``None`` (then :meth:`capture` raises).
        time_model: home pose, table height and the speeds of the phase plans.
        T_flange_tcp: ``(4, 4)`` suction-cup tip in the flange frame (m).
        T_flange_cam: ``(4, 4)`` camera in the flange frame (the hand-eye calibration the
            application read from ``ur5e.calibration``); ``None``: the nominal mount.
        envelope: the limits every program is checked against before it is sent
            (:mod:`robot.ur.envelope`); ``None``: the defaults.
    """

    name = "ur5e"
    #: Height (m) of the camera above the table at the observe pose (the configuration's
    #: ``cell.observe_height``; :func:`create` sets it).
    observe_height = OBSERVE_CAMERA_HEIGHT

    def __init__(self, case: Case, *, settings: UR5eSettings = UR5eSettings(),
                 camera: CameraSource | None = None, time_model: RobotTimeModel | None = None,
                 T_flange_tcp: np.ndarray | None = None, T_flange_cam: np.ndarray | None = None,
                 envelope: SafetyEnvelope | None = None):
        if not settings.host:
            raise BadInputError("no controller address: set ur5e.host in the configuration "
                                "(--config)", source="--robot ur5e", field="ur5e.host")
        self.case = case
        self.settings = settings
        self.camera = camera
        self.time_model = time_model if time_model is not None else RobotTimeModel()
        self.T_flange_tcp = T_flange_tool() if T_flange_tcp is None else np.asarray(T_flange_tcp)
        self.T_flange_cam = T_flange_camera() if T_flange_cam is None else np.asarray(T_flange_cam)
        self.suction = SuctionIO(settings.suction_pin, settings.suction_tool_output)
        self.envelope = envelope if envelope is not None else SafetyEnvelope()
        self.primary: PrimaryClient | None = None
        self._actions = 0
        self._programs = 0
        self._frames = 0

    # ----------------------------------------------------------------- life cycle
    def connect(self) -> None:
        """Connect to the primary port and make sure the arm is powered and running."""
        if self.primary is not None:
            return
        s = self.settings
        self.primary = PrimaryClient(s.host, s.primary_port, s.connect_timeout_s).connect()
        mode = self.primary.state.robot_mode
        if mode is not None and (not mode.power_on or mode.robot_mode != ROBOT_MODE_RUNNING):
            with DashboardClient(s.host, s.dashboard_port, s.connect_timeout_s) as dash:
                dash.command("power on")
                dash.command("brake release")

    def close(self) -> None:
        """Close the controller connection and the camera (idempotent)."""
        if self.primary is not None:
            self.primary.close()
            self.primary = None
        close_camera = getattr(self.camera, "close", None)
        if close_camera is not None:
            close_camera()

    def stop(self) -> None:
        """Stop the running program and switch the cup off (safe on any state)."""
        if self.primary is None or not self.primary.connected:
            return
        try:
            self.primary.send_script("stop program")
            self.primary.send_script(self.suction.command(False))
        except ConnectionLostError:
            pass

    def reconnect(self) -> None:
        """Close the primary connection and open it again (one attempt; powers the arm on
        and releases the brakes when it is not running, as :meth:`connect`). Raises
        :class:`~robot.errors.ConnectionLostError` when the controller is unreachable."""
        if self.primary is not None:
            self.primary.close()
            self.primary = None
        self.connect()

    def controller_state(self) -> dict:
        """The robot mode and program state the controller reports now: ``robot_mode``
        (a name), ``power_on``, ``protective_stopped``, ``program_running``."""

        self.connect()
        mode = self.primary.state.robot_mode
        if mode is None:
            return {"robot_mode": None}
        return {"robot_mode": ROBOT_MODE_NAMES.get(mode.robot_mode, str(mode.robot_mode)),
                "power_on": bool(mode.power_on),
                "protective_stopped": bool(mode.protective_stopped),
                "program_running": bool(mode.program_running)}

    def retreat(self) -> float:
        """After a fault: stop the program and switch the cup off, then move the cup
        straight up (``movel``) to the approach height above the table, so that the next
        transit starts clear of the objects; wall seconds (0 when already that high)."""
        self.stop()
        m = self.time_model
        T = fk(self.joints()) @ self.T_flange_tcp
        z_above = m.table_z + m.approach_height
        rise = z_above - float(T[2, 3])
        if rise <= 1e-6:
            return 0.0
        T_goal = T.copy()
        T_goal[2, 3] = z_above
        seconds = max(trapezoid_time(rise, m.tool_speed, m.tool_accel), 1e-3)
        tcp = urscript_pose(self.T_flange_tcp)
        return self._run(lambda name: f"def {name}():\n  set_tcp({tcp})\n"
                         f"  movel({urscript_pose(T_goal)}, t={seconds:.3f})\nend\n", "retreat")

    def unlock_protective_stop(self) -> None:
        """:meth:`recover_protective_stop` (the name :mod:`app.run.recovery` calls)."""
        self.recover_protective_stop()

    def recover_protective_stop(self) -> None:
        """Unlock a protective stop through the dashboard (the controller refuses during
        its first 5 s; the fault's cause must have been inspected)."""
        s = self.settings
        with DashboardClient(s.host, s.dashboard_port, s.connect_timeout_s) as dash:
            dash.command("unlock protective stop")
        if self.primary is not None and self.primary.connected:
            # the state that shows the stop released also flushes what the controller said
            # while stopped (a refused script's C210 error must not fail the next program)
            self.primary.wait_for_state(
                lambda st: st.robot_mode is not None and not st.robot_mode.protective_stopped,
                s.connect_timeout_s)

    # ----------------------------------------------------------------- poses
    def joints(self) -> np.ndarray:
        """``(6,)`` the reported joint angles (rad)."""
        self.connect()
        joints = self.primary.state.joints
        if joints is None:
            raise RobotFault("the controller has sent no joint state yet")
        return joints.q_actual.copy()

    def flange_pose(self) -> np.ndarray:
        """``(4, 4)`` the flange pose from the reported joints (base frame)."""
        return fk(self.joints())

    def _camera_source(self) -> CameraSource:
        if self.camera is None:
            raise RobotFault("no camera source is configured for this UR5e")
        return self.camera

    def capture_here(self) -> Frame:
        """A frame from the camera source at the arm's current pose."""
        camera = self._camera_source()
        self._frames += 1
        return camera.capture(self.camera_pose(), timestamp=time.time(),
                              name=f"frame_{self._frames:04d}")

    def camera_pose(self) -> np.ndarray:
        """``(4, 4)`` the camera pose from the reported joints (base frame)."""
        return fk(self.joints()) @ self.T_flange_cam

    def observe_pose(self) -> np.ndarray:
        """``(4, 4)`` cup-tip pose that puts the camera the observe height above the
        workspace centre, looking down (as in the simulator, for this mount)."""
        return observe_pose(self.case.workspace, self.time_model, self.T_flange_tcp,
                            self.T_flange_cam, self.observe_height)

    # ----------------------------------------------------------------- motions
    def _checked(self, text: str) -> float:
        """Check the program ``text`` against :attr:`envelope` from the reported joints
        and the time model's table; its nominal seconds at full speed.

        Raises:
            EnvelopeViolation: it leaves the envelope or cannot be checked.
        """
        return check_program(text, self.envelope, self.joints(), self.time_model.table_z)

    def _run(self, text_for, label: str) -> float:
        """Run one program (``text_for(name)`` gives its text) once it passed the
        envelope check (a violation raises :class:`~robot.errors.EnvelopeViolation` and
        sends nothing); wall seconds. The finish deadline follows the program's nominal
        duration and the speed slider."""
        self.connect()
        name = f"remp_{label}_{self._programs}"
        self._programs += 1
        text = text_for(name)
        expected_s = self._checked(text)
        report = self.primary.run_program(name, text, self.settings.start_timeout_s,
                                          self.settings.program_timeout_s, expected_s=expected_s)
        return report.wall_s

    def move_tool(self, T_goal: np.ndarray) -> float:
        """A joint-space transit (``movej`` to joints) of the cup tip to ``T_goal``
        ``(4, 4)`` (base frame): on the reported joints' IK branch, timed by the
        time model's joint speeds as in the simulator; wall seconds, 0 when the tool is
        there already (within ``AT_POSE_TOL``)."""
        q_now = self.joints()
        T_now = fk(q_now) @ self.T_flange_tcp
        if np.max(np.abs(T_now[:3, :] - T_goal[:3, :])) < AT_POSE_TOL:
            return 0.0
        turn = wrap_angle(tool_yaw(T_goal) - tool_yaw(T_now))
        q_goal = ik(T_goal, q_now, T_flange_tool=self.T_flange_tcp, keep_branch=True,
                    yaw_turn=turn)
        if np.max(np.abs(q_goal - q_now)) < AT_JOINTS_TOL:
            return 0.0
        seconds = self.time_model.joint_time(float(np.max(np.abs(q_goal - q_now))))
        tcp = urscript_pose(self.T_flange_tcp)
        return self._run(lambda name: f"def {name}():\n  set_tcp({tcp})\n"
                         f"  {movej_joints(q_goal, seconds)}\nend\n", "move")

    def reach(self, T_goal: np.ndarray) -> float:
        """A joint-space motion (``movej`` to the pose, the controller's IK) of the cup tip
        to ``T_goal`` ``(4, 4)``, any orientation; wall seconds."""
        tcp = urscript_pose(self.T_flange_tcp)
        return self._run(lambda name: f"def {name}():\n  set_tcp({tcp})\n"
                         f"  movej({urscript_pose(T_goal)}, a={MOVEJ_ACCEL}, v={MOVEJ_SPEED})\n"
                         f"end\n", "reach")

    def home(self) -> float:
        """Move to the time model's home pose for the workspace; wall seconds."""
        return self.move_tool(home_pose(self.time_model, self.case.workspace))

    def capture(self) -> Frame:
        """Move to the observe pose and grab a frame from the camera source."""
        self._camera_source()  # before moving
        self.stop()
        self.move_tool(self.observe_pose())
        return self.capture_here()

    def execute(self, action: Action) -> ExecutionResult:
        """Carry out one pick-n-place or push as one URScript program."""
        if not 0 <= action.obj < self.case.n:
            raise BadInputError(f"action names object {action.obj}; the case has {self.case.n}",
                                source=self.case.name, field="obj")
        index = self._actions
        self._actions += 1
        phases = plan_action(action, self.case, self.time_model)
        t0 = self._clock()
        try:
            self.home()
            q_home = self.joints()
            home_yaw = self.time_model.home_yaw_for(self.case.workspace)
            seconds = self._run(lambda name: action_program(name, phases, self.T_flange_tcp,
                                                            self.suction, q_home, home_yaw),
                                "action")
        except RobotFault as fault:
            fault.action_index = index
            fault.obj = self.case.objects[action.obj].name
            fault.robot_time_s = self._clock() - t0
            fault.args = (fault.one_line(),)
            raise
        return ExecutionResult(action=action, robot_time_s=seconds, poses_after=None,
                               phases=tuple((p.name, p.seconds) for p in phases))


    def _clock(self) -> float:
        """The clock robot time is read from (s): wall time on a real cell."""
        return time.monotonic()


def create(case: Case, *, gui: bool = False, seed: int = 0,
           time_model: RobotTimeModel | None = None, config=None, start=None,
           camera_mount: np.ndarray | None = None) -> UR5eRobot:
    """The ``--robot ur5e`` backend (registry factory): ``config.ur5e`` settings (the
    defaults without a configuration), the first RealSense found, and ``camera_mount``
    ``(4, 4)`` (the calibrated camera-in-flange transform; ``None``: the nominal one).
    ``gui`` and ``seed`` mean nothing on hardware; ``start`` (placing objects) is refused."""
    from robot.realsense import RealSenseCamera

    if start is not None:
        raise BadInputError("the real cell cannot place objects; arrange them by hand",
                            source="--robot ur5e")
    settings = config.ur5e if config is not None else UR5eSettings()
    robot = UR5eRobot(case, settings=settings, camera=RealSenseCamera(), time_model=time_model,
                      T_flange_cam=camera_mount, envelope=getattr(config, "safety", None))
    robot.observe_height = observe_height_of(config)
    return robot
