"""A kinematic world behind the loopback controller, so that ``--robot ur5e-loopback``
runs the whole percept-plan-act loop over real sockets without hardware.

:class:`LoopbackWorld` holds the case's object poses. The loopback controller reports two
things to it: the suction output switching (:meth:`LoopbackWorld.on_suction`) and every
completed motion (:meth:`LoopbackWorld.on_motion`, with the new cup-tip pose). Suction on
with the cup on an object's grasp surface (its footprint contains the tip, within
``SEAL_HEIGHT_TOL`` of :attr:`~planning.case.ObjectSpec.grasp_height`: the top face, or a
bowl's inside bottom) attaches that object; while attached it follows the tip
rigidly in SE(2) (pick-n-place and push alike: no physics, no contacts, no slipping);
suction off leaves it where it is. The cup is switched by the configured output
(``ur5e.suction_pin``, ``suction_tool_output``, ``suction_on_value``); with a vacuum
sensor (``ur5e.vacuum_input``, :class:`~robot.ur.settings.VacuumInput`) the world drives
that digital input (:meth:`LoopbackWorld.digital_inputs`) at its active level while an
object is sealed on the cup, and at the other level otherwise, as a vacuum switch does.
:class:`WorldCamera` renders those poses with the
simulator's wrist camera (PyBullet, its own DIRECT client), so perception sees what the
programs did.

Injected faults (:meth:`LoopbackUR5e.inject`, ``remp-app run --inject``), armed for the
next action: ``protective_stop`` and ``disconnect`` are the controller's own (a
protective stop whose report names no contact, or every client connection closed), triggered after a seeded 1 to 3
statements of the action's program, before the cup switches on (so no object is left
hanging: this world has no gravity); ``suction_miss`` makes the world ignore the next
suction-on (with a vacuum input the driver finds it before the lift, a
:class:`~robot.errors.SuctionMissError`; without one the program finishes and the
observation after it shows the object where it was); ``drop`` breaks the seal during the
next motion that carries the object sideways (the transfer, or a drag segment): the
object lands at a seeded share (``DROP_SHARE``) of that motion, the first share from there
where it lies on free table (:func:`robot.fault_models.free_to_drop`; at the latest the
motion's end), and the vacuum input goes off (with an input the driver stops the program
there, a :class:`~robot.errors.ObjectDroppedError`; without one the action finishes
and the next observation finds the object off its pose); ``nudge`` displaces an object
after the action (:func:`robot.fault_models.nudged_pose`).

The camera renders from the true mount, ``fk(controller joints) @ T_flange_camera_nominal
@ T_offset`` (``loopback.camera_mount_offset``; identity by default) whatever mount the
backend stamps its frames with (the nominal one, or the calibration of
``ur5e.calibration``), so ``remp-app calibrate --robot ur5e-loopback`` has a mount to
find; it lays the calibration board on the table (:meth:`LoopbackUR5e.add_textured_quad`).

:func:`create` is the registry's factory: a started controller with a world, and a
:class:`~robot.ur.backend.UR5eRobot` connected to it through its ports.
"""
from __future__ import annotations

import dataclasses
import threading
from typing import Callable

import numpy as np
import shapely

from perception.frame import Frame
from planning.arm.kinematics import fk, tool_yaw
from planning.arm.mounts import T_flange_camera
from planning.arm.phases import SEAL_GAP
from planning.case import Case
from planning.cost import RobotTimeModel
from planning.errors import BadInputError
from planning.geometry import wrap_angle
from robot.cell_poses import observe_height_of
from robot.fault_models import free_to_drop, nudged_pose
from robot.interface import ExecutionResult
from robot.ur.backend import UR5eRobot, press_of
from robot.ur.envelope import SafetyEnvelope
from robot.ur.loopback import LoopbackController, LoopbackSettings
from robot.ur.settings import UR5eSettings, VacuumInput

#: How far (m) the cup tip may be from an object's grasp surface and still seal on it.
SEAL_HEIGHT_TOL = 0.01


