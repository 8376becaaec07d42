"""Primary/secondary interface messages (ports 30001/30002, 30011/30012): framing,
parsing and encoding.

Framing: every message is ``int32 size`` (the whole message, these 5 header bytes
included) then ``uint8 type``. A ROBOT_STATE message (type 16) is a sequence of
sub-packages ``uint32 size`` (header included), ``uint8 subtype``, payload. A
ROBOT_MESSAGE (type 20) is ``uint64 timestamp, int8 source, uint8 message type``, then a
payload by message type. All big-endian.

Parsing is tolerant where firmware differs and strict where bytes are corrupt:

- a sub-package or robot message of a kind this module does not decode, or one shorter
  than the layout it knows (older firmware), is kept raw (``RobotState.unparsed``,
  :class:`RawRobotMessage`) and skipped by its size; a longer one has its known prefix
  decoded and the tail skipped;
- a size field that cannot be right (smaller than its header, larger than
  ``MAX_MESSAGE_SIZE``, or running past the enclosing message) raises
  :class:`~robot.errors.ProtocolError` naming the message and the field.

The encoders write the layouts the parsers read; the loopback controller uses them, and
the tests check them against bytes recorded from real controllers.
"""
from __future__ import annotations

import struct
from dataclasses import dataclass, field

import numpy as np

from robot.errors import ProtocolError

#: Message types (the header's ``uint8 type``).
ROBOT_STATE = 16
ROBOT_MESSAGE = 20

#: ROBOT_STATE sub-package types decoded here.
SUB_ROBOT_MODE = 0
SUB_JOINT = 1
SUB_MASTERBOARD = 3
SUB_CARTESIAN = 4
SUB_KINEMATICS = 5

#: ROBOT_MESSAGE message types decoded here.
MSG_TEXT = 0
MSG_VERSION = 3
MSG_SAFETY_MODE = 5
MSG_ERROR_CODE = 6
MSG_KEY = 7
MSG_RUNTIME_EXCEPTION = 10

#: Key-message titles that report a program (``def`` name in the text) starting and stopping.
PROGRAM_STARTED = "PROGRAM_XXX_STARTED"
PROGRAM_STOPPED = "PROGRAM_XXX_STOPPED"

#: Largest message accepted (bytes); real ones are under 2 kB.
MAX_MESSAGE_SIZE = 1 << 16

#: Robot modes (robot mode data, ``robot_mode``).
ROBOT_MODE_NAMES = {-1: "NO_CONTROLLER", 0: "DISCONNECTED", 1: "CONFIRM_SAFETY",
                    2: "BOOTING", 3: "POWER_OFF", 4: "POWER_ON", 5: "IDLE", 6: "BACKDRIVE",
                    7: "RUNNING", 8: "UPDATING_FIRMWARE"}
ROBOT_MODE_RUNNING = 7

#: Safety modes (masterboard data, safety-mode messages): the ones the driver acts on.
SAFETY_NORMAL = 1
SAFETY_REDUCED = 2
SAFETY_PROTECTIVE_STOP = 3
#: Bit of tool output 0 in the masterboard data's digital outputs (RTDE's
#: ``actual_digital_output_bits`` layout: standard 0-7, configurable 8-15, tool 16-17).
TOOL_OUTPUT_BIT = 16
#: Bit of tool input 0 in the masterboard data's digital inputs: the same layout
#: (standard 0-7, configurable 8-15, tool 16-17), as RTDE's ``actual_digital_input_bits``
#: and as public drivers read the secondary interface's masterboard data (18 pins from
#: software 3.0 on). The tool data sub-package (type 2) carries no digital inputs (its
#: 32 bytes are analog ranges and inputs, voltage, current, temperature and tool mode).
TOOL_INPUT_BIT = 16


def input_bit(pin: int, tool: bool) -> int:
    """The bit of digital input ``pin`` (a tool input when ``tool``, else a standard one)
    in :attr:`MasterboardData.digital_inputs`."""
    return int(pin) + (TOOL_INPUT_BIT if tool else 0)
#: Every safety mode's name (the Client Library's ``SafetyMode``).
SAFETY_MODE_NAMES = {1: "NORMAL", 2: "REDUCED", 3: "PROTECTIVE_STOP", 4: "RECOVERY",
                     5: "SAFEGUARD_STOP", 6: "SYSTEM_EMERGENCY_STOP",
                     7: "ROBOT_EMERGENCY_STOP", 8: "VIOLATION", 9: "FAULT",
                     10: "VALIDATE_JOINT_ID", 11: "UNDEFINED_SAFETY_MODE",
                     12: "AUTOMATIC_MODE_SAFEGUARD_STOP",
                     13: "SYSTEM_THREE_POSITION_ENABLING_STOP"}

