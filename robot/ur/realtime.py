"""Real-time interface messages (port 30003 / 30013, 500 Hz on e-Series): parsing and
encoding.

A message is ``int32 size`` (the whole message, these 4 bytes included) followed by
big-endian doubles. The layout has grown across firmware: 1108 bytes on 5.0-5.3, 1116 on
5.4-5.9 (``safety_status`` added), 1220 on 5.10 and later (payload fields). The parser
reads the fields the message is long enough to hold and skips the rest by the size, so
a longer future layout still parses; one too short for the core fields is an error.

Offsets (bytes from the start of the message, ``4 + 8 * index``) follow the table in
``../shared/reference/ur-protocol.md`` section 2.
"""
from __future__ import annotations

import struct
from dataclasses import dataclass

import numpy as np

from robot.errors import ProtocolError

#: Message lengths of the known firmware layouts (bytes).
LENGTH_5_0 = 1108
LENGTH_5_4 = 1116
LENGTH_5_10 = 1220

#: Largest message accepted (bytes).
MAX_MESSAGE_SIZE = 1 << 14

#: ``name -> (byte offset, count)`` of the fields decoded here.
FIELDS: dict[str, tuple[int, int]] = {
    "time": (4, 1),
    "q_target": (12, 6),
    "qd_target": (60, 6),
    "q_actual": (252, 6),
    "qd_actual": (300, 6),
    "current_actual": (348, 6),
    "tool_vector_actual": (444, 6),
    "tcp_speed_actual": (492, 6),
    "tcp_force": (540, 6),
    "tool_vector_target": (588, 6),
    "digital_inputs": (684, 1),
    "robot_mode": (756, 1),
    "joint_modes": (764, 6),
    "safety_mode": (812, 1),
    "speed_scaling": (940, 1),
    "digital_outputs": (1044, 1),
    "program_state": (1052, 1),
    "safety_status": (1108, 1),
}

#: The fields every supported layout holds; a message too short for them is refused.
_CORE_END = FIELDS["program_state"][0] + 8

_SIZE = struct.Struct(">i")


@dataclass(frozen=True)
class RealtimeState:
    """One decoded real-time message (base frame; SI units).

    Attributes:
        size: the message length (bytes), which tells the firmware layout.
        time: controller time since start (s).
        q_target, qd_target, q_actual, qd_actual: ``(6,)`` joint angles (rad) and speeds
            (rad/s).
        current_actual: ``(6,)`` joint currents (A).
        tool_vector_actual, tool_vector_target: ``(6,)`` tool pose: x, y, z (m), rotation
            vector (rad).
        tcp_speed_actual: ``(6,)`` tool speed (m/s, rad/s).
        tcp_force: ``(6,)`` generalised tool force (N, Nm).
        digital_inputs, digital_outputs: the bit masks (sent as doubles).
        robot_mode: 7 = RUNNING.
        joint_modes: ``(6,)`` (253 RUNNING).
        safety_mode: 1 NORMAL, 3 PROTECTIVE_STOP, ...
        speed_scaling: 0..1.
        program_state: the controller's program state code.
        safety_status: as ``safety_mode``, ``None`` before firmware 5.4 (1108-byte layout).
    """

    size: int
    time: float
    q_target: np.ndarray
    qd_target: np.ndarray
    q_actual: np.ndarray
    qd_actual: np.ndarray
    current_actual: np.ndarray
    tool_vector_actual: np.ndarray
    tcp_speed_actual: np.ndarray
    tcp_force: np.ndarray
    tool_vector_target: np.ndarray
    digital_inputs: int
    robot_mode: int
    joint_modes: np.ndarray
    safety_mode: int
    speed_scaling: float
    digital_outputs: int
    program_state: int
    safety_status: int | None


_INTEGER_FIELDS = {"digital_inputs", "robot_mode", "safety_mode", "digital_outputs",
                   "program_state", "safety_status"}


def split_messages(buffer: bytes) -> tuple[list[RealtimeState], bytes]:
    """Decode the complete messages at the front of ``buffer``; returns them and the
    incomplete rest (to prepend to the next read). Raises :class:`ProtocolError` on a
    size field that cannot be right."""
    out = []
    pos = 0
    while len(buffer) - pos >= _SIZE.size:
        size = _SIZE.unpack_from(buffer, pos)[0]
        if size < _CORE_END or size > MAX_MESSAGE_SIZE:
            raise ProtocolError(f"real-time message at byte {pos}: field 'size' = {size} is "
                                f"outside {_CORE_END}..{MAX_MESSAGE_SIZE}")
        if len(buffer) - pos < size:
            break
        out.append(parse(bytes(buffer[pos:pos + size])))
        pos += size
    return out, bytes(buffer[pos:])


def parse(message: bytes) -> RealtimeState:
    """Decode one whole real-time message (its size field included)."""
    if len(message) < _SIZE.size:
        raise ProtocolError("real-time message: size field is cut off")
    size = _SIZE.unpack_from(message)[0]
    if size != len(message) or size < _CORE_END:
        raise ProtocolError(f"real-time message: field 'size' = {size} for {len(message)} "
                            f"bytes (at least {_CORE_END} needed)")
    values = {}
    for name, (offset, count) in FIELDS.items():
        if offset + 8 * count > size:
            values[name] = None
            continue
        v = struct.unpack_from(f">{count}d", message, offset)
        if name in _INTEGER_FIELDS:
            values[name] = int(round(v[0]))
        elif name == "joint_modes":
            values[name] = np.rint(v).astype(int)
        elif count == 1:
            values[name] = float(v[0])
        else:
            values[name] = np.array(v)
    return RealtimeState(size=size, **values)


def encode(state: RealtimeState, length: int = LENGTH_5_10) -> bytes:
    """A real-time message of ``length`` bytes (one of the known layouts, or longer)
    holding ``state``'s fields; the fields not decoded here are zero."""
    if length < _CORE_END or (length - 4) % 8:
        raise ValueError(f"length must be 4 + 8 k >= {_CORE_END}, got {length}")
    buf = bytearray(length)
    _SIZE.pack_into(buf, 0, length)
    for name, (offset, count) in FIELDS.items():
        if offset + 8 * count > length:
            continue
        value = getattr(state, name)
        if value is None:
            continue
        struct.pack_into(f">{count}d", buf, offset,
                         *np.asarray(value, dtype=float).reshape(count))
    return bytes(buf)