class LoopbackWorld:
    """Object poses ``(n, 3)`` moved by the suction cup (see the module docstring).

    Args:
        case: the objects (footprints, heights).
        start: initial poses ``(n, 3)``; the case's start when ``None``.
        table_z: the table's height (m) in the base frame.
        suction_pin: the digital output that switches the cup.
        press_depth: how far (m) below the grasp surface a pressed cup's tip may be and
            still seal (``suction.press_depth_m``), beyond ``SEAL_HEIGHT_TOL``.
        suction_tool: the output is a tool output (else a standard one).
        suction_on_value: the output's level that builds vacuum.
        vacuum: the vacuum sensor's input the world drives, or ``None`` (no sensor).
    """

    def __init__(self, case: Case, start=None, table_z: float = 0.0, suction_pin: int = 0,
                 press_depth: float = 0.0, suction_tool: bool = True,
                 suction_on_value: bool = True, vacuum: VacuumInput | None = None):
        self.case = case
        self.press_depth = float(press_depth)
        self.poses = np.array(case.start if start is None else start, dtype=float)
        self.table_z = float(table_z)
        self.suction_pin = int(suction_pin)
        self.suction_tool = bool(suction_tool)
        self.suction_on_value = bool(suction_on_value)
        self.vacuum = vacuum
        self.held: int | None = None
        self._grasp: tuple[np.ndarray, np.ndarray] | None = None
        #: the cup tip's last known ``(x, y, yaw)`` (m, rad), where a motion starts
        self._tip: np.ndarray | None = None
        self._lock = threading.Lock()
        #: an injected ``suction_miss``: the next suction-on seals on nothing
        self.refuse_next_seal = False
        #: an injected ``drop``: the share of the next sideways carrying motion at which
        #: the seal breaks (``None``: none armed), and what happened (``None``: nothing)
        self.drop_share: float | None = None
        self.dropped: dict | None = None

    def true_poses(self) -> np.ndarray:
        with self._lock:
            return self.poses.copy()

    def digital_inputs(self) -> int:
        """The digital-input word the controller reports (masterboard layout,
        :attr:`~robot.ur.settings.VacuumInput.bit`): the vacuum input at its active level
        while an object is sealed on the cup; 0 without a sensor."""
        if self.vacuum is None:
            return 0
        with self._lock:
            level = self.vacuum.active_level if self.held is not None \
                else not self.vacuum.active_level
        return (1 << self.vacuum.bit) if level else 0

    def on_suction(self, pin: int, value: bool, T_base_tcp: np.ndarray,
                   tool: bool = True) -> None:
        """The digital output ``pin`` (a tool output when ``tool``) switched to ``value``;
        attach or release at the cup tip when it is the suction output."""
        if pin != self.suction_pin or tool != self.suction_tool:
            return
        on = value == self.suction_on_value
        with self._lock:
            self._tip = np.array([*T_base_tcp[:2, 3], tool_yaw(T_base_tcp)])
            if not on:
                self.held, self._grasp = None, None
                return
            if self.refuse_next_seal:
                self.refuse_next_seal = False
                return
            tip = T_base_tcp[:3, 3]
            for i, spec in enumerate(self.case.objects):
                top = self.table_z + spec.grasp_height + SEAL_GAP
                # a pressed cup (its lip compressed) seals down to press_depth below
                if -SEAL_HEIGHT_TOL - SEAL_GAP - self.press_depth <= tip[2] - top \
                        <= SEAL_HEIGHT_TOL and shapely.contains_xy(
                        spec.footprint(self.poses[i]), tip[0], tip[1]):
                    tcp = np.array([tip[0], tip[1], tool_yaw(T_base_tcp)])
                    self.held, self._grasp = i, (tcp, self.poses[i].copy())
                    return

    def on_motion(self, T_base_tcp: np.ndarray) -> None:
        """A motion ended with the cup tip at ``T_base_tcp``; a held object follows (or,
        with a ``drop`` armed and the motion carrying it sideways, falls on the way)."""
        tip = np.array([*T_base_tcp[:2, 3], tool_yaw(T_base_tcp)])
        with self._lock:
            start, self._tip = self._tip, tip
            if self.held is None:
                return
            if self.drop_share is not None and start is not None and \
                    float(np.hypot(*(tip[:2] - start[:2]))) > DROP_MIN_TRAVEL:
                self._drop_on_the_way(start, tip)
                return
            self.poses[self.held] = self._held_pose(tip)

    def _held_pose(self, tip: np.ndarray) -> np.ndarray:
        """The held object's pose ``(3,)`` with the cup tip at ``tip`` ``(x, y, yaw)``."""
        tcp0, pose0 = self._grasp
        d = tip[2] - tcp0[2]
        c, s = np.cos(d), np.sin(d)
        rel = pose0[:2] - tcp0[:2]
        xy = tip[:2] + np.array([c * rel[0] - s * rel[1], s * rel[0] + c * rel[1]])
        return np.array([xy[0], xy[1], wrap_angle(pose0[2] + d)])

    def _drop_on_the_way(self, start: np.ndarray, end: np.ndarray) -> None:
        """The armed drop (lock held): the object falls at the first share from
        :attr:`drop_share` on (in steps of ``DROP_STEP``, then the motion's end) of the
        motion ``start`` -> ``end`` (cup tip ``(x, y, yaw)``) where it lies on free
        table; the seal is gone."""
        i, share = self.held, float(self.drop_share)
        delta = end - start
        delta[2] = wrap_angle(delta[2])
        for f in [*np.arange(share, 1.0, DROP_STEP), 1.0]:
            pose = self._held_pose(start + f * delta)
            if free_to_drop(self.case, self.poses, i, pose):
                break
        self.poses[i] = pose
        self.held, self._grasp, self.drop_share = None, None, None
        self.dropped = {"kind": "drop", "object": self.case.objects[i].name,
                        "share": round(float(f), 3), "at": [float(v) for v in pose]}


    def nudge(self, rng: np.random.Generator) -> dict:
        """Displace one object (:func:`robot.fault_models.nudged_pose`); what was done."""
        with self._lock:
            hit = nudged_pose(self.case, self.poses, rng)
            if hit is None:
                return {"kind": "nudge", "skipped": "no free pose within the nudge's range"}
            i, pose = hit
            before = self.poses[i].copy()
            self.poses[i] = pose
        return {"kind": "nudge", "object": self.case.objects[i].name,
                "from": [float(v) for v in before], "to": [float(v) for v in pose]}


