"""``UR5eRobot``: a real UR5e behind the :class:`robot.interface.Robot` API, over plain
sockets (the primary interface for URScript and state, the dashboard for power and
protective-stop recovery; no RTDE).

Each action becomes one URScript program (:func:`robot.ur.script.action_program`) built
from the same timed phase plan the simulator executes, so the real arm moves through the
same tool waypoints with the same durations; the program's name carries the action's
index (``remp_action_<k>``) and the call returns when the controller reports it stopped.
Robot time is wall-clock here (the controller's speed slider stretches it).

Bring-up (:meth:`UR5eRobot.connect`, the first time): through the dashboard and before
the primary port is opened (a controller in Local mode drops primary connections), the
software version (PolyScope ``MIN_POLYSCOPE`` or later), Remote Control, the safety
status and the robot mode are checked; each refusal is a
:class:`~planning.errors.BadInputError` (exit 2) that says what to do on the pendant.
The arm is powered on and its brakes released only when the backend was created with
``power_on`` (``--power-on``), each step waiting for its robot mode; a reconnect never
does either. Before the first program a ``confirm`` callback (the application's prompt)
is shown the controller, the workspace, the speed and the first move, which leaves the
current pose straight up (to the approach height) before the joint move. Every program
runs at ``ur5e.speed_fraction`` of its speeds (:func:`robot.ur.script.scale_motions`).

The tool is the configuration's (``tool``, :class:`planning.arm.tool.Tool`, passed as
``tool``): every program starts with its ``set_tcp`` and, when its mass is configured,
the payload (``set_target_payload`` on PolyScope 5.10 and later, ``set_payload`` before;
the tool plus the held object while an object of known mass is held). The envelope check
is given the same TCP and exactly these payloads (:meth:`UR5eRobot.allowed_payloads`):
a program that sets another TCP or payload is refused before it is sent.

Vacuum sensing (``ur5e.vacuum_input``, :class:`~robot.ur.settings.VacuumInput`): without
an input an action is one program, and a missed seal or a dropped object is found only
by the next observation. With one, the action's program is split at the seal and at the
release (:func:`robot.ur.script.action_programs`) and the input is read from the
primary interface's robot state (the masterboard data's digital-input word, tool inputs
at bits 16-17, :func:`robot.ur.primary.input_bit`) between the programs: before the
first, with the cup off, it must not report a seal (else a
:class:`~planning.errors.BadInputError` naming ``ur5e.vacuum_input``: wrong pin or
level); after the seal program (the cup switched on, the seal phase's wait) it must
report one within ``vacuum_settle_s`` wall seconds, else a
:class:`~robot.errors.SuctionMissError` (``detected_by: vacuum_input``, phase
``suction_on``) with the cup at the seal, before anything is lifted; during the carry
(lift, transfer, place, or the drag) every robot state is watched, and a state without
the seal stops the program (``stop program``) and raises
:class:`~robot.errors.ObjectDroppedError` naming the phase (the carry's segment nearest
to the cup) and the cup tip's position in that state (``at_xyz``, m); the last state of
the carry is checked too. The release program follows. The faults carry
``detected_by``, ``phase`` and ``at_xyz``, which the run's fault event records.

Faults: the client's typed faults (protective stop, dropped connection, script error,
timeout) propagate with the action's index and object name filled in; :meth:`stop`
sends ``stop program`` and switches the cup off, on any state. What the run loop's
recovery needs (:mod:`app.run.recovery`): :meth:`retreat` (cup off, straight up to the
approach height), :meth:`unlock_protective_stop` (dashboard), :meth:`reconnect` (one
attempt), :meth:`controller_state` (robot mode and program state as reported) and
:meth:`cup_state`. After a protective stop the suction output is left as it was
(:attr:`UR5eRobot.keep_vacuum`): :meth:`stop` and :meth:`retreat` do not switch a cup
that may hold an object off, so nothing is dropped where the arm stopped.

The frames come from a :class:`~robot.interface.CameraSource` (``camera``): the pose it is
stamped with is the forward kinematics of the reported joints and the flange-camera
transform (the hand-eye calibration), expressed in the **table frame**: the base frame
shifted along z to the table (``robot_time.table_z``; x, y and yaw unchanged, the same
frame when the table is at z = 0), since perception measures heights from z = 0. The
first frame is checked against the configured table: the table plane it shows must pass
within ``TABLE_HEIGHT_TOL`` of ``table_z`` at the workspace centre (else a
:class:`~planning.errors.BadInputError` naming ``robot_time.table_z``, before any
action). Without a source, :meth:`capture` raises a fault.
:func:`create` builds the backend of ``--robot ur5e``: the configuration's ``ur5e``
settings and a :class:`~robot.realsense.RealSenseCamera`.
"""
from __future__ import annotations

import dataclasses
import time
from typing import Callable

import numpy as np

from perception.frame import Frame
from planning.actions import Action
from planning.arm.kinematics import fk, ik, tool_yaw
from planning.arm.mounts import T_flange_camera
from planning.arm.phases import plan_action, tip_lines
from planning.arm.tool import Tool
from planning.case import Case
from planning.cell_layout import OBSERVE_CAMERA_HEIGHT
from planning.cost import RobotTimeModel, trapezoid_time
from planning.errors import BadInputError
from planning.geometry import wrap_angle
from robot.cell_poses import home_pose, observe_height_of, observe_pose
from robot.errors import (ConnectionLostError, ObjectDroppedError, ProtectiveStopError,
                          RobotFault, SuctionMissError)
