"""``SimRobot``: the PyBullet mirror of the cell behind the :class:`robot.interface.Robot` API.

The backend owns its physics client (a ``BulletClient``; DIRECT by default, GUI on
request); nothing is global. Physics: fixed step ``PHYSICS_DT`` s, fixed solver
iterations, deterministic pair ordering, so two runs of the same plan produce the same
poses and the same times. The arm moves kinematically (every physics step the joints are
set from the analytic IK of the next tool pose of a timed straight-line path,
:mod:`planning.arm.tool_motion`); held objects follow through the suction constraint and slide on
the table under real contact and friction.

Times: ``robot_time_s`` of an action is the sum of the robot-time model's phase durations
(:meth:`planning.cost.RobotTimeModel.phases`), which the motions follow step by step;
``sim_time_s`` is the physics clock (includes settling and the moves between home and
the observe pose, which are also summed in ``overhead_time_s``).

Poses: ``home`` is the time model's home for the workspace (every action starts and ends
there); the observe pose (:meth:`SimRobot.observe_pose`) puts the wrist camera the
configured observe height above the workspace centre (:mod:`robot.cell_poses`).
``capture()`` moves there first, ``execute()`` moves back home first; both moves, and an
action's approach and return, are joint-space transits (joint interpolation on a
trapezoidal profile, :mod:`planning.arm.transit`), the other segments straight tool lines.

Injected faults (:meth:`SimRobot.inject`, ``remp-app run --inject``), armed for the next
action: ``suction_miss`` (the cup does not seal: :class:`~robot.errors.SuctionMissError`
at the seal), ``drop`` (the vacuum constraint is released mid-transfer, at a seeded
point of the transfer where the object falls on free table, or mid-drag, where it stays
put: :class:`~robot.errors.ObjectDroppedError`), ``nudge`` (after the action an object
is displaced by a seeded random SE(2) offset, :func:`robot.fault_models.nudged_pose`;
the action itself succeeds). :meth:`SimRobot.retreat` lifts the cup straight up after
a fault.
"""
from __future__ import annotations

from typing import Any

import numpy as np

from perception.frame import D455_848x480, Frame, Intrinsics
from planning.actions import Action
from planning.arm.kinematics import fk, ik, tool_down_pose, tool_yaw
from planning.arm.mounts import T_flange_camera
from planning.arm.phases import ATTACH, MOVE, RELEASE, PhasePlan, plan_action
from planning.arm.tool import Tool
from planning.arm.tool_motion import ToolWaypoint, segment_samples, trapezoid_progress
from planning.arm.transit import home_seed
from planning.case import PICK_PLACE, Case
from planning.cost import RobotTimeModel, trapezoid_time
from planning.errors import BadInputError
from planning.geometry import wrap_angle
from robot.cell_poses import home_pose, observe_height_of, observe_pose
from robot.errors import (ObjectDroppedError, ObjectLeftWorkspaceError, RobotFault,
                          SuctionMissError, UnexpectedCollisionError)
from robot.fault_models import free_to_drop, nudged_pose
from robot.interface import ExecutionResult
from robot.sim.arm import Arm
from robot.sim.camera import WristCamera
from robot.sim.depth_camera_noise import DepthCameraNoise
from robot.sim.scene import Scene
from robot.sim.suction import Suction
from robot.sim.textured_quad import add_textured_quad
from robot.suction_model import SuctionModel