#: Report levels of error-code messages; ``VIOLATION`` and above fail a script.
REPORT_LEVELS = ("DEBUG", "INFO", "WARNING", "VIOLATION", "FAULT", "CRITICAL_FAULT")

_HEADER = struct.Struct(">iB")
_SUB_HEADER = struct.Struct(">IB")
_MESSAGE_HEADER = struct.Struct(">QbB")
_ROBOT_MODE = struct.Struct(">Q???????bBdddB")
_JOINT = struct.Struct(">dddffffB")
_CARTESIAN = struct.Struct(">12d")
_KINEMATICS = struct.Struct(">6I24dI")
_MASTERBOARD_PREFIX = struct.Struct(">IIBBddbbddffffB")


@dataclass(frozen=True)
class RobotModeData:
    """Robot mode sub-package (type 0).

    Attributes:
        timestamp: controller time stamp (the firmware's unit, microseconds on e-Series).
        connected, enabled, power_on, emergency_stopped, protective_stopped,
            program_running, program_paused: the status flags.
        robot_mode: one of :data:`ROBOT_MODE_NAMES` (7 = RUNNING).
        control_mode: 0 position, 1 teach, 2 force, 3 torque.
        target_speed_fraction: the speed slider, 0..1.
        speed_scaling: the controller's current speed scaling, 0..1.
        target_speed_fraction_limit: the slider's limit, 0..1.
    """

    timestamp: int
    connected: bool
    enabled: bool
    power_on: bool
    emergency_stopped: bool
    protective_stopped: bool
    program_running: bool
    program_paused: bool
    robot_mode: int
    control_mode: int
    target_speed_fraction: float
    speed_scaling: float
    target_speed_fraction_limit: float

    @property
    def robot_mode_name(self) -> str:
        return ROBOT_MODE_NAMES.get(self.robot_mode, f"UNKNOWN({self.robot_mode})")


@dataclass(frozen=True)
class JointData:
    """Joint sub-package (type 1): per joint, base to wrist 3.

    Attributes:
        q_actual, q_target: ``(6,)`` joint angles (rad).
        qd_actual: ``(6,)`` joint speeds (rad/s).
        current: ``(6,)`` motor currents (A).
        voltage: ``(6,)`` joint voltages (V).
        motor_temperature: ``(6,)`` (degrees C).
        joint_mode: ``(6,)`` int (253 RUNNING, 255 IDLE, 239 POWER_OFF).
    """

    q_actual: np.ndarray
    q_target: np.ndarray
    qd_actual: np.ndarray
    current: np.ndarray
    voltage: np.ndarray
    motor_temperature: np.ndarray
    joint_mode: np.ndarray


@dataclass(frozen=True)
class CartesianInfo:
    """Cartesian sub-package (type 4).

    Attributes:
        tcp_pose: ``(6,)`` tool pose in the base frame: x, y, z (m), rotation vector (rad).
        tcp_offset: ``(6,)`` the TCP offset from the flange, same units.
    """

    tcp_pose: np.ndarray
    tcp_offset: np.ndarray


@dataclass(frozen=True)
class KinematicsInfo:
    """Kinematics sub-package (type 5; sent in the first state after connecting).

    Attributes:
        checksum: ``(6,)`` calibration checksums.
        theta, a, d, alpha: ``(6,)`` each, the standard-DH parameters (rad, m).
        calibration_status: the controller's calibration status code.
    """

    checksum: np.ndarray
    theta: np.ndarray
    a: np.ndarray
    d: np.ndarray
    alpha: np.ndarray
    calibration_status: int


@dataclass(frozen=True)
class MasterboardData:
    """Masterboard sub-package (type 3), the fields the driver uses.

    Attributes:
        digital_inputs, digital_outputs: bit masks of the digital I/O (``uint32`` each,
            the sub-package's first 8 bytes): the standard ones in bits 0-7, the
            configurable ones in 8-15, the tool inputs from :data:`TOOL_INPUT_BIT` and
            outputs from :data:`TOOL_OUTPUT_BIT` (RTDE's layout; the recorded states of
            ``../shared/fixtures/ur/`` confirm the two words' place and width, every
            bit of them 0 there, not yet which bit a tool pin sets on hardware).
        safety_mode: 1 NORMAL, 2 REDUCED, 3 PROTECTIVE_STOP, ...
    """

    digital_inputs: int
    digital_outputs: int
    safety_mode: int