from robot.interface import CameraSource, ExecutionResult
from robot.ur.dashboard import DashboardClient
from robot.ur.envelope import SafetyEnvelope, check_program
from robot.ur.primary import ROBOT_MODE_NAMES, TOOL_OUTPUT_BIT
from robot.ur.primary_client import PrimaryClient
from robot.ur.script import (ProgramPart, SuctionIO, action_program, action_programs,
                             movej_joints, payload_function, payload_statement, scale_motions,
                             urscript_pose)
from robot.ur.settings import UR5eSettings

#: Joint speed (rad/s) and acceleration (rad/s^2) of :meth:`UR5eRobot.reach`.
MOVEJ_SPEED = 1.05
MOVEJ_ACCEL = 1.4
#: Largest difference (m, and rotation-matrix entries) of a pose counted as reached.
AT_POSE_TOL = 1e-6
#: Largest joint difference (rad) counted as reached: the joints a program sends are
#: rounded to ``POSE_DECIMALS`` (1e-6 rad), which moves the tool by about a micrometre.
AT_JOINTS_TOL = 1e-5
#: The oldest software accepted: PolyScope 5.6 answers ``is in remote control``.
MIN_POLYSCOPE = (5, 6)
#: Wall seconds between robot-mode queries while ``--power-on`` waits.
MODE_POLL_S = 0.05
#: Safety statuses a run may start in.
SAFE_STATUSES = ("NORMAL", "REDUCED")
#: What to do on the pendant for each safety status that refuses a run.
SAFETY_ADVICE = {
    "PROTECTIVE_STOP": "a protective stop is active: find and remove its cause, then unlock "
                       "it on the pendant",
    "SAFEGUARD_STOP": "a safeguard stop is active: clear the cell, close the guard and reset "
                      "it",
    "AUTOMATIC_MODE_SAFEGUARD_STOP": "an automatic-mode safeguard stop is active: clear the "
                                     "cell and reset it",
    "SYSTEM_EMERGENCY_STOP": "an emergency stop is engaged: release it and reset the robot "
                             "on the pendant",
    "ROBOT_EMERGENCY_STOP": "the pendant's emergency stop is engaged: release it and reset "
                            "the robot",
    "SYSTEM_THREE_POSITION_ENABLING_STOP": "the three-position enabling device stopped the "
                                           "arm: reset it on the pendant",
}
#: A joint speed (rad/s) below which the arm counts as still for a calibration capture
#: (:meth:`UR5eRobot.wait_until_still`), in ``STILL_STATES`` robot states in a row,
#: awaited for at most ``STILL_TIMEOUT_S`` wall seconds.
STILL_JOINT_SPEED = 0.002
STILL_STATES = 3
STILL_TIMEOUT_S = 5.0
#: Largest distance (m) of the perceived table plane from ``robot_time.table_z`` at the
#: workspace centre in the first frame.
TABLE_HEIGHT_TOL = 0.01
#: Pixel stride of the table check's point cloud.
TABLE_CHECK_STRIDE = 4
#: Robot modes ``--power-on`` brings to RUNNING.
POWERABLE_MODES = ("POWER_OFF", "POWER_ON", "IDLE")