#: Physics time step (s) and solver iterations.
PHYSICS_DT = 1.0 / 240.0
SOLVER_ITERATIONS = 50
GRAVITY = -9.81
#: Seconds of physics run after loading the objects, so they rest on the table.
SETTLE_S = 0.25
#: Penetration (m) between the arm / the carried object and another object tolerated
#: before an :class:`UnexpectedCollisionError` (the default ``margin``).
PENETRATION_TOL = 0.002
#: Contact normal force (N) between the arm / the carried object and another object
#: counted as a collision even without penetration (a shove).
CONTACT_FORCE_TOL = 2.0
#: An object not acted on that moves more than this (m, or ``DISTURB_YAW_TOL`` rad) during
#: an action was hit: :class:`UnexpectedCollisionError`. Checked every
#: ``DISTURB_CHECK_STEPS`` physics steps.
DISTURB_TOL = 0.002
DISTURB_YAW_TOL = np.radians(1.0)
DISTURB_CHECK_STEPS = 8
#: An object whose origin leaves the workspace by more than this (m), or sinks this far
#: below the table top, raises :class:`ObjectLeftWorkspaceError`.
WORKSPACE_TOL = 0.01
#: Largest joint change (rad) allowed between two physics steps (no IK branch flips).
MAX_JOINT_STEP = 0.25
#: A motion ends when every joint is within this (rad) of its last command ...
SETTLE_TOL = 1e-4
#: ... or after this long (s) of servoing at it.
SETTLE_MAX_S = 2.0
#: Fault kinds :meth:`SimRobot.inject` accepts.
INJECTABLE = ("suction_miss", "drop", "nudge")
#: Range of the share of a transfer or drag (by time) after which an injected drop
#: happens (drawn per drop), and the physics seconds a dropped or nudged object settles.
DROP_SHARE = (0.2, 0.8)
DROP_SETTLE_S = 0.5
#: A transfer is checked for a free spot to drop on every this many physics steps.
DROP_CHECK_STEPS = 8
#: Stream of the camera noise's seed sequences (``[seed, stream, frame]``), apart from
#: the fault injections' streams.
CAMERA_NOISE_STREAM = 455