@dataclass(frozen=True)
class RobotState:
    """A decoded ROBOT_STATE message; sub-packages it did not carry are ``None``.

    Attributes:
        unparsed: ``{subtype: payload}`` of the sub-packages kept raw (unknown types,
            or shorter than the layout known here).
        sizes: ``[(subtype, size)]`` of every sub-package in wire order (size with its
            5-byte header).
    """

    robot_mode: RobotModeData | None = None
    joints: JointData | None = None
    cartesian: CartesianInfo | None = None
    kinematics: KinematicsInfo | None = None
    masterboard: MasterboardData | None = None
    unparsed: dict[int, bytes] = field(default_factory=dict)
    sizes: list[tuple[int, int]] = field(default_factory=list)


@dataclass(frozen=True)
class VersionMessage:
    """Version message (the first message after connecting): e.g. URControl 5.8."""

    timestamp: int
    source: int
    project: str
    major: int
    minor: int
    bugfix: int
    build: int
    build_date: str


@dataclass(frozen=True)
class KeyMessage:
    """Key message; ``PROGRAM_XXX_STARTED`` / ``PROGRAM_XXX_STOPPED`` carry the program
    (``def``) name in ``text``."""

    timestamp: int
    source: int
    code: int
    argument: int
    title: str
    text: str


@dataclass(frozen=True)
class RuntimeExceptionMessage:
    """A script failed to compile or run: where and why."""

    timestamp: int
    source: int
    line: int
    column: int
    text: str


@dataclass(frozen=True)
class ErrorCodeMessage:
    """An error code (``report_level`` indexes :data:`REPORT_LEVELS`)."""

    timestamp: int
    source: int
    code: int
    argument: int
    report_level: int
    data_type: int
    data: int
    text: str

    @property
    def level_name(self) -> str:
        if 0 <= self.report_level < len(REPORT_LEVELS):
            return REPORT_LEVELS[self.report_level]
        return f"LEVEL({self.report_level})"


@dataclass(frozen=True)
class SafetyModeMessage:
    """The safety mode changed (``mode``: 1 NORMAL, 3 PROTECTIVE_STOP, ...)."""

    timestamp: int
    source: int
    code: int
    argument: int
    mode: int
    data_type: int
    data: int


@dataclass(frozen=True)
class TextMessage:
    """A ``textmsg()`` from a script, or other controller text."""

    timestamp: int
    source: int
    text: str


@dataclass(frozen=True)
class RawRobotMessage:
    """A robot message of a type not decoded here, kept raw."""

    timestamp: int
    source: int
    message_type: int
    payload: bytes


@dataclass(frozen=True)
class RawMessage:
    """A primary message of a type not decoded here (e.g. 25 PROGRAM_STATE), kept raw."""

    message_type: int
    payload: bytes


# ----------------------------------------------------------------- framing
def split_messages(buffer: bytes) -> tuple[list[tuple[int, bytes]], bytes]:
    """Split a byte stream into whole messages.

    Args:
        buffer: bytes received so far (may end in the middle of a message).

    Returns:
        ``([(message type, payload)], rest)``: the complete messages in order and the
        bytes of the incomplete last one, to prepend to the next read.

    Raises:
        ProtocolError: a size field below the 5-byte header or above
            ``MAX_MESSAGE_SIZE`` (the stream cannot be re-synchronised).
    """
    out = []
    pos = 0
    while len(buffer) - pos >= _HEADER.size:
        size, kind = _HEADER.unpack_from(buffer, pos)
        if size < _HEADER.size or size > MAX_MESSAGE_SIZE:
            raise ProtocolError(f"primary message at byte {pos}: field 'size' = {size} is "
                                f"outside {_HEADER.size}..{MAX_MESSAGE_SIZE}")
        if len(buffer) - pos < size:
            break
        out.append((kind, bytes(buffer[pos + _HEADER.size:pos + size])))
        pos += size
    return out, bytes(buffer[pos:])


def frame(message_type: int, payload: bytes) -> bytes:
    """One message: ``int32 size, uint8 type, payload``."""
    return _HEADER.pack(_HEADER.size + len(payload), message_type) + payload


def decode(message_type: int, payload: bytes):
    """Decode one framed message's payload: :class:`RobotState`, one of the robot
    message classes, or :class:`RawMessage` for other types."""
    if message_type == ROBOT_STATE:
        return parse_robot_state(payload)
    if message_type == ROBOT_MESSAGE:
        return parse_robot_message(payload)
    return RawMessage(message_type, payload)