#: Fault kinds :meth:`LoopbackUR5e.inject` accepts.
INJECTABLE = ("suction_miss", "drop", "nudge", "protective_stop", "disconnect")
#: Range of the share of a carrying motion at which an injected drop happens (drawn per
#: drop), the step of the shares tried after it for free table, and the least sideways
#: travel (m) of a motion that counts as carrying (the lift and the place are vertical).
DROP_SHARE = (0.3, 0.7)
DROP_STEP = 0.05
DROP_MIN_TRAVEL = 0.001
#: The controller's name of each controller fault (:meth:`LoopbackController.inject`).
CONTROLLER_FAULTS = {"protective_stop": "protective_stop", "disconnect": "drop"}
#: Statements of an action's program (``set_tcp``, the approach, the descent) after
#: which an injected controller fault may trigger: before the cup switches on.
FAULT_AFTER_STATEMENTS = (1, 4)


class WorldCamera:
    """A :class:`~robot.interface.CameraSource` that renders a :class:`LoopbackWorld` with
    the simulator's wrist camera (a PyBullet DIRECT client of its own).

    With ``flange_pose`` (a callable returning the controller's true flange pose
    ``(4, 4)``, base frame) it renders from ``flange_pose() @ T_flange_camera_true``
    (default: the nominal mount; ``loopback.camera_mount_offset`` makes it differ), so
    the picture shows where the camera really is whatever mount the backend stamps its
    frames with (a calibration or the nominal one); without, from the pose it is given.
    The noise model's fixed mount error is applied on top in both cases. Flat pictures
    (the calibration board) are laid on the table with :meth:`add_textured_quad`."""

    def __init__(self, world: LoopbackWorld, noise=None, seed: int = 0,
                 flange_pose: Callable[[], np.ndarray] | None = None,
                 T_flange_camera_true: np.ndarray | None = None):
        import pybullet
        from pybullet_utils import bullet_client

        from robot.sim.backend import CAMERA_NOISE_STREAM
        from robot.sim.camera import WristCamera
        from robot.sim.depth_camera_noise import DepthCameraNoise
        from robot.sim.scene import Scene

        self.world = world
        self.client = bullet_client.BulletClient(connection_mode=pybullet.DIRECT)
        self.scene = Scene(self.client, world.case, table_z=world.table_z)
        self.camera = WristCamera(self.client)
        #: the noise model (``None``: the ideal camera) and the mount's fixed error, as
        #: :class:`~robot.sim.backend.SimRobot`'s
        self.noise = noise if noise is not None else DepthCameraNoise(model="ideal")
        self._stream = [int(seed), CAMERA_NOISE_STREAM]
        self.mount_error = self.noise.mount_error(
            np.random.default_rng(np.random.SeedSequence(self._stream)))
        self.flange_pose = flange_pose
        self.T_flange_camera_true = T_flange_camera() if T_flange_camera_true is None \
            else np.asarray(T_flange_camera_true, dtype=float)
        self._quads = []
        self._frames = 0

    def true_mount(self) -> np.ndarray:
        """``(4, 4)`` the camera's true pose in the flange frame (m): the configured
        mount, then the noise model's fixed error."""
        return self.T_flange_camera_true @ self.mount_error

    def add_textured_quad(self, image: np.ndarray, px_per_m: float,
                          origin_px: tuple[float, float], T_base_quad: np.ndarray) -> None:
        """Lay a flat picture in the world, render only (the arguments of
        :func:`robot.sim.textured_quad.add_textured_quad`)."""
        from robot.sim.textured_quad import add_textured_quad

        self._quads.append(add_textured_quad(self.client, image, px_per_m, origin_px,
                                             T_base_quad))

    def capture(self, T_base_camera: np.ndarray, timestamp: float = 0.0,
                name: str = "frame") -> Frame:
        """A frame of the world reporting ``T_base_camera`` (the backend's pose), rendered
        from the camera's true pose (class docstring), noisy as ``noise`` says."""
        self.scene.set_poses(self.world.true_poses())
        self._frames += 1
        reported = np.array(T_base_camera, dtype=float)
        T_render = reported if self.flange_pose is None \
            else self.flange_pose() @ self.T_flange_camera_true
        frame = self.noise.capture(self.camera, T_render, self.mount_error, self._stream,
                                   self._frames, timestamp=timestamp, name=name)
        return dataclasses.replace(frame, T_base_camera=reported)

    def close(self) -> None:
        if self.client is not None:
            self.client.disconnect()
            self.client = None


