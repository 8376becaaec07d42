"""Connection and I/O settings of a real UR5e cell (the configuration's ``ur5e`` section)."""
from __future__ import annotations

from dataclasses import dataclass

from planning.errors import SettingError
from robot.ur.primary import input_bit


#: Digital pins of a UR5e (e-Series): tool inputs and outputs 0-1, standard ones 0-7.
TOOL_PINS = 2
STANDARD_PINS = 8
#: Longest ``vacuum_settle_s`` accepted (s): a sensor slower than this is not a seal check.
MAX_VACUUM_SETTLE_S = 5.0


def _check_pin(name: str, pin: int, tool: bool, what: str) -> None:
    """A tool pin is 0-1, a standard one 0-7; a :class:`SettingError` naming ``name``."""
    count = TOOL_PINS if tool else STANDARD_PINS
    if isinstance(pin, bool) or not isinstance(pin, int) or not 0 <= pin < count:
        kind = "tool" if tool else "standard"
        raise SettingError(name, f"a {kind} digital {what} is 0 to {count - 1}, got {pin!r}")


@dataclass(frozen=True)
class VacuumInput:
    """The vacuum sensor's digital input (``ur5e.vacuum_input`` and its two companions).

    Attributes:
        pin: the input number (tool 0-1, standard 0-7).
        tool: True for a tool input, False for a standard one.
        active_level: the level while the cup is sealed.
    """

    pin: int
    tool: bool = True
    active_level: bool = True

    @property
    def bit(self) -> int:
        """Its bit in the masterboard data's digital-input word
        (:func:`robot.ur.primary.input_bit`)."""
        return input_bit(self.pin, self.tool)

    def sealed(self, digital_inputs: int) -> bool:
        """Whether the word ``digital_inputs`` (masterboard data) reports a seal."""
        return bool((int(digital_inputs) >> self.bit) & 1) == self.active_level

    def describe(self) -> str:
        """``tool input 0, high while sealed``: for messages."""
        return (f"{'tool' if self.tool else 'standard'} input {self.pin}, "
                f"{'high' if self.active_level else 'low'} while sealed")


@dataclass(frozen=True)
class UR5eSettings:
    """Where the controller is and how the cup is wired.

    Attributes:
        host: the controller's address; ``None`` (the default) until the user sets it:
            there is no default controller, and the backend refuses to start without one.
        primary_port: the primary interface (URScript in, states and messages out; 30001).
        dashboard_port: the dashboard server (29999).
        suction_pin: the digital output that switches the suction cup (a tool output
            0-1, or a standard output 0-7).
        suction_tool_output: True for a tool output, False for a standard one.
        suction_on_value: the output's level that builds vacuum (True: high; False: the
            valve opens on low, the output is high while the cup is off).
        vacuum_input: the digital input of the vacuum sensor (a tool input 0-1, or a
            standard input 0-7), or ``None`` (the default): no vacuum sensing, each
            action is one program as before and a missed seal or a dropped object is
            found by the next observation. With an input each action's program is split
            at the seal: the input must report the seal within ``vacuum_settle_s`` of
            the seal phase's end, before the lift (else
            :class:`~robot.errors.SuctionMissError`), and it is watched until the release
            (its loss is :class:`~robot.errors.ObjectDroppedError`, where it happened).
        vacuum_input_tool: True for a tool input, False for a standard one.
        vacuum_active_level: the input's level while the cup is sealed (True: high).
        vacuum_settle_s: wall seconds, after the seal phase's program ended, the input
            is given to report the seal (a vacuum switch needs the pressure to build).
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
    suction_on_value: bool = True
    vacuum_input: int | None = None
    vacuum_input_tool: bool = True
    vacuum_active_level: bool = True
    vacuum_settle_s: float = 0.5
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
        _check_pin("suction_pin", self.suction_pin, self.suction_tool_output, "output")
        if self.vacuum_input is not None:
            _check_pin("vacuum_input", self.vacuum_input, self.vacuum_input_tool, "input")
        if not 0.0 <= float(self.vacuum_settle_s) <= MAX_VACUUM_SETTLE_S:
            raise SettingError("vacuum_settle_s", f"expected seconds from 0 to "
                                                  f"{MAX_VACUUM_SETTLE_S:g}, got "
                                                  f"{self.vacuum_settle_s!r}")
        if not 0.0 < float(self.speed_fraction) <= 1.0:
            raise SettingError("speed_fraction", f"expected a number in (0, 1], got "
                                                 f"{self.speed_fraction!r}")

    def vacuum(self) -> VacuumInput | None:
        """The configured vacuum input, or ``None`` (no vacuum sensing)."""
        if self.vacuum_input is None:
            return None
        return VacuumInput(int(self.vacuum_input), bool(self.vacuum_input_tool),
                           bool(self.vacuum_active_level))