# ----------------------------------------------------------------- robot state
def parse_robot_state(payload: bytes) -> RobotState:
    """Decode the sub-packages of a ROBOT_STATE payload (the bytes after the header)."""
    parts: dict = {}
    unparsed: dict[int, bytes] = {}
    sizes = []
    pos = 0
    while pos < len(payload):
        if len(payload) - pos < _SUB_HEADER.size:
            raise ProtocolError(f"robot state: sub-package header at byte {pos} is cut off "
                                f"({len(payload) - pos} bytes left)")
        size, sub = _SUB_HEADER.unpack_from(payload, pos)
        if size < _SUB_HEADER.size or pos + size > len(payload):
            raise ProtocolError(f"robot state: sub-package {sub} at byte {pos}: field 'size' "
                                f"= {size} runs past the message ({len(payload)} bytes)")
        body = payload[pos + _SUB_HEADER.size:pos + size]
        sizes.append((sub, size))
        decoded = _decode_sub(sub, body)
        if decoded is None:
            unparsed[sub] = bytes(body)
        else:
            parts[decoded[0]] = decoded[1]
        pos += size
    return RobotState(**parts, unparsed=unparsed, sizes=sizes)


def _decode_sub(sub: int, body: bytes):
    """``(field name, value)`` of a known sub-package long enough to decode, else None."""
    if sub == SUB_ROBOT_MODE and len(body) >= _ROBOT_MODE.size:
        v = _ROBOT_MODE.unpack_from(body)
        return "robot_mode", RobotModeData(*v[:13])
    if sub == SUB_JOINT and len(body) >= 6 * _JOINT.size:
        rows = np.array([_JOINT.unpack_from(body, k * _JOINT.size) for k in range(6)])
        return "joints", JointData(q_actual=rows[:, 0], q_target=rows[:, 1],
                                   qd_actual=rows[:, 2], current=rows[:, 3],
                                   voltage=rows[:, 4], motor_temperature=rows[:, 5],
                                   joint_mode=rows[:, 7].astype(int))
    if sub == SUB_CARTESIAN and len(body) >= _CARTESIAN.size:
        v = np.array(_CARTESIAN.unpack_from(body))
        return "cartesian", CartesianInfo(tcp_pose=v[:6], tcp_offset=v[6:])
    if sub == SUB_KINEMATICS and len(body) >= _KINEMATICS.size:
        v = _KINEMATICS.unpack_from(body)
        dh = np.array(v[6:30]).reshape(4, 6)
        return "kinematics", KinematicsInfo(np.array(v[:6]), dh[0], dh[1], dh[2], dh[3],
                                            int(v[30]))
    if sub == SUB_MASTERBOARD and len(body) >= _MASTERBOARD_PREFIX.size:
        v = _MASTERBOARD_PREFIX.unpack_from(body)
        return "masterboard", MasterboardData(int(v[0]), int(v[1]), int(v[14]))
    return None


def encode_robot_state(state: RobotState) -> bytes:
    """A framed ROBOT_STATE message with the sub-packages ``state`` carries (robot mode,
    joint, cartesian, kinematics, masterboard, then the raw ones), in that order."""
    parts = []
    if state.robot_mode is not None:
        m = state.robot_mode
        parts.append(_sub(SUB_ROBOT_MODE, _ROBOT_MODE.pack(
            m.timestamp, m.connected, m.enabled, m.power_on, m.emergency_stopped,
            m.protective_stopped, m.program_running, m.program_paused, m.robot_mode,
            m.control_mode, m.target_speed_fraction, m.speed_scaling,
            m.target_speed_fraction_limit, 0)))
    if state.joints is not None:
        j = state.joints
        body = b"".join(_JOINT.pack(j.q_actual[k], j.q_target[k], j.qd_actual[k],
                                    j.current[k], j.voltage[k], j.motor_temperature[k],
                                    0.0, int(j.joint_mode[k])) for k in range(6))
        parts.append(_sub(SUB_JOINT, body))
    if state.cartesian is not None:
        c = state.cartesian
        parts.append(_sub(SUB_CARTESIAN, _CARTESIAN.pack(*c.tcp_pose, *c.tcp_offset)))
    if state.kinematics is not None:
        k = state.kinematics
        parts.append(_sub(SUB_KINEMATICS, _KINEMATICS.pack(
            *(int(x) for x in k.checksum), *k.theta, *k.a, *k.d, *k.alpha,
            k.calibration_status)))
    if state.masterboard is not None:
        b = state.masterboard
        prefix = _MASTERBOARD_PREFIX.pack(b.digital_inputs, b.digital_outputs, 0, 0, 0.0, 0.0,
                                          0, 0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, b.safety_mode)
        # reduced, immi flags; reserved int; operational mode selector, 3PE, reserved
        parts.append(_sub(SUB_MASTERBOARD, prefix + struct.pack(">??IBBB", False, False, 0,
                                                                0, 0, 0)))
    for sub, body in state.unparsed.items():
        parts.append(_sub(sub, body))
    return frame(ROBOT_STATE, b"".join(parts))