class SimRobot:
    """A simulated UR5e + suction cup + wrist D455 on a table with ``case``'s objects.

    Args:
        case: the :class:`~planning.case.Case` whose objects populate the table.
        gui: open PyBullet's GUI instead of DIRECT.
        seed: seed of the backend's random generator (the simulation itself uses no
            randomness; kept for noise models and the registry's common options).
        start: ``(n, 3)`` initial object poses; the case's start when ``None``.
        time_model: the robot-time model; ``RobotTimeModel()`` when ``None``.
        margin: penetration tolerance (m) of the collision check.
        intrinsics: camera intrinsics (D455 at 848x480 by default).
        config: the app's configuration (its ``cell.observe_height``), or ``None``.
        camera_noise: the wrist camera's noise model
            (:class:`~robot.sim.depth_camera_noise.DepthCameraNoise`, seeded by ``seed``
            and the frame's number; its mount error is drawn once per robot); ``None``:
            the ideal camera (what the app's ``--camera ideal`` gives).
        tool: the configured suction tool (:class:`~planning.arm.tool.Tool`, the
            configuration's ``tool`` section, passed by the application): the cup link
            reaches its TCP, the IK solves for it and the time model times it
            (:meth:`planning.cost.RobotTimeModel.for_tool`); ``None``: the time model's
            (the nominal tool by default).
    """

    name = "sim"
    injectable = INJECTABLE

    def __init__(self, case: Case, *, gui: bool = False, seed: int = 0, start=None,
                 time_model: RobotTimeModel | None = None, margin: float = PENETRATION_TOL,
                 intrinsics: Intrinsics = D455_848x480, config: Any = None,
                 camera_noise: DepthCameraNoise | None = None, tool: Tool | None = None):
        self.case = case
        self.gui = bool(gui)
        self.seed = int(seed)
        self.rng = np.random.default_rng(seed)
        self.start = np.array(case.start if start is None else start, dtype=float)
        if self.start.shape != (case.n, 3):
            raise BadInputError(f"start poses must be ({case.n}, 3), got {self.start.shape}",
                                source=case.name, field="start")
        # the time model times the tool this arm carries (the configured one: the same)
        self.time_model = (time_model if time_model is not None
                           else RobotTimeModel()).for_tool(tool)
        self.margin = float(margin)
        self.intrinsics = intrinsics
        self.config = config
        #: the gripper's seal and force model (the configuration's ``suction`` section)
        self.suction_model = getattr(config, "suction", None) or SuctionModel()
        self.camera_noise = camera_noise if camera_noise is not None else DepthCameraNoise(
            model="ideal")
        #: ``(4, 4)`` where the camera really is in its nominal mount's frame
        self.camera_mount_error = self.camera_noise.mount_error(
            np.random.default_rng(np.random.SeedSequence([self.seed, CAMERA_NOISE_STREAM])))
        self.client = None
        self.scene: Scene | None = None
        self.arm: Arm | None = None
        self.suction: Suction | None = None
        self.camera: WristCamera | None = None
        self.total_robot_time_s = 0.0
        self.overhead_time_s = 0.0
        #: the largest joint lag (rad) behind a commanded configuration so far
        self.max_joint_lag = 0.0
        self._commanded = np.zeros(6)
        self._steps = 0
        self._actions = 0
        self._frames = 0
        #: the configured suction tool (TCP and payload; the configuration's ``tool``)
        self.tool = self.time_model.tool
        self._T_tool = self.tool.T_flange_tcp()
        self._home_q: np.ndarray | None = None
        self._before: np.ndarray | None = None
        self._last_wp: ToolWaypoint | None = None
        self._observe_q: np.ndarray | None = None
        self._quads: list = []
        #: the fault armed for the next action: ``(kind, generator)`` or ``None``
        self._armed: tuple[str, np.random.Generator] | None = None
        #: the fault of the action being executed, and the drop's share of its phase
        self._fault_now: tuple[str, np.random.Generator] | None = None
        self._drop_share = 0.0

    # -- life cycle -----------------------------------------------------------------
    @property
    def sim_time_s(self) -> float:
        """Physics time (s) since :meth:`connect`."""
        return self._steps * PHYSICS_DT

    @property
    def connected(self) -> bool:
        return self.client is not None

    def connect(self) -> None:
        """Start the physics client and build the cell (idempotent)."""
        if self.client is not None:
            return
        import pybullet
        from pybullet_utils import bullet_client

        self._pb = pybullet
        self.client = bullet_client.BulletClient(
            connection_mode=pybullet.GUI if self.gui else pybullet.DIRECT)
        p = self.client
        p.resetSimulation()
        p.setPhysicsEngineParameter(fixedTimeStep=PHYSICS_DT, numSolverIterations=SOLVER_ITERATIONS,
                                    numSubSteps=0, deterministicOverlappingPairs=1)
        p.setGravity(0, 0, GRAVITY)
        if self.gui:
            ws = self.case.workspace
            p.configureDebugVisualizer(p.COV_ENABLE_GUI, 0)
            p.resetDebugVisualizerCamera(1.3, 30.0, -45.0,
                                         [(ws.x_min + ws.x_max) / 2, (ws.y_min + ws.y_max) / 2, 0.0])
        self.scene = Scene(p, self.case, table_z=self.time_model.table_z)
        self.scene.set_poses(self.start)
        # the cup link is the configured cup, so its contacts are the real cup's
        self.arm = Arm(p, cup_radius=self.suction_model.cup_diameter_m / 2.0, tool=self.tool)
        self.suction = Suction(p, self.arm)
        self._cup_links = (self.arm.cup_link, self.arm.tool_link)
        self.camera = WristCamera(p, self.intrinsics)
        self._home_q = self._ik(self._home_pose(), home_seed(self.case.workspace),
                                keep_branch=True)
        self._observe_q = self._ik(self.observe_pose(), self._home_q, keep_branch=True,
                                   yaw_turn=0.0)
        self.arm.set_joints(self._home_q)
        self._commanded = self._home_q.copy()
        self._hold(SETTLE_S)

    def close(self) -> None:
        """Disconnect the physics client (idempotent)."""
        if self.client is not None:
            try:
                if self.scene is not None:
                    self.scene.close()
                self.client.disconnect()
            finally:
                self.client = None
                self.scene = self.arm = self.suction = self.camera = None

    def __enter__(self) -> "SimRobot":
        self.connect()
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def stop(self) -> None:
        """Release suction; the kinematic arm stops with the call (idempotent)."""
        if self.suction is not None:
            self.suction.release()

    # -- faults ----------------------------------------------------------------------
    def inject(self, kind: str, rng: np.random.Generator) -> None:
        """Arm the fault ``kind`` (one of ``INJECTABLE``) for the next :meth:`execute`;
        its random choices (where a drop happens, which object a nudge moves and how far)
        are drawn from ``rng``."""
        if kind not in INJECTABLE:
            raise ValueError(f"the simulator cannot inject {kind!r} (it can: "
                             f"{', '.join(INJECTABLE)})")
        self._armed = (kind, rng)

    def retreat(self) -> float:
        """After a fault: suction off, then the cup straight up to the approach height
        (a tool line at the time model's tool speed), so that the next transit starts clear
        of the objects; seconds (0 when already that high). Counted in ``overhead_time_s``."""
        self.connect()
        self.stop()
        m = self.time_model
        T = self.tool_pose()
        z_above = m.table_z + m.approach_height
        rise = z_above - float(T[2, 3])
        if rise <= 1e-6:
            return 0.0
        start = ToolWaypoint(T[:3, 3].copy(), tool_yaw(T))
        end = ToolWaypoint.at(float(T[0, 3]), float(T[1, 3]), z_above, start.yaw)
        seconds = trapezoid_time(rise, m.tool_speed, m.tool_accel)
        for sample in segment_samples(start, end, seconds, PHYSICS_DT,
                                      m.tool_speed / m.tool_accel):
            self._step_to(sample, check=False)
        self.overhead_time_s += seconds
        return seconds

    # -- poses, frames --------------------------------------------------------------
    def true_poses(self) -> np.ndarray:
        """``(n, 3)`` true object poses ``[x, y, yaw]`` in the base frame."""
        self.connect()
        return self.scene.poses()

    def tool_pose(self) -> np.ndarray:
        """``(4, 4)`` current cup-tip pose (FK of the current joints)."""
        self.connect()
        return fk(self.arm.q, T_flange_tool=self._T_tool)

    def camera_pose(self) -> np.ndarray:
        """``(4, 4)`` current ``T_base_camera`` (OpenCV camera frame)."""
        self.connect()
        return fk(self.arm.q) @ T_flange_camera()

    def observe_pose(self) -> np.ndarray:
        """``(4, 4)`` tool pose at which the camera is centred the observe height above
        the workspace centre, looking straight down at the home yaw."""
        return observe_pose(self.case.workspace, self.time_model, self._T_tool,
                            T_flange_camera(), observe_height_of(self.config))

    # -- calibration capability (robot.interface.CalibrationMotions) ---------------
    def flange_pose(self) -> np.ndarray:
        """``(4, 4)`` flange pose from the current joints (base frame)."""
        self.connect()
        return fk(self.arm.q)

    def reach(self, T_base_tool: np.ndarray) -> float:
        """Joint-space move (like URScript ``movej``) of the cup tip to ``T_base_tool``
        ``(4, 4)``, any orientation (the calibration views tilt the tool, which the
        tool-down straight motions cannot); trapezoidal in the joints at the time model's
        joint speed and acceleration; seconds. Raises
        :class:`~robot.errors.NoIKSolutionError` when it is out of reach."""
        self.connect()
        q1 = self._ik(T_base_tool, self.arm.q)
        seconds = self._joint_move(q1)
        self.overhead_time_s += seconds
        return seconds

    def _joint_move(self, q1: np.ndarray, seconds: float | None = None,
                    target: int | None = None, name: str | None = None,
                    check: bool = False) -> float:
        """Joint interpolation from the current joints to ``q1`` ``(6,)`` rad, rest to rest
        on a trapezoidal profile lasting ``seconds`` (the time model's joint time of the
        largest joint change when ``None``); contacts checked every step when ``check``.
        Returns the seconds."""
        m = self.time_model
        q0 = self.arm.q.copy()
        if seconds is None:
            seconds = m.joint_time(float(np.max(np.abs(q1 - q0))))
        seconds = max(float(seconds), PHYSICS_DT)
        steps = max(1, int(round(seconds / PHYSICS_DT)))
        progress = trapezoid_progress(np.arange(1, steps + 1) * (seconds / steps), seconds,
                                      m.joint_speed / m.joint_accel)
        start = self._steps
        for s in progress:
            self._servo(q0 + s * (q1 - q0), target, name, check)
        self._settle(q1, target, name, check)
        return (self._steps - start) * PHYSICS_DT

    def capture_here(self) -> Frame:
        """A frame from where the arm is now (no move to the observe pose)."""
        self.connect()
        return self._capture_frame()

    def capture_still(self) -> tuple[Frame, np.ndarray]:
        """:meth:`capture_here` and :meth:`flange_pose` (a simulated arm stops dead at the
        end of each motion)."""
        return self.capture_here(), self.flange_pose()

    def true_camera_mount(self) -> np.ndarray:
        """``(4, 4)`` where the camera really is in the flange frame: the nominal mount and
        the camera model's fixed mount error (identity for the ideal camera)."""
        return T_flange_camera() @ self.camera_mount_error

    def _capture_frame(self) -> Frame:
        """The camera's frame from where it is: rendered from the mount's true pose, noisy
        as ``camera_noise`` says, reporting the nominal ``camera_pose()``."""
        self._frames += 1
        return self.camera_noise.capture(self.camera, self.camera_pose(),
                                         self.camera_mount_error,
                                         [self.seed, CAMERA_NOISE_STREAM], self._frames,
                                         timestamp=self.sim_time_s,
                                         name=f"frame_{self._frames:04d}")

    def add_textured_quad(self, image: np.ndarray, px_per_m: float,
                          origin_px: tuple[float, float], T_base_quad: np.ndarray) -> None:
        """Lay a flat picture (e.g. a printed calibration board) in the cell, render only
        (:func:`robot.sim.textured_quad.add_textured_quad` gives the arguments' meaning)."""

        self.connect()
        self._quads.append(add_textured_quad(self.client, image, px_per_m, origin_px,
                                             T_base_quad))

    def home(self) -> float:
        """Move to the home pose (where every action starts and ends, the time model's
        ``home``); returns the motion's duration (s), 0 when already there."""
        self.connect()
        self.stop()
        return self._move_tool(self._home_pose(), self._home_q)

    def capture(self) -> Frame:
        """An RGB-D frame from the observe pose (:meth:`observe_pose`), moving there first."""
        self.connect()
        self.stop()
        self._move_tool(self.observe_pose(), self._observe_q)
        return self._capture_frame()

    def _move_tool(self, T_goal: np.ndarray, q_goal: np.ndarray) -> float:
        """Joint-space transit to joints ``q_goal`` (the pose ``T_goal``), timed by the
        time model's joint speeds; its duration (s), 0 when already there. Counted in
        ``overhead_time_s``."""
        if np.allclose(self.arm.q, q_goal, atol=1e-9):
            return 0.0
        seconds = self._joint_move(np.asarray(q_goal, dtype=float))
        self._step()
        self.overhead_time_s += seconds
        return seconds

    # -- execution ------------------------------------------------------------------
    def execute(self, action: Action) -> ExecutionResult:
        """Carry out one pick-n-place or push; raises a :class:`RobotFault` on failure."""
        self.connect()
        if not 0 <= action.obj < self.case.n:
            raise BadInputError(f"action names object {action.obj}; the case has {self.case.n}",
                                source=self.case.name, field="obj")
        index = self._actions
        self._actions += 1
        name = self.case.objects[action.obj].name
        self._fault_now, self._armed = self._armed, None
        if self._fault_now is not None and self._fault_now[0] == "drop":
            self._drop_share = float(self._fault_now[1].uniform(*DROP_SHARE))
        self.home()
        self._before = self.scene.poses()
        steps_at_start = self._steps
        # home() left the arm exactly at the home joints, tool at the home yaw
        ws = self.case.workspace
        self._last_wp = ToolWaypoint(self.time_model.home_for(ws), self.time_model.home_yaw_for(ws))
        self._cup_collides_with(action.obj, False)
        try:
            phases = plan_action(action, self.case, self.time_model)
            self._check_reach(phases)
            for phase in phases:
                self._run_phase(phase, action, name)
            self._check_disturbed(action.obj)
            self._check_workspace()
        except RobotFault as fault:
            self.stop()
            fault.robot_time_s = (self._steps - steps_at_start) * PHYSICS_DT
            if fault.action_index is None:
                fault.action_index = index
            if fault.obj is None:
                fault.obj = name
            fault.args = (fault.one_line(),)
            raise
        finally:
            self._cup_collides_with(action.obj, True)
            fault_now, self._fault_now = self._fault_now, None
        landed = self.scene.poses()  # before a nudge: the action's own result
        injected = self._nudge(fault_now[1]) if fault_now and fault_now[0] == "nudge" else None
        timing = tuple((n, float(s)) for n, s in self.time_model.phases(action, self.case))
        # what the joint control took (the phases' model seconds, plus any lag and rounding)
        robot_time = (self._steps - steps_at_start) * PHYSICS_DT
        self.total_robot_time_s += robot_time
        return ExecutionResult(action=action, robot_time_s=robot_time, poses_after=landed,
                               phases=timing, injected=injected)

    def _nudge(self, rng: np.random.Generator) -> dict:
        """Displace one object (:func:`robot.fault_models.nudged_pose`) and let it
        settle; what was done, for the run's events."""
        poses = self.scene.poses()
        hit = nudged_pose(self.case, poses, rng)
        if hit is None:
            return {"kind": "nudge", "skipped": "no free pose within the nudge's range"}
        i, pose = hit
        self.scene.set_pose(i, pose)
        self._hold(DROP_SETTLE_S)
        return {"kind": "nudge", "object": self.case.objects[i].name,
                "from": [float(v) for v in poses[i]], "to": [float(v) for v in pose]}

    # -- internals ------------------------------------------------------------------
    def _home_pose(self) -> np.ndarray:
        return home_pose(self.time_model, self.case.workspace)

    def _ik(self, T_tool: np.ndarray, seed, max_step: float | None = None,
            keep_branch: bool = False, yaw_turn: float | None = None) -> np.ndarray:
        return ik(T_tool, seed, T_flange_tool=self._T_tool, max_joint_step=max_step,
                  keep_branch=keep_branch, yaw_turn=yaw_turn)

    def _check_reach(self, phases: list[PhasePlan]) -> None:
        """Every waypoint of the action must have an IK solution (checked before moving)."""
        q = self.arm.q
        for phase in phases:
            for seg in phase.segments:
                q = self._ik(tool_down_pose(*seg.end.xyz, seg.end.yaw), q)

    def _step(self) -> None:
        self.client.stepSimulation()
        self._steps += 1

    def _hold(self, seconds: float) -> None:
        for _ in range(max(0, int(round(seconds / PHYSICS_DT)))):
            self.arm.set_joints(self.arm.q)
            self._step()

    def _step_to(self, wp: ToolWaypoint, target: int | None = None, name: str | None = None,
                 check: bool = True) -> None:
        q = self._ik(tool_down_pose(*wp.xyz, wp.yaw), self._commanded, MAX_JOINT_STEP)
        self._servo(q, target, name, check)

    def _servo(self, q_cmd: np.ndarray, target: int | None = None, name: str | None = None,
               check: bool = False) -> None:
        """One physics step of velocity-limited joint control towards ``q_cmd`` ``(6,)``
        rad (:meth:`Arm.servo`); contacts checked after it when ``check``."""
        q_cmd = np.asarray(q_cmd, dtype=float).copy()
        lag = self.arm.servo(q_cmd, PHYSICS_DT)  # raises on a joint limit: keep the last
        self._commanded = q_cmd
        self.max_joint_lag = max(self.max_joint_lag, float(np.max(np.abs(lag))))
        self._step()
        if check:
            self._check_contacts(target, name)
            if self._steps % DISTURB_CHECK_STEPS == 0 and target is not None:
                self._check_disturbed(self._target_index(target), name)

    def _settle(self, q_cmd: np.ndarray, target: int | None = None, name: str | None = None,
                check: bool = False) -> None:
        """Servo at ``q_cmd`` until the joints are within ``SETTLE_TOL`` of it (the steps
        a motion commanded faster than the arm follows takes beyond its plan); at most
        ``SETTLE_MAX_S`` s, then the arm is where it got."""
        for _ in range(int(round(SETTLE_MAX_S / PHYSICS_DT))):
            if float(np.max(np.abs(np.asarray(q_cmd) - self.arm.q))) <= SETTLE_TOL:
                return
            self._servo(q_cmd, target, name, check)

    def _run_phase(self, phase: PhasePlan, action: Action, name: str) -> None:
        held = self.suction.held is not None
        target = self.scene.objects[action.obj].body
        if phase.kind == MOVE:
            # start from the previous phase's planned (unwrapped) yaw, so that a wrist turn
            # goes the way the plan says (the first phase starts at home)
            phase_start = self._steps
            wp = self._last_wp
            for seg in phase.segments:
                if seg.joint:
                    q1 = self._ik(tool_down_pose(*seg.end.xyz, seg.end.yaw), self._commanded,
                                  keep_branch=True, yaw_turn=seg.end.yaw - wp.yaw)
                    self._joint_move(q1, seg.seconds, target, name, check=True)
                else:
                    for sample in segment_samples(wp, seg.end, seg.seconds, PHYSICS_DT,
                                                  seg.t_acc, seg.pivot):
                        self._step_to(sample, target, name)
                        self._maybe_drop(phase, action, name, phase_start)
                wp = seg.end
            self._settle(self._commanded, target, name, check=True)
            self._last_wp = wp
            if phase.name == "transfer":
                self._maybe_drop(phase, action, name, phase_start, at_end=True)
            if held:
                self.suction.check(name)
        elif phase.kind == ATTACH:
            if self._fault_now is not None and self._fault_now[0] == "suction_miss":
                self._hold(phase.seconds)
                raise SuctionMissError("the cup did not seal (no vacuum)", obj=name)
            problem = self._seal_problem(action.obj)
            if problem is not None:
                self._hold(phase.seconds)
                fault = SuctionMissError(f"the cup did not seal: {problem}", obj=name)
                fault.cause = "geometry"
                fault.landed_xy = self._cup_axis_xy(action.obj)
                raise fault
            self.suction.attach(self.scene.objects[action.obj].body, name)
            self._hold(phase.seconds)
            self.suction.check(name)
            if action.kind == PICK_PLACE:
                self._check_lift(action.obj, name)
        elif phase.kind == RELEASE:
            half = phase.seconds / 2.0
            self._hold(half)
            self.suction.check(name)
            self.suction.release()
            self._hold(phase.seconds - half)

    def _cup_axis_xy(self, i: int) -> tuple[float, float]:
        """Where the cup's axis meets object ``i``: ``(x, y)`` (m) in the object's true frame."""
        T_obj = self.scene.object_transform(i)
        axis = np.linalg.inv(T_obj) @ np.append(self.tool_pose()[:3, 3], 1.0)
        return float(axis[0]), float(axis[1])

    def _seal_problem(self, i: int) -> str | None:
        """Why the cup cannot seal on object ``i`` where it is (its axis off the flat top,
        or the top tilted; :meth:`SuctionModel.seal_problem`), or ``None``."""
        return self.suction_model.seal_problem(self.case.objects[i], self._cup_axis_xy(i),
                                               float(np.degrees(self.scene.tilt(i))))

    def _check_lift(self, i: int, name: str) -> None:
        """Raise :class:`SuctionMissError` when the sealed cup cannot lift object ``i``:
        by the forces where the case gives its mass (:mod:`robot.suction_model`), by the
        case's primitives (a push-only object is too heavy) where it does not."""
        spec = self.case.objects[i]
        mass = spec.mass if spec.mass is not None else self.scene.objects[i].mass
        model = self.suction_model
        accel = self.time_model.tool_accel
        if spec.mass is None and spec.can_pick:
            return
        if spec.mass is None:
            fault = SuctionMissError(f"too heavy to lift ({mass:.2f} kg, push-only)", obj=name)
        elif not model.can_lift(mass, accel):
            fault = SuctionMissError(
                f"too heavy to lift: {mass:.2f} kg needs {model.lift_load_n(mass, accel):.1f} N "
                f"(safety factor {model.safety_factor:g}), the cup holds "
                f"{model.holding_force_n:.1f} N", obj=name)
        else:
            return
        fault.cause = "too_heavy"
        raise fault

    def _maybe_drop(self, phase: PhasePlan, action: Action, name: str, phase_start: int,
                    at_end: bool = False) -> None:
        """An injected drop: once the drawn share of the transfer or drag has passed, break
        the seal (a transfer waits for a spot where the object falls on free table, at
        the latest its end, above the goal), let the object settle and raise
        :class:`ObjectDroppedError`."""
        if (self._fault_now is None or self._fault_now[0] != "drop"
                or phase.name not in ("transfer", "drag") or self.suction.held is None):
            return
        elapsed = (self._steps - phase_start) * PHYSICS_DT
        if not at_end and elapsed < self._drop_share * phase.seconds:
            return
        if phase.name == "transfer" and not at_end:
            if (self._steps - phase_start) % DROP_CHECK_STEPS:
                return
            poses = self.scene.poses()
            if not free_to_drop(self.case, poses, action.obj, poses[action.obj]):
                return
        self.suction.release()
        self._hold(DROP_SETTLE_S)
        where = "during the transfer" if phase.name == "transfer" else "during the drag"
        raise ObjectDroppedError(f"the seal broke {where}: the object fell from the cup",
                                 obj=name)

    def _check_contacts(self, target: int | None, held_name: str | None) -> None:
        """Raise :class:`UnexpectedCollisionError` on a contact of any link of the arm
        (its meshes, the camera housing, the cup) with the table or an object, or of the
        held object with another object (penetration beyond ``margin`` or a force beyond
        ``CONTACT_FORCE_TOL``); the error names the link and what it hit. The cup
        touching the action's own object is expected."""
        p = self.client
        objects = self.scene.objects
        held = self.suction.held
        for c in p.getContactPoints(bodyA=self.arm.body):
            other = c[2]
            if other == target and c[3] in self._cup_links:
                continue
            if other == self.scene.table and c[3] in self.arm.mount_links:
                continue  # the arm's base stands on the table
            if c[8] < -self.margin or c[9] > CONTACT_FORCE_TOL:
                who = "table" if other == self.scene.table else next(
                    (o.name for o in objects if o.body == other), f"body {other}")
                link = self.arm.link_names.get(c[3], f"link {c[3]}")
                what = "the table" if who == "table" else f"'{who}'"
                raise UnexpectedCollisionError(
                    f"the arm's {link} hit {what} (penetration {-c[8] * 1000:.1f} mm, "
                    f"force {c[9]:.1f} N)", obj=held_name, link=link, hit=who)
        if held is None:
            return
        for c in p.getContactPoints(bodyA=held):
            other = c[2]
            if other in (self.scene.table, self.arm.body):
                continue
            if c[8] < -self.margin or c[9] > CONTACT_FORCE_TOL:
                who = next((o.name for o in objects if o.body == other), f"body {other}")
                raise UnexpectedCollisionError(
                    f"the carried object hit '{who}' (penetration {-c[8] * 1000:.1f} mm, "
                    f"force {c[9]:.1f} N)", obj=held_name, hit=who)

    def _cup_collides_with(self, i: int, enable: bool) -> None:
        """Switch contacts between the suction cup and object ``i`` (the cup's seal is
        compliant: it must not shove the object it grips)."""
        body = self.scene.objects[i].body
        for link in self._cup_links:
            for obj_link in range(-1, self.client.getNumJoints(body)):
                self.client.setCollisionFilterPair(self.arm.body, body, link, obj_link, int(enable))

    def _target_index(self, body: int) -> int:
        return self.scene.bodies.index(body)

    def _check_disturbed(self, acted: int, name: str | None = None) -> None:
        """Raise :class:`UnexpectedCollisionError` when an object other than ``acted`` moved
        more than ``DISTURB_TOL`` / ``DISTURB_YAW_TOL`` since the action began."""
        now = self.scene.poses()
        d_xy = np.hypot(*(now[:, :2] - self._before[:, :2]).T)
        d_yaw = np.abs(wrap_angle(now[:, 2] - self._before[:, 2]))
        for k in np.flatnonzero((d_xy > DISTURB_TOL) | (d_yaw > DISTURB_YAW_TOL)):
            if k != acted:
                raise UnexpectedCollisionError(
                    f"'{self.scene.objects[k].name}' was knocked {d_xy[k] * 1000:.1f} mm, "
                    f"{np.degrees(d_yaw[k]):.1f} deg", obj=name)

    def _check_workspace(self) -> None:
        ws = self.case.workspace
        poses = self.scene.poses()
        for i, o in enumerate(self.scene.objects):
            x, y = poses[i, :2]
            z = self.scene.object_transform(i)[2, 3]
            out = (x < ws.x_min - WORKSPACE_TOL or x > ws.x_max + WORKSPACE_TOL
                   or y < ws.y_min - WORKSPACE_TOL or y > ws.y_max + WORKSPACE_TOL)
            if out or z < self.scene.table_z - WORKSPACE_TOL:
                raise ObjectLeftWorkspaceError(
                    f"object '{o.name}' ended at ({x:.3f}, {y:.3f}, {z:.3f}) m, outside the workspace",
                    obj=o.name)