class UR5eRobot:
    """A UR5e cell reached over sockets.

    Args:
        case: the case (object names for faults, the workspace for the observe pose).
        settings: controller address, ports, suction output, timeouts.
        camera: the wrist camera source, or ``None`` (then :meth:`capture` raises).
        time_model: home pose, table height and the speeds of the phase plans; it is
            made to time ``tool`` (:meth:`planning.cost.RobotTimeModel.for_tool`).
        T_flange_tcp: ``(4, 4)`` suction-cup tip in the flange frame (m); ``None``:
            ``tool``'s TCP.
        tool: the configured tool (TCP and payload; the configuration's ``tool``
            section); ``None``: the time model's (the nominal
            :data:`planning.arm.tool.DEFAULT_TOOL` by default).
        press: ``(depth m, speed m/s)`` of the seal's press (``suction.press_depth_m``,
            ``suction.press_speed_mps``; :func:`robot.ur.script.action_program`);
            ``None``: the cup stops at the seal height.
        T_flange_cam: ``(4, 4)`` camera in the flange frame (the hand-eye calibration the
            application read from ``ur5e.calibration``); ``None``: the nominal mount.
        envelope: the limits every program is checked against before it is sent
            (:mod:`robot.ur.envelope`); ``None``: the defaults.
        power_on: at the first connection, power the arm on and release its brakes when
            it is not running (``--power-on``); otherwise such an arm is refused.
        confirm: called once, before the first program, with the text describing the
            controller, the workspace, the speed and the first move; it raises to refuse
            (``None``: no confirmation).
    """

    name = "ur5e"
    #: A protective stop on this arm wants a person (:mod:`app.run.recovery`): the run
    #: ends unless the configuration allows unlocking it.
    protective_stops_want_a_person = True
    #: Height (m) of the camera above the table at the observe pose (the configuration's
    #: ``cell.observe_height``; :func:`create` sets it).
    observe_height = OBSERVE_CAMERA_HEIGHT
    #: wall seconds :meth:`wait_until_still` waits for the arm to come to rest
    still_timeout_s = STILL_TIMEOUT_S

    def __init__(self, case: Case, *, settings: UR5eSettings = UR5eSettings(),
                 camera: CameraSource | None = None, time_model: RobotTimeModel | None = None,
                 T_flange_tcp: np.ndarray | None = None, T_flange_cam: np.ndarray | None = None,
                 envelope: SafetyEnvelope | None = None, power_on: bool = False,
                 confirm: Callable[[str], None] | None = None, tool: Tool | None = None,
                 press: tuple[float, float] | None = None):
        if not settings.host:
            raise BadInputError("no controller address: set ur5e.host in the configuration "
                                "(--config)", source="--robot ur5e", field="ur5e.host")
        self.case = case
        self.settings = settings
        self.camera = camera
        # the time model times the tool this arm moves (the configured one: the same)
        self.time_model = (time_model if time_model is not None
                           else RobotTimeModel()).for_tool(tool)
        self.tool = self.time_model.tool
        self.press = press
        self.T_flange_tcp = self.tool.T_flange_tcp() if T_flange_tcp is None \
            else np.asarray(T_flange_tcp)
        #: ``(major, minor, bugfix)`` the dashboard reported at bring-up (``None`` before):
        #: it chooses ``set_target_payload`` or ``set_payload``
        self.polyscope_version: tuple[int, ...] | None = None
        #: mass (kg) of the object the cup may hold now (after a protective stop that
        #: left the cup on); ``None``: nothing, or a mass not known
        self._held_mass: float | None = None
        self._running_mass: float | None = None
        self.T_flange_cam = T_flange_camera() if T_flange_cam is None else np.asarray(T_flange_cam)
        self.suction = SuctionIO(settings.suction_pin, settings.suction_tool_output,
                                 settings.suction_on_value)
        #: the vacuum sensor's input (``ur5e.vacuum_input``), or ``None``: not sensed
        self.vacuum = settings.vacuum()
        self.envelope = envelope if envelope is not None else SafetyEnvelope()
        self.power_on = bool(power_on)
        self.confirm = confirm
        self.primary: PrimaryClient | None = None
        self._actions = 0
        self._programs = 0
        self._programs_sent = 0
        self._frames = 0
        #: the bring-up checks passed (:meth:`check_controller`), and the first motion
        #: (with its confirmation) is done
        self._brought_up = False
        self._moved = False
        #: the first frame's table plane was compared with the configured table height
        self._table_checked = False
        #: True after a protective stop that left the cup on (or in an unknown state):
        #: :meth:`stop` and :meth:`retreat` then leave the suction output alone
        self.keep_vacuum = False

    @property
    def programs_sent(self) -> int:
        """Programs that passed the envelope check and were sent to the controller."""
        return self._programs_sent

    # ----------------------------------------------------------------- life cycle
    def connect(self) -> None:
        """Connect to the primary port; the first time, after :meth:`check_controller`
        (the dashboard's checks, and power-on with ``power_on``). A refusal is a
        :class:`BadInputError` (exit 2) raised before the primary port is opened."""
        if self.primary is not None:
            return
        s = self.settings
        if not self._brought_up:
            self.check_controller()
            self._brought_up = True
        self.primary = PrimaryClient(s.host, s.primary_port, s.connect_timeout_s).connect()

    def _where(self) -> str:
        return f"controller {self.settings.host}:{self.settings.dashboard_port}"

    def check_controller(self) -> None:
        """Through the dashboard: the software version (PolyScope ``MIN_POLYSCOPE`` or
        later), Remote Control, the safety status (``SAFE_STATUSES``) and the robot mode
        (RUNNING; with ``power_on``, an arm in ``POWERABLE_MODES`` is powered on and its
        brakes released, each step awaited for ``power_on_timeout_s``).

        Raises:
            BadInputError: a refusal, saying what to do on the pendant.
            ConnectionLostError: no dashboard at the configured address.
            RobotFault: an unexpected reply, or a robot mode not reached in time.
        """
        s = self.settings
        where = self._where()
        with DashboardClient(s.host, s.dashboard_port, s.connect_timeout_s) as dash:
            version, text = dash.polyscope_version()
            self.polyscope_version = tuple(version)
            if version[:2] < MIN_POLYSCOPE:
                raise BadInputError(
                    f"the controller runs {text}; remp-app needs PolyScope "
                    f"{MIN_POLYSCOPE[0]}.{MIN_POLYSCOPE[1]} or later (it answers 'is in "
                    f"remote control'): update the controller's software", source=where,
                    field="PolyscopeVersion")
            if not dash.in_remote_control():
                raise BadInputError(
                    "the controller is not in remote control (Local mode drops every "
                    "program connection): on the pendant, enable it (Settings, System, "
                    "Remote Control) and switch to Remote with the icon at the top right, "
                    "then run again", source=where,
                    field="remote control")
            safety = dash.safety_status()
            if safety not in SAFE_STATUSES:
                advice = SAFETY_ADVICE.get(safety, "read the pendant's log, restart the "
                                           "safety system there and run again")
                raise BadInputError(f"safety status {safety}: {advice}", source=where,
                                    field="safetystatus")
            mode = dash.robot_mode()
            if mode == "RUNNING":
                return
            if mode not in POWERABLE_MODES:
                raise BadInputError(f"robot mode {mode}: the arm cannot run programs; bring "
                                    f"it to RUNNING on the pendant (initialise it)",
                                    source=where, field="robotmode")
            if not self.power_on:
                raise BadInputError(f"the arm is not running (robot mode {mode}): power it "
                                    f"on and release the brakes on the pendant, or run with "
                                    f"--power-on", source=where, field="robotmode")
            if mode == "POWER_OFF":
                dash.command("power on")
            self._wait_for_mode(dash, ("IDLE", "RUNNING"), "power on")
            dash.command("brake release")
            self._wait_for_mode(dash, ("RUNNING",), "brake release")

    def _wait_for_mode(self, dash: DashboardClient, modes: tuple[str, ...],
                       after: str) -> None:
        """Poll the robot mode every ``MODE_POLL_S`` until it is one of ``modes``, for at
        most ``power_on_timeout_s`` wall seconds (then a :class:`RobotFault`)."""
        deadline = time.monotonic() + self.settings.power_on_timeout_s
        while True:
            mode = dash.robot_mode()
            if mode in modes:
                return
            if time.monotonic() >= deadline:
                raise RobotFault(f"{self._where()}: robot mode {mode} "
                                 f"{self.settings.power_on_timeout_s:g} s after '{after}' "
                                 f"(ur5e.power_on_timeout_s); expected {' or '.join(modes)}")
            time.sleep(MODE_POLL_S)

    def close(self) -> None:
        """Close the controller connection and the camera (idempotent)."""
        if self.primary is not None:
            self.primary.close()
            self.primary = None
        close_camera = getattr(self.camera, "close", None)
        if close_camera is not None:
            close_camera()

    def stop(self) -> None:
        """Stop the running program and switch the cup off (safe on any state); after a
        protective stop that may have left an object on the cup (:attr:`keep_vacuum`)
        the cup stays on."""
        if self.primary is None or not self.primary.connected:
            return
        try:
            self.primary.send_script("stop program")
            if not self.keep_vacuum:
                self.primary.send_script(self.suction.command(False))
        except ConnectionLostError:
            pass

    def cup_state(self) -> str:
        """The suction output as the controller last reported it (masterboard data):
        ``"on"``, ``"off"`` or ``"unknown"`` (no connection or no output data)."""
        board = self.primary.state.masterboard if self.primary is not None else None
        if board is None:
            return "unknown"
        bit = self.suction.pin + (TOOL_OUTPUT_BIT if self.suction.tool else 0)
        level = bool((int(board.digital_outputs) >> bit) & 1)
        return "on" if level == self.suction.on_value else "off"

    def reconnect(self) -> None:
        """Close the primary connection and open it again (one attempt; no dashboard
        checks, no power-on or brake release: a reconnect moves nothing). Raises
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
        """After a fault: stop the program and switch the cup off (not after a protective
        stop that may have left an object on it: :attr:`keep_vacuum`), then move the cup
        straight up (``movel``) to the approach height above the table, so that the next
        transit starts clear of the objects; wall seconds (0 when already that high)."""
        self.stop()
        lift = self._lift()
        return 0.0 if lift is None else self._run(lift, "retreat")

    def _lift(self, T_now: np.ndarray | None = None):
        """The program (``text_for(name)``) moving the cup straight up from ``T_now``
        ``(4, 4)`` (default: the reported pose) to the approach height above the table,
        or ``None`` when it is that high already."""
        m = self.time_model
        T = fk(self.joints()) @ self.T_flange_tcp if T_now is None else T_now
        z_above = m.table_z + m.approach_height
        rise = z_above - float(T[2, 3])
        if rise <= 1e-6:
            return None
        T_goal = T.copy()
        T_goal[2, 3] = z_above
        seconds = max(trapezoid_time(rise, m.tool_speed, m.tool_accel), 1e-3)
        head = self._preamble(self._held_mass)
        return lambda name: (f"def {name}():\n{head}"
                             f"  movel({urscript_pose(T_goal)}, t={seconds:.3f})\nend\n")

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
        """A frame from the camera source at the arm's current pose, stamped in the table
        frame (module docstring); the first one is checked against the configured table
        height (:meth:`check_table_height`)."""
        camera = self._camera_source()
        self._frames += 1
        frame = camera.capture(self.camera_pose(), timestamp=time.time(),
                               name=f"frame_{self._frames:04d}")
        if not self._table_checked:
            self.check_table_height(frame)
            self._table_checked = True
        table_z = self.time_model.table_z
        if table_z == 0.0 or frame.T_base_camera is None:
            return frame
        T = np.array(frame.T_base_camera, dtype=float)
        T[2, 3] -= table_z
        return dataclasses.replace(frame, T_base_camera=T)

    def check_table_height(self, frame: Frame) -> None:
        """The table plane of ``frame`` (base-frame pose; seeded RANSAC on every
        ``TABLE_CHECK_STRIDE``-th pixel) must pass within ``TABLE_HEIGHT_TOL`` of the time
        model's ``table_z`` under the workspace centre; a frame without depth or without
        a plane is left to perception to report.

        Raises:
            BadInputError: the configured table height is wrong (or the camera mount).
        """
        from perception.errors import PerceptionError
        from perception.points import deproject
        from perception.table_plane import fit_table_plane

        if frame.T_base_camera is None:
            return
        try:
            points, _ = deproject(frame, stride=TABLE_CHECK_STRIDE)
            plane = fit_table_plane(points, seed=0)
        except PerceptionError:  # no depth, no plane: perception reports it
            return
        ws = self.case.workspace
        x, y = (ws.x_min + ws.x_max) / 2, (ws.y_min + ws.y_max) / 2
        z = -(plane.offset + plane.normal[0] * x + plane.normal[1] * y) / plane.normal[2]
        table_z = self.time_model.table_z
        if abs(z - table_z) > TABLE_HEIGHT_TOL:
            raise BadInputError(
                f"the table seen in the first frame lies at z {z:+.3f} m under the workspace "
                f"centre, {1000 * abs(z - table_z):.0f} mm from the configured {table_z:+.3f} m "
                f"(more than {1000 * TABLE_HEIGHT_TOL:.0f} mm): measure the table's height in "
                f"the base frame and set robot_time.table_z, or check the camera mount "
                f"(ur5e.calibration)", source=frame.name, field="robot_time.table_z")

    def camera_pose(self) -> np.ndarray:
        """``(4, 4)`` the camera pose from the reported joints (base frame)."""
        return fk(self.joints()) @ self.T_flange_cam

    def observe_pose(self) -> np.ndarray:
        """``(4, 4)`` cup-tip pose that puts the camera the observe height above the
        workspace centre, looking down (as in the simulator, for this mount)."""
        return observe_pose(self.case.workspace, self.time_model, self.T_flange_tcp,
                            self.T_flange_cam, self.observe_height)

    # ----------------------------------------------------------------- motions
    def _payload_line(self, held_mass: float | None) -> str:
        """The payload statement with an object of ``held_mass`` kg held (``None``:
        nothing held)."""
        return payload_statement(self.tool.payload(held_mass), self.polyscope_version)

    def _preamble(self, held_mass: float | None = None) -> str:
        """A program's first lines: ``set_tcp`` of the configured TCP and, when the tool's
        mass is configured, its payload (plus ``held_mass`` kg held)."""
        head = f"  set_tcp({urscript_pose(self.T_flange_tcp)})\n"
        if self.tool.sends_payload:
            head += f"  {self._payload_line(held_mass)}\n"
        return head

    def allowed_payloads(self) -> tuple | None:
        """The payloads the envelope admits: ``(statement, mass kg, cog m)`` of the tool
        alone and of the tool with each object of the case whose mass is known
        (:meth:`planning.arm.tool.Tool.payload`), in the statement this controller's
        PolyScope takes; ``None`` when no tool mass is configured (then every payload
        statement is refused)."""
        if not self.tool.sends_payload:
            return None
        fn = payload_function(self.polyscope_version)
        masses = [None] + sorted({o.mass for o in self.case.objects if o.mass})
        return tuple((fn, p.mass_kg, p.cog_m) for p in map(self.tool.payload, masses))

    def _checked(self, text: str) -> float:
        """Check the program ``text`` against :attr:`envelope` from the reported joints
        and the time model's table, with the configured TCP and the computed payloads
        (:meth:`allowed_payloads`); its nominal seconds at full speed.

        Raises:
            EnvelopeViolation: it leaves the envelope or cannot be checked.
        """
        return check_program(text, self.envelope, self.joints(), self.time_model.table_z,
                             tcp=self.T_flange_tcp, payloads=self.allowed_payloads())

    def _run(self, text_for, label: str, watch=None) -> float:
        """Run one program (``text_for(name)`` gives its text) once it passed the
        envelope check (a violation raises :class:`~robot.errors.EnvelopeViolation` and
        sends nothing); wall seconds. The finish deadline follows the program's nominal
        duration and the speed slider. ``watch``: as
        :meth:`~robot.ur.primary_client.PrimaryClient.run_program` takes it."""
        self.connect()
        name = f"remp_{label}_{self._programs}"
        self._programs += 1
        text = scale_motions(text_for(name), self.settings.speed_fraction)
        expected_s = self._checked(text)
        self._programs_sent += 1
        try:
            report = self.primary.run_program(name, text, self.settings.start_timeout_s,
                                              self.settings.program_timeout_s,
                                              expected_s=expected_s, watch=watch)
        except ProtectiveStopError as fault:
            # an object on the cup stays there: no switching off where the arm stopped
            fault.cup = self.cup_state()
            self.keep_vacuum = fault.cup != "off"
            self._held_mass = self._running_mass if self.keep_vacuum else None
            raise
        self._moved = True
        return report.wall_s

    def _first_motion(self, T_now: np.ndarray, T_goal: np.ndarray,
                      seconds: float | None) -> float:
        """Before the first program: the confirmation (:attr:`confirm`) and the lift
        straight up from ``T_now`` (:meth:`_lift`); wall seconds of the lift. The joint
        move of ``seconds`` (nominal, full speed; ``None``: timed by the controller) to
        ``T_goal`` follows."""
        lift = self._lift(T_now)
        if self.confirm is not None:
            self.confirm(self.first_motion_text(T_now, T_goal, seconds))
        self.confirm = None
        return 0.0 if lift is None else self._run(lift, "lift")

    def first_motion_text(self, T_now: np.ndarray, T_goal: np.ndarray,
                          seconds: float | None) -> str:
        """What the confirmation shows: the controller, the workspace and table, the
        speed and the first move from ``T_now`` to ``T_goal`` (``(4, 4)``, cup tip)."""
        s, m = self.settings, self.time_model
        ws = self.case.workspace
        slider = self.primary.speed_fraction() if self.primary is not None else None
        z_above = m.table_z + m.approach_height
        p0, p1 = T_now[:3, 3], T_goal[:3, 3]
        up = (f"straight up (movel) to z {z_above:.3f} m, then "
              if z_above - p0[2] > 1e-6 else "")
        return "\n".join([
            f"controller: {s.host} (primary port {s.primary_port}, dashboard "
            f"{s.dashboard_port})",
            f"workspace: x {ws.x_min:.3f} to {ws.x_max:.3f} m, y {ws.y_min:.3f} to "
            f"{ws.y_max:.3f} m, table at z {m.table_z:.3f} m (base frame)",
            f"speed: {100 * s.speed_fraction:.0f} % of the programmed speeds "
            f"(ur5e.speed_fraction); the pendant's slider reads "
            + (f"{100 * slider:.0f} %" if slider is not None else "unknown"),
            f"first move: the cup from ({p0[0]:.3f}, {p0[1]:.3f}, {p0[2]:.3f}) m: {up}a "
            f"joint move (movej) to ({p1[0]:.3f}, {p1[1]:.3f}, {p1[2]:.3f}) m"
            + ("" if seconds is None else f", {seconds / s.speed_fraction:.1f} s at this speed"),
        ])

    def move_tool(self, T_goal: np.ndarray) -> float:
        """A joint-space transit (``movej`` to joints) of the cup tip to ``T_goal``
        ``(4, 4)`` (base frame): on the reported joints' IK branch, timed by the
        time model's joint speeds as in the simulator; wall seconds, 0 when the tool is
        there already (within ``AT_POSE_TOL``). The first motion of the backend is
        preceded by the confirmation and a lift straight up (:meth:`_first_motion`)."""
        q_now = self.joints()
        T_now = fk(q_now) @ self.T_flange_tcp
        if np.max(np.abs(T_now[:3, :] - T_goal[:3, :])) < AT_POSE_TOL:
            return 0.0
        lifted = 0.0
        if not self._moved:
            q_goal = ik(T_goal, q_now, T_flange_tool=self.T_flange_tcp, keep_branch=True,
                        yaw_turn=wrap_angle(tool_yaw(T_goal) - tool_yaw(T_now)))
            lifted = self._first_motion(
                T_now, T_goal, self.time_model.joint_time(float(np.max(np.abs(q_goal - q_now)))))
            q_now = self.joints()
            T_now = fk(q_now) @ self.T_flange_tcp
        turn = wrap_angle(tool_yaw(T_goal) - tool_yaw(T_now))
        q_goal = ik(T_goal, q_now, T_flange_tool=self.T_flange_tcp, keep_branch=True,
                    yaw_turn=turn)
        if np.max(np.abs(q_goal - q_now)) < AT_JOINTS_TOL:
            return lifted
        seconds = self.time_model.joint_time(float(np.max(np.abs(q_goal - q_now))))
        head = self._preamble(self._held_mass)
        return lifted + self._run(lambda name: f"def {name}():\n{head}"
                                  f"  {movej_joints(q_goal, seconds)}\nend\n", "move")

    def reach(self, T_goal: np.ndarray) -> float:
        """A joint-space motion (``movej`` to joints, ``MOVEJ_SPEED``) of the cup tip to
        ``T_goal`` ``(4, 4)``, any orientation (the calibration views): the joints are
        solved here (:func:`planning.arm.kinematics.ik`, the solution closest to the
        reported joints), so the envelope checks the motion the controller makes; wall
        seconds (the first motion of the backend after its confirmation and lift,
        :meth:`_first_motion`). Raises :class:`~robot.errors.NoIKSolutionError` (nothing
        sent) when the pose is out of reach."""
        ik(T_goal, self.joints(), T_flange_tool=self.T_flange_tcp)  # out of reach: raises
        lifted = 0.0
        if not self._moved:
            T_now = fk(self.joints()) @ self.T_flange_tcp
            lifted = self._first_motion(T_now, T_goal, None)
        q_goal = ik(T_goal, self.joints(), T_flange_tool=self.T_flange_tcp)
        head = self._preamble(self._held_mass)
        joints = ", ".join(f"{v:.6f}" for v in q_goal)
        return lifted + self._run(lambda name: f"def {name}():\n{head}"
                                  f"  movej([{joints}], a={MOVEJ_ACCEL}, "
                                  f"v={MOVEJ_SPEED})\nend\n", "reach")

    def wait_until_still(self) -> float:
        """Wait until the arm is at rest: ``STILL_STATES`` robot states in a row whose
        reported joint speeds (``qd_actual``, primary interface) all lie below
        ``STILL_JOINT_SPEED``, for at most :attr:`still_timeout_s` wall seconds; returns
        the largest joint speed (rad/s) of the last of them.

        Raises:
            RobotFault: the arm did not come to rest in time (the fastest joint speed
                last reported in the message), or the connection closed.
        """
        self.connect()
        # only states received from now on count
        run = {"still": 0, "states": self.primary.states_received, "speed": float("inf")}

        def still(state) -> bool:
            count = self.primary.states_received
            if state.joints is None or count == run["states"]:
                return False
            run["states"] = count
            run["speed"] = float(np.max(np.abs(state.joints.qd_actual)))
            run["still"] = run["still"] + 1 if run["speed"] < STILL_JOINT_SPEED else 0
            return run["still"] >= STILL_STATES

        if not self.primary.wait_for_state(still, self.still_timeout_s):
            if not self.primary.connected:
                raise ConnectionLostError(f"{self._where()}: the connection closed while "
                                          f"waiting for the arm to come to rest")
            raise RobotFault(f"the arm did not come to rest within {self.still_timeout_s:g} s: "
                             f"a joint still moved at {run['speed']:.4f} rad/s (at rest: below "
                             f"{STILL_JOINT_SPEED} rad/s in {STILL_STATES} robot states in a row)")
        return run["speed"]

    def capture_still(self) -> tuple[Frame, np.ndarray]:
        """A frame from the camera source once the arm is at rest (:meth:`wait_until_still`),
        and the flange pose ``(4, 4)`` (base frame) it was taken at: the forward
        kinematics (:func:`planning.arm.kinematics.fk`, the model that stamps every
        run's frames) of the joints reported just before the capture; the frame is stamped
        with that flange pose and the mount :attr:`T_flange_cam`, base frame (not the
        table frame; no table check). The TCP pose the controller reports (the "tool
        vector") is not used. Raises :class:`RobotFault` when the joints moved during the
        capture (by more than ``AT_JOINTS_TOL``)."""
        camera = self._camera_source()
        self.wait_until_still()
        q = self.joints()
        T_flange = fk(q)
        self._frames += 1
        frame = camera.capture(T_flange @ self.T_flange_cam, timestamp=time.time(),
                               name=f"frame_{self._frames:04d}")
        moved = float(np.max(np.abs(self.joints() - q)))
        if moved > AT_JOINTS_TOL:
            raise RobotFault(f"the arm moved {moved:.2e} rad during a still capture")
        return frame, T_flange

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
        """Carry out one pick-n-place or push as one URScript program, or, with a vacuum
        input (``ur5e.vacuum_input``), as three (:meth:`_run_sensed`)."""
        if not 0 <= action.obj < self.case.n:
            raise BadInputError(f"action names object {action.obj}; the case has {self.case.n}",
                                source=self.case.name, field="obj")
        index = self._actions
        self._actions += 1
        # movel moves the cup tip straight: a drag held off its origin goes as short lines
        phases = tip_lines(plan_action(action, self.case, self.time_model))
        mass = self.case.objects[action.obj].mass
        payloads = (self._payload_line(None), self._payload_line(mass)) \
            if self.tool.sends_payload else None
        t0 = self._clock()
        try:
            self.home()
            q_home = self.joints()
            home_yaw = self.time_model.home_yaw_for(self.case.workspace)
            self._running_mass = mass
            try:
                if self.vacuum is not None:
                    seconds = self._run_sensed(action_programs(
                        phases, self.T_flange_tcp, self.suction, q_home, home_yaw, payloads,
                        self.press))
                else:
                    seconds = self._run(lambda name: action_program(
                        name, phases, self.T_flange_tcp, self.suction, q_home, home_yaw,
                        payloads, self.press), "action")
            finally:
                self._running_mass = None
        except RobotFault as fault:
            fault.action_index = index
            fault.obj = self.case.objects[action.obj].name
            fault.robot_time_s = self._clock() - t0
            fault.args = (fault.one_line(),)
            raise
        return ExecutionResult(action=action, robot_time_s=seconds, poses_after=None,
                               phases=tuple((p.name, p.seconds) for p in phases))


    # ----------------------------------------------------------------- vacuum sensing
    def _run_sensed(self, parts: list[ProgramPart]) -> float:
        """An action as its three programs (:func:`robot.ur.script.action_programs`)
        with the vacuum input read between them (module docstring); seconds.

        Raises:
            BadInputError: the input reports a seal before the cup is switched on.
            SuctionMissError: no seal within ``vacuum_settle_s`` of the seal program's
                end; the object was not lifted.
            ObjectDroppedError: the seal lost during the carry (the program stopped).
        """
        seal, carry, rest = parts
        self._check_vacuum_idle()
        seconds = self._run(seal.text, seal.label)
        self._await_seal(seal)
        seconds += self._run(carry.text, carry.label, watch=self._seal_watch(carry))
        lost = self._seal_watch(carry)(self.primary.state)
        if lost is not None:  # the last state of the carry
            raise lost
        return seconds + self._run(rest.text, rest.label)

    def _inputs(self, state) -> int | None:
        """The digital-input word of ``state``'s masterboard data (``None``: none)."""
        board = state.masterboard if state is not None else None
        return None if board is None else int(board.digital_inputs)

    def _check_vacuum_idle(self) -> None:
        """Before an action with the cup off, the vacuum input must not report a seal
        (a wrong input number or active level would pass every check)."""
        self.connect()
        words = self._inputs(self.primary.state)
        if words is None:
            raise RobotFault("the controller reports no masterboard data: the vacuum input "
                             "(ur5e.vacuum_input) cannot be read")
        if self.cup_state() == "off" and self.vacuum.sealed(words):
            raise BadInputError(
                f"the vacuum input ({self.vacuum.describe()}) reports a seal with the cup "
                f"off: check the sensor's wiring, ur5e.vacuum_input, ur5e.vacuum_input_tool "
                f"and ur5e.vacuum_active_level", source=self._where(),
                field="ur5e.vacuum_input")

    def _tool_xyz(self, state) -> list[float] | None:
        """The cup tip's position (m, base frame) in ``state``'s joints."""
        if state is None or state.joints is None:
            return None
        return [round(float(v), 4) for v in (fk(state.joints.q_actual) @ self.T_flange_tcp)[:3, 3]]

    def _await_seal(self, seal: ProgramPart) -> None:
        """Wait up to ``vacuum_settle_s`` for a robot state whose vacuum input reports the
        seal; else :class:`SuctionMissError` (the arm is still at the seal)."""
        settle = self.settings.vacuum_settle_s
        if self.primary.wait_for_state(
                lambda st: (w := self._inputs(st)) is not None and self.vacuum.sealed(w),
                settle):
            return
        if not self.primary.connected:
            raise ConnectionLostError("the connection closed while the vacuum input was read")
        fault = SuctionMissError(
            f"the vacuum input ({self.vacuum.describe()}) reported no seal within "
            f"{settle:g} s (ur5e.vacuum_settle_s) of the {seal.phases[-1]} phase: the cup "
            f"did not seal, the object was not lifted")
        fault.detected_by, fault.phase = "vacuum_input", seal.phases[-1]
        fault.at_xyz = self._tool_xyz(self.primary.state)
        raise fault

    def _seal_watch(self, carry: ProgramPart):
        """The watch of the carry's program: a robot state whose vacuum input reports no
        seal is an :class:`ObjectDroppedError` naming the phase and where the cup was."""
        def watch(state):
            words = self._inputs(state)
            if words is None or self.vacuum.sealed(words):
                return None
            xyz = self._tool_xyz(state)
            phase = carry.phase_at(xyz) if xyz is not None else carry.phases[0]
            where = "" if xyz is None else f", the cup at ({xyz[0]:.3f}, {xyz[1]:.3f}, " \
                                           f"{xyz[2]:.3f}) m"
            fault = ObjectDroppedError(
                f"the vacuum input ({self.vacuum.describe()}) lost the seal during the "
                f"{phase}{where}: the object fell from the cup (the program was stopped)")
            fault.detected_by, fault.phase, fault.at_xyz = "vacuum_input", phase, xyz
            return fault
        return watch

    def _clock(self) -> float:
        """The clock robot time is read from (s): wall time on a real cell."""
        return time.monotonic()


def press_of(config) -> tuple[float, float] | None:
    """``(depth m, speed m/s)`` of the configuration's ``suction`` section, or ``None``
    when it sets no press depth (or there is no configuration)."""
    model = getattr(config, "suction", None)
    if model is None or not model.press_depth_m > 0.0:
        return None
    return float(model.press_depth_m), float(model.press_speed_mps)


def create(case: Case, *, gui: bool = False, seed: int = 0,
           time_model: RobotTimeModel | None = None, config=None, start=None,
           camera_mount: np.ndarray | None = None, power_on: bool = False,
           confirm: Callable[[str], None] | None = None, tool: Tool | None = None) -> UR5eRobot:
    """The ``--robot ur5e`` backend (registry factory): ``config.ur5e`` settings (the
    defaults without a configuration), the RealSense of ``config.camera``
    (:class:`~robot.realsense.CameraSettings`; the first device found by default), and ``camera_mount``
    ``(4, 4)`` (the calibrated camera-in-flange transform; ``None``: the nominal one);
    ``power_on``, ``confirm`` and ``tool`` (the configuration's ``tool`` section, which
    the application passes) as :class:`UR5eRobot` takes them.
    ``gui`` and ``seed`` mean nothing on hardware; ``start`` (placing objects) is refused."""
    from robot.realsense import CameraSettings, RealSenseCamera

    if start is not None:
        raise BadInputError("the real cell cannot place objects; arrange them by hand",
                            source="--robot ur5e")
    settings = config.ur5e if config is not None else UR5eSettings()
    camera = RealSenseCamera.from_settings(getattr(config, "camera", None) or CameraSettings())
    robot = UR5eRobot(case, settings=settings, camera=camera, time_model=time_model,
                      T_flange_cam=camera_mount, envelope=getattr(config, "safety", None),
                      power_on=power_on, confirm=confirm, tool=tool,
                      press=press_of(config))
    robot.observe_height = observe_height_of(config)
    return robot