def _sub(sub: int, body: bytes) -> bytes:
    return _SUB_HEADER.pack(_SUB_HEADER.size + len(body), sub) + body


# ----------------------------------------------------------------- robot messages
def parse_robot_message(payload: bytes):
    """Decode a ROBOT_MESSAGE payload into one of the message classes of this module."""
    if len(payload) < _MESSAGE_HEADER.size:
        raise ProtocolError(f"robot message: header is cut off ({len(payload)} bytes)")
    ts, source, kind = _MESSAGE_HEADER.unpack_from(payload)
    body = payload[_MESSAGE_HEADER.size:]
    try:
        if kind == MSG_TEXT:
            return TextMessage(ts, source, _text(body))
        if kind == MSG_VERSION:
            n = struct.unpack_from(">b", body)[0]
            project = _text(body[1:1 + n])
            major, minor, bugfix, build = struct.unpack_from(">BBii", body, 1 + n)
            return VersionMessage(ts, source, project, major, minor, bugfix, build,
                                  _text(body[1 + n + 10:]))
        if kind == MSG_KEY:
            code, arg, n = struct.unpack_from(">iiB", body)
            title = _text(body[9:9 + n])
            return KeyMessage(ts, source, code, arg, title, _text(body[9 + n:]))
        if kind == MSG_RUNTIME_EXCEPTION:
            line, column = struct.unpack_from(">II", body)
            return RuntimeExceptionMessage(ts, source, line, column, _text(body[8:]))
        if kind == MSG_ERROR_CODE:
            code, arg, level, dtype, data = struct.unpack_from(">iiiII", body)
            return ErrorCodeMessage(ts, source, code, arg, level, dtype, data, _text(body[20:]))
        if kind == MSG_SAFETY_MODE:
            code, arg, mode, dtype, data = struct.unpack_from(">iiBII", body)
            return SafetyModeMessage(ts, source, code, arg, mode, dtype, data)
    except struct.error as exc:
        raise ProtocolError(f"robot message type {kind}: payload of {len(body)} bytes is "
                            f"too short ({exc})") from None
    return RawRobotMessage(ts, source, kind, bytes(body))


def _text(raw: bytes) -> str:
    return raw.decode("utf-8", errors="replace")


def encode_robot_message(message) -> bytes:
    """A framed ROBOT_MESSAGE for one of the message classes of this module."""
    m = message
    if isinstance(m, TextMessage):
        kind, body = MSG_TEXT, m.text.encode()
    elif isinstance(m, VersionMessage):
        name = m.project.encode()
        kind = MSG_VERSION
        body = (struct.pack(">b", len(name)) + name
                + struct.pack(">BBii", m.major, m.minor, m.bugfix, m.build)
                + m.build_date.encode())
    elif isinstance(m, KeyMessage):
        title = m.title.encode()
        kind = MSG_KEY
        body = struct.pack(">iiB", m.code, m.argument, len(title)) + title + m.text.encode()
    elif isinstance(m, RuntimeExceptionMessage):
        kind, body = MSG_RUNTIME_EXCEPTION, struct.pack(">II", m.line, m.column) + m.text.encode()
    elif isinstance(m, ErrorCodeMessage):
        kind = MSG_ERROR_CODE
        body = struct.pack(">iiiII", m.code, m.argument, m.report_level, m.data_type,
                           m.data) + m.text.encode()
    elif isinstance(m, SafetyModeMessage):
        kind = MSG_SAFETY_MODE
        body = struct.pack(">iiBII", m.code, m.argument, m.mode, m.data_type, m.data)
    elif isinstance(m, RawRobotMessage):
        kind, body = m.message_type, m.payload
    else:
        raise TypeError(f"not a robot message: {type(m).__name__}")
    return frame(ROBOT_MESSAGE, _MESSAGE_HEADER.pack(m.timestamp, m.source, kind) + body)
