"""UR wire formats against bytes recorded from real controllers, and round trips."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from robot.errors import ProtocolError
from robot.ur import primary, realtime

FIXTURES = Path(__file__).resolve().parents[3] / "shared" / "fixtures" / "ur"

#: Decimal places of the fixture values quoted in its README.
QUOTED_DECIMALS_Q = 4
QUOTED_DECIMALS_POSE = 5


def fixture_bytes(name: str) -> bytes:
    path = FIXTURES / name
    if not path.is_file():
        pytest.skip(f"recorded UR packets ({path}) are not present")
    raw = path.read_bytes()
    return bytes.fromhex(raw.decode().strip()) if name.endswith(".hex") else raw


def test_ursim58_robot_state_decodes_to_its_known_values():
    raw = fixture_bytes("robot_state_ursim58.bin")
    messages, rest = primary.split_messages(raw)
    assert rest == b"" and len(messages) == 1
    kind, payload = messages[0]
    assert kind == primary.ROBOT_STATE and len(payload) + 5 == 1386
    state = primary.decode(kind, payload)
    assert state.sizes == [(0, 47), (1, 251), (4, 101), (5, 225), (9, 53), (3, 75), (2, 37),
                           (6, 445), (7, 61), (8, 9), (10, 43), (11, 26), (12, 8)]
    assert state.robot_mode.robot_mode == primary.ROBOT_MODE_RUNNING
    assert state.robot_mode.robot_mode_name == "RUNNING"
    assert state.robot_mode.target_speed_fraction == pytest.approx(0.97, abs=0.01)
    np.testing.assert_allclose(state.joints.q_actual,
                               [-1.6007, -1.7271, -2.2030, -0.8080, 1.5951, -0.0310],
                               atol=0.5 * 10 ** -QUOTED_DECIMALS_Q)
    np.testing.assert_allclose(state.cartesian.tcp_pose,
                               [-0.14397, -0.43562, 0.20203, -0.00122, 3.11628, 0.03889],
                               atol=0.5 * 10 ** -QUOTED_DECIMALS_POSE)
    np.testing.assert_array_equal(state.cartesian.tcp_offset, np.zeros(6))
    # the UR5e's DH parameters, as the kinematics sub-package carries them
    np.testing.assert_allclose(state.kinematics.d, [0.1625, 0, 0, 0.1333, 0.0997, 0.0996],
                               atol=1e-4)
    np.testing.assert_allclose(state.kinematics.a, [0, -0.425, -0.3922, 0, 0, 0], atol=1e-4)
    assert state.masterboard.safety_mode == primary.SAFETY_NORMAL
    # the sub-packages not decoded here are kept raw, with their sizes
    assert set(state.unparsed) == {9, 2, 6, 7, 8, 10, 11, 12}
    assert len(state.unparsed[6]) == 440


def test_periodic_eseries_state_has_no_kinematics():
    raw = fixture_bytes("robot_state_eseries_716.hex")
    (kind, payload), = primary.split_messages(raw)[0]
    state = primary.decode(kind, payload)
    assert len(raw) == 716 and kind == primary.ROBOT_STATE
    assert state.kinematics is None and 6 not in state.unparsed
    assert state.robot_mode is not None and state.joints is not None
    assert np.all(np.abs(state.joints.q_actual) < 2 * np.pi)


def test_old_cb_packet_parses_without_error():
    """A CB-era packet: its robot mode sub-package is shorter than the e-Series layout,
    so it is kept raw instead of being misread."""
    raw = fixture_bytes("urx_packet.bin")
    messages, rest = primary.split_messages(raw)
    assert messages and rest == b""
    state = primary.decode(*messages[0])
    assert state.robot_mode is None and primary.SUB_ROBOT_MODE in state.unparsed
    assert sum(size for _, size in state.sizes) + 5 == len(raw)


def test_stream_reassembles_messages_split_across_reads():
    raw = fixture_bytes("robot_state_ursim58.bin")
    key = primary.encode_robot_message(primary.KeyMessage(7, -3, 0, 0, "PROGRAM_XXX_STARTED",
                                                          "move_3"))
    stream = raw + key + raw
    rng = np.random.default_rng(0)
    cuts = np.sort(rng.choice(np.arange(1, len(stream)), size=40, replace=False))
    got, pending = [], b""
    for chunk in np.split(np.frombuffer(stream, dtype=np.uint8), cuts):
        messages, pending = primary.split_messages(pending + chunk.tobytes())
        got += messages
    assert pending == b""
    assert [k for k, _ in got] == [primary.ROBOT_STATE, primary.ROBOT_MESSAGE,
                                   primary.ROBOT_STATE]
    assert primary.decode(*got[1]).text == "move_3"


@pytest.mark.parametrize("size", [0, 4, primary.MAX_MESSAGE_SIZE + 1])
def test_impossible_message_size_is_a_protocol_error(size):
    bad = size.to_bytes(4, "big", signed=True) + bytes([16]) + bytes(8)
    with pytest.raises(ProtocolError, match="field 'size'"):
        primary.split_messages(bad)


def test_sub_package_running_past_its_message_is_a_protocol_error():
    body = (500).to_bytes(4, "big") + bytes([1]) + bytes(20)
    with pytest.raises(ProtocolError, match="sub-package 1 .* field 'size'"):
        primary.parse_robot_state(body)


def test_robot_state_round_trip():
    state = primary.RobotState(
        robot_mode=primary.RobotModeData(123, True, True, True, False, True, False, False,
                                         7, 0, 0.5, 0.25, 1.0),
        joints=primary.JointData(q_actual=np.linspace(-1, 1, 6), q_target=np.zeros(6),
                                 qd_actual=np.full(6, 0.1), current=np.ones(6),
                                 voltage=np.full(6, 48.0), motor_temperature=np.full(6, 30.0),
                                 joint_mode=np.full(6, 253)),
        cartesian=primary.CartesianInfo(np.array([0.1, -0.4, 0.3, 0.0, 3.14, 0.0]), np.zeros(6)),
        masterboard=primary.MasterboardData(5, 2, primary.SAFETY_PROTECTIVE_STOP),
        unparsed={42: b"future"})
    (kind, payload), = primary.split_messages(primary.encode_robot_state(state))[0]
    back = primary.decode(kind, payload)
    assert back.robot_mode == state.robot_mode
    for name in ("q_actual", "qd_actual", "joint_mode"):
        np.testing.assert_allclose(getattr(back.joints, name), getattr(state.joints, name))
    np.testing.assert_array_equal(back.cartesian.tcp_pose, state.cartesian.tcp_pose)
    assert back.masterboard == state.masterboard
    assert back.unparsed == {42: b"future"}


@pytest.mark.parametrize("message", [
    primary.VersionMessage(1, -2, "URControl", 5, 8, 2, 11730, "04-10-2025, 00:25:33"),
    primary.KeyMessage(2, -3, 0, 0, "PROGRAM_XXX_STOPPED", "remp_move_12"),
    primary.RuntimeExceptionMessage(3, -3, 3, 1, "compile_error_name_not_found:txtmsg:"),
    primary.ErrorCodeMessage(4, -3, 209, 0, 2, 0, 0, "C209A0"),
    primary.SafetyModeMessage(5, -3, 1, 0, primary.SAFETY_PROTECTIVE_STOP, 0, 0),
    primary.TextMessage(6, -3, "DONE 12"),
    primary.RawRobotMessage(7, -3, 99, b"\x01\x02"),
])
def test_robot_message_round_trip(message):
    (kind, payload), = primary.split_messages(primary.encode_robot_message(message))[0]
    assert kind == primary.ROBOT_MESSAGE
    assert primary.decode(kind, payload) == message


def test_truncated_robot_message_is_a_protocol_error():
    full = primary.encode_robot_message(primary.ErrorCodeMessage(4, -3, 209, 0, 2, 0, 0, ""))
    payload = primary.split_messages(full)[0][0][1][:-6]
    with pytest.raises(ProtocolError, match="type 6"):
        primary.parse_robot_message(payload)


def _realtime_state(safety_status=1) -> realtime.RealtimeState:
    rng = np.random.default_rng(3)
    six = {n: rng.uniform(-1, 1, 6) for n in ("q_target", "qd_target", "q_actual", "qd_actual",
                                             "current_actual", "tool_vector_actual",
                                             "tcp_speed_actual", "tcp_force",
                                             "tool_vector_target")}
    return realtime.RealtimeState(size=0, time=12.5, digital_inputs=5, robot_mode=7,
                                  joint_modes=np.full(6, 253), safety_mode=1,
                                  speed_scaling=0.8, digital_outputs=2, program_state=2,
                                  safety_status=safety_status, **six)


@pytest.mark.parametrize("length", [realtime.LENGTH_5_0, realtime.LENGTH_5_4,
                                    realtime.LENGTH_5_10, realtime.LENGTH_5_10 + 80])
def test_realtime_layouts_round_trip(length):
    """Every firmware layout parses by its size; fields it cannot hold come back None,
    and a layout longer than any known one still parses its known prefix."""
    state = _realtime_state()
    back = realtime.parse(realtime.encode(state, length))
    assert back.size == length
    np.testing.assert_array_equal(back.q_actual, state.q_actual)
    np.testing.assert_array_equal(back.tool_vector_actual, state.tool_vector_actual)
    assert (back.robot_mode, back.safety_mode, back.speed_scaling, back.digital_outputs) == (
        7, 1, 0.8, 2)
    assert back.safety_status == (None if length == realtime.LENGTH_5_0 else 1)


def test_realtime_stream_and_bad_sizes():
    one = realtime.encode(_realtime_state(), realtime.LENGTH_5_4)
    states, rest = realtime.split_messages(one + one + one[:100])
    assert len(states) == 2 and rest == one[:100]
    with pytest.raises(ProtocolError, match="field 'size'"):
        realtime.split_messages((12).to_bytes(4, "big") + bytes(8))
    with pytest.raises(ProtocolError, match="field 'size'"):
        realtime.parse(one[:-8])
