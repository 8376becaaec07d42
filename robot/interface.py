"""The one Robot interface every backend implements (``--robot sim|ur5e``).

A backend owns its resources (a physics client, sockets); there is no global state.
Life cycle: ``connect()`` -> ``home()`` -> repeated ``capture()`` / ``execute()`` ->
``stop()`` on interruption -> ``close()``. Poses are SE(2) ``[x, y, yaw]`` in the robot
base frame on the table plane (metres, radians), states ``(n, 3)`` arrays in the case's
object order.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Protocol, runtime_checkable

import numpy as np

from perception.frame import Frame
from planning.actions import Action


@dataclass(frozen=True)
class ExecutionResult:
    """What the robot reports after one action.

    Attributes:
        action: the action that was executed.
        robot_time_s: duration of the action (s). Simulated seconds for ``sim``
            (deterministic, from the robot-time model), wall-clock on hardware.
        poses_after: ``(n, 3)`` measured object poses after the action when the backend
            can measure them without perception (the simulator's truth), else ``None``;
            an injected nudge after the action is not in them (:attr:`injected` says
            what it moved).
        phases: ``(name, seconds)`` of the executed phases, in order.
        injected: what an injected fault that lets the action finish did (a ``nudge``:
            ``{"kind", "object", "from", "to"}``), else ``None``.
    """

    action: Action
    robot_time_s: float
    poses_after: np.ndarray | None = None
    phases: tuple[tuple[str, float], ...] = field(default_factory=tuple)
    injected: dict | None = None


@runtime_checkable
class Robot(Protocol):
    """A UR5e with a suction cup and a wrist RGB-D camera, simulated or real."""

    name: str

    def connect(self) -> None:
        """Start the simulator or open the controller connections."""

    def home(self) -> float:
        """Move to the home (observe) pose; returns the motion's duration (s)."""

    def capture(self) -> Frame:
        """Take an RGB-D frame from the observe pose (moving there first if needed)."""

    def execute(self, action: Action) -> ExecutionResult:
        """Carry out one primitive; raises a :class:`robot.errors.RobotFault` on failure."""

    def stop(self) -> None:
        """Stop all motion now and release suction (safe on any state, idempotent)."""

    def close(self) -> None:
        """Release every resource (idempotent)."""


@runtime_checkable
class FaultRecovery(Protocol):
    """Optional capability: what the run loop's recovery (:mod:`app.run.recovery`) asks of a
    backend after a fault. ``sim`` has :meth:`retreat`; the UR5e backends all three.
    A backend without it is only stopped and re-observed."""

    def retreat(self) -> float:
        """Suction off and the cup straight up to the approach height; seconds."""


@runtime_checkable
class ControllerRecovery(Protocol):
    """Optional capability of controller-driven backends (``ur5e``, ``ur5e-loopback``)."""

    def unlock_protective_stop(self) -> None:
        """Release a protective stop (through the dashboard)."""

    def reconnect(self) -> None:
        """Drop the controller connection and open it again (one attempt); raises
        :class:`robot.errors.ConnectionLostError` when the controller cannot be reached."""

    def controller_state(self) -> dict:
        """What the controller reports now: ``robot_mode``, ``protective_stopped``,
        ``program_running`` (for the run's events)."""


@runtime_checkable
class FaultInjection(Protocol):
    """Optional capability of simulated backends: faults on demand (``run --inject``)."""

    #: the fault kinds :meth:`inject` accepts
    injectable: tuple[str, ...]

    def inject(self, kind: str, rng: np.random.Generator) -> None:
        """Arm the fault ``kind`` for the next :meth:`Robot.execute`; random choices from
        ``rng``."""


@runtime_checkable
class GroundTruth(Protocol):
    """Optional capability of simulated backends: the true object poses (``--perception truth``)."""

    def true_poses(self) -> np.ndarray:
        """``(n, 3)`` true poses of the case's objects, base frame."""


@runtime_checkable
class CameraSource(Protocol):
    """A wrist RGB-D camera: one aligned frame, stamped with the camera pose the robot
    reports (FK and the hand-eye calibration give ``T_base_camera``). The simulator's
    :class:`robot.sim.camera.WristCamera` is one; a RealSense source is another."""

    def capture(self, T_base_camera: np.ndarray, timestamp: float = 0.0,
                name: str = "frame") -> Frame:
        """Grab one frame; ``T_base_camera`` ``(4, 4)`` is the camera pose (base frame)."""


@runtime_checkable
class CalibrationMotions(Protocol):
    """What a calibration run needs of a backend besides :class:`Robot`: moving the cup
    tip to a pose, the flange pose the controller reports, and a frame from where the arm
    is (with the flange pose it was taken at, once the arm is still). ``sim``, ``ur5e``
    and ``ur5e-loopback`` provide it."""

    def reach(self, T_base_tool: np.ndarray) -> float:
        """Move the cup tip to ``T_base_tool`` ``(4, 4)`` by a joint-space motion; seconds."""

    def flange_pose(self) -> np.ndarray:
        """``(4, 4)`` the flange pose (base frame) from the reported joints."""

    def capture_here(self) -> Frame:
        """A frame from the current arm pose."""

    def capture_still(self) -> tuple[Frame, np.ndarray]:
        """A frame from the current arm pose once the arm is at rest, and the flange pose
        ``(4, 4)`` (base frame, from the joints reported when it was taken)."""