class LoopbackUR5e(UR5eRobot):
    """A :class:`UR5eRobot` wired to its own loopback controller and world; closing it
    stops both. It knows the truth (``--perception truth`` works), and its robot time is
    the controller's clock (the time model's durations), not wall time. Its programs pass
    the same envelope check (``envelope``) as the real arm's, in :meth:`UR5eRobot._run`."""

    name = "ur5e-loopback"
    injectable = INJECTABLE

    def __init__(self, case: Case, controller: LoopbackController, world: LoopbackWorld,
                 time_model: RobotTimeModel | None = None, envelope: SafetyEnvelope | None = None,
                 camera: WorldCamera | None = None, ur5e: UR5eSettings | None = None,
                 power_on: bool = False, confirm=None, tool=None, press=None,
                 T_flange_cam: np.ndarray | None = None):
        """``ur5e``: the configuration's settings whose ``speed_fraction`` and
        ``power_on_timeout_s`` apply (address, ports and outputs are the loopback's);
        ``power_on``, ``confirm``, ``tool`` (the configured
        :class:`~planning.arm.tool.Tool`), ``press`` and ``T_flange_cam`` (the mount the
        frames are stamped with: a calibration, or ``None`` for the nominal one) as
        :class:`UR5eRobot` takes them."""
        base = ur5e if ur5e is not None else UR5eSettings()
        vacuum = world.vacuum
        settings = UR5eSettings(host="127.0.0.1", primary_port=controller.ports["primary"],
                                dashboard_port=controller.ports["dashboard"],
                                suction_pin=world.suction_pin,
                                suction_tool_output=world.suction_tool,
                                suction_on_value=world.suction_on_value,
                                vacuum_input=None if vacuum is None else vacuum.pin,
                                vacuum_input_tool=True if vacuum is None else vacuum.tool,
                                vacuum_active_level=True if vacuum is None
                                else vacuum.active_level,
                                vacuum_settle_s=base.vacuum_settle_s,
                                speed_fraction=base.speed_fraction,
                                power_on_timeout_s=base.power_on_timeout_s)
        super().__init__(case, settings=settings,
                         camera=camera if camera is not None else WorldCamera(world),
                         time_model=time_model, envelope=envelope, power_on=power_on,
                         confirm=confirm, tool=tool, press=press,
                         T_flange_cam=T_flange_cam)
        self.controller, self.world = controller, world
        self._armed: tuple[str, np.random.Generator] | None = None
        self._program_fault: tuple[str, int] | None = None

    def inject(self, kind: str, rng: np.random.Generator) -> None:
        """Arm the fault ``kind`` (one of ``INJECTABLE``; module docstring) for the next
        :meth:`execute`, its random choices drawn from ``rng``."""
        if kind not in INJECTABLE:
            raise ValueError(f"ur5e-loopback cannot inject {kind!r} (it can: "
                             f"{', '.join(INJECTABLE)})")
        self._armed = (kind, rng)

    def execute(self, action) -> ExecutionResult:
        armed, self._armed = self._armed, None
        kind = armed[0] if armed else None
        if kind in CONTROLLER_FAULTS:
            self._program_fault = (CONTROLLER_FAULTS[kind],
                                   int(armed[1].integers(*FAULT_AFTER_STATEMENTS)))
        elif kind == "suction_miss":
            self.world.refuse_next_seal = True
        elif kind == "drop":
            self.world.drop_share = float(armed[1].uniform(*DROP_SHARE))
            self.world.dropped = None
        try:
            result = super().execute(action)
        finally:
            self._program_fault = None
            self.world.refuse_next_seal = False
            self.world.drop_share = None
        if kind == "nudge":
            return dataclasses.replace(result, injected=self.world.nudge(armed[1]))
        if kind == "suction_miss":
            return dataclasses.replace(result, injected={
                "kind": "suction_miss", "object": self.case.objects[action.obj].name,
                "note": "the cup sealed on nothing; no vacuum input is configured "
                        "(ur5e.vacuum_input)"})
        if kind == "drop":
            dropped = self.world.dropped or {
                "kind": "drop", "skipped": "the action carried nothing sideways"}
            return dataclasses.replace(result, injected={
                **dropped, "note": "no vacuum input is configured (ur5e.vacuum_input)"})
        return result

    def _clock(self) -> float:
        return self.controller.clock_s

    def add_textured_quad(self, image: np.ndarray, px_per_m: float,
                          origin_px: tuple[float, float], T_base_quad: np.ndarray) -> None:
        """Lay a flat picture (the printed calibration board) on the world's table, seen
        by its camera (:meth:`WorldCamera.add_textured_quad`)."""
        self.camera.add_textured_quad(image, px_per_m, origin_px, T_base_quad)

    def true_camera_mount(self) -> np.ndarray:
        """``(4, 4)`` where the world's camera really is in the flange frame
        (:meth:`WorldCamera.true_mount`): what a calibration should find."""
        return self.camera.true_mount()

    def true_poses(self) -> np.ndarray:
        return self.world.true_poses()

    def _run(self, text_for, label: str, watch=None) -> float:
        """As :meth:`UR5eRobot._run` (the envelope check included), but the seconds are
        the controller's clock (the loopback moves instantly in wall time)."""
        if label == "action" and self._program_fault is not None:
            kind, after = self._program_fault
            self._program_fault = None
            self.controller.inject(kind, after_statements=after)
        before = self.controller.clock_s
        super()._run(text_for, label, watch)
        return self.controller.clock_s - before

    def close(self) -> None:
        super().close()
        self.controller.close()


