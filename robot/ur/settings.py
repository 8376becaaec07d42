"""Connection and I/O settings of a real UR5e cell (the configuration's ``ur5e`` section)."""
from __future__ import annotations

from dataclasses import dataclass

from planning.errors import SettingError


@dataclass(frozen=True)
class UR5eSettings:
    """Where the controller is and how the cup is wired.

    Attributes:
        host: the controller's address; ``None`` (the default) until the user sets it:
            there is no default controller, and the backend refuses to start without one.
        primary_port: the primary interface (URScript in, states and messages out; 30001).
        dashboard_port: the dashboard server (29999).
        suction_pin: the digital output that switches the suction cup.
        suction_tool_output: True for a tool output, False for a standard one.
        connect_timeout_s: wall seconds allowed to connect and receive the first state.
        start_timeout_s: wall seconds allowed for a program to report that it started.
        program_timeout_s: wall seconds allowed for one action's program to finish.
        calibration: a ``remp-calibration/1`` file (``remp-app calibrate``) whose mount
            replaces the nominal one, or ``None``.
        speed_fraction: share (0 < f <= 1) of the programmed speeds every program runs
            at: each timed motion's ``t`` is divided by it (tool and joint speeds scale
            by f, accelerations by f^2), an untimed motion's ``v`` is multiplied by it and
            its ``a`` by f^2. The pendant's speed slider stays the operator's and
            stretches the motions further (the finish deadlines follow both).
        power_on_timeout_s: wall seconds ``--power-on`` waits for the robot mode after
            ``power on`` (IDLE) and again after ``brake release`` (RUNNING).
    """

    host: str | None = None
    primary_port: int = 30001
    dashboard_port: int = 29999
    suction_pin: int = 0
    suction_tool_output: bool = True
    connect_timeout_s: float = 5.0
    start_timeout_s: float = 5.0
    program_timeout_s: float = 120.0
    calibration: str | None = None
    speed_fraction: float = 1.0
    power_on_timeout_s: float = 60.0

    def __post_init__(self):
        for name in ("primary_port", "dashboard_port"):
            port = getattr(self, name)
            if not 1 <= int(port) <= 65535:
                raise SettingError(name, f"a TCP port is 1 to 65535, got {port}")
        if not 0.0 < float(self.speed_fraction) <= 1.0:
            raise SettingError("speed_fraction", f"expected a number in (0, 1], got "
                                                 f"{self.speed_fraction!r}")