def create(case: Case, *, gui: bool = False, seed: int = 0,
           time_model: RobotTimeModel | None = None, config=None, start=None,
           world: Case | None = None, camera_noise=None, power_on: bool = False,
           confirm=None, tool=None, camera_mount: np.ndarray | None = None) -> LoopbackUR5e:
    """The ``--robot ur5e-loopback`` backend: everything of ``--robot ur5e`` but the cell,
    which is the loopback controller and a kinematic world on this machine.

    ``case`` is what the robot's programs are made from; the world holds ``world`` (the
    truth; default ``case`` itself) at ``start`` (default its start). They differ when the
    robot plans with a case built from images (``remp-app run --goal-frame``). ``camera_noise``: the
    simulated camera's noise model (:class:`~robot.sim.depth_camera_noise.DepthCameraNoise`;
    ``None``: ideal), seeded by ``seed``. The controller behaves as the configuration's
    ``loopback`` section says (:class:`~robot.ur.loopback.LoopbackSettings`: Remote or
    Local mode, the robot mode it starts in, power-on, brake-release and unlock delays);
    its ``camera_mount_offset`` places the world's camera (:class:`WorldCamera`, rendering
    from the controller's joints and the nominal mount times the offset).
    ``camera_mount`` ``(4, 4)``: the mount the backend stamps frames with (the
    calibration of ``ur5e.calibration``, passed by the application; ``None``: nominal);
    ``power_on``, ``confirm`` and ``tool`` (the configuration's ``tool`` section, passed
    by the application) as :class:`~robot.ur.backend.UR5eRobot` takes them."""
    if gui:
        raise BadInputError("the loopback cell has no window", source="--gui")
    # the arm starts at home for the tool it carries
    model = (time_model if time_model is not None else RobotTimeModel()).for_tool(tool)
    press = press_of(config)
    wiring = getattr(config, "ur5e", None) or UR5eSettings()
    world = LoopbackWorld(world if world is not None else case, start=start,
                          table_z=model.table_z, press_depth=press[0] if press else 0.0,
                          suction_pin=wiring.suction_pin,
                          suction_tool=wiring.suction_tool_output,
                          suction_on_value=wiring.suction_on_value, vacuum=wiring.vacuum())
    # the arm starts at home for the case's workspace (a real cell is homed by hand)
    loopback = getattr(config, "loopback", None) or LoopbackSettings()
    controller = LoopbackController(
        q_start=model.home_joints_for(case.workspace), world=world,
        settings=loopback).start()
    camera = WorldCamera(world, noise=camera_noise, seed=seed,
                         flange_pose=lambda: fk(np.array(controller.state.q)),
                         T_flange_camera_true=T_flange_camera() @ loopback.T_camera_offset())
    robot = LoopbackUR5e(case, controller, world, time_model=model,
                         envelope=getattr(config, "safety", None), camera=camera,
                         ur5e=getattr(config, "ur5e", None), power_on=power_on,
                         confirm=confirm, tool=tool, press=press, T_flange_cam=camera_mount)
    robot.observe_height = observe_height_of(config)
    return robot
