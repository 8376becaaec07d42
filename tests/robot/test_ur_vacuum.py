"""Vacuum sensing on the UR5e cells (``ur5e.vacuum_input``): the digital inputs decoded
from recorded robot states, the action split into three programs at the seal and the
release, the configuration, the envelope and the loopback refusing input reads in a
program, and runs over the loopback sockets where the vacuum input finds a missed seal
before the lift and a drop during the carry."""
from __future__ import annotations

import json
import struct
from pathlib import Path

import numpy as np
import pytest

from app.cli import main
from app.config import load_config
from planning.actions import Action
from planning.arm.phases import plan_action
from planning.arm.tool import DEFAULT_TOOL
from planning.case_io import resolve_case
from planning.cost import RobotTimeModel
from planning.errors import BadInputError
from robot.errors import EnvelopeViolation
from robot.ur import primary
from robot.ur.envelope import check_program
from robot.ur.envelope import SafetyEnvelope
from robot.ur.loopback import LoopbackController
from robot.ur.loopback_world import LoopbackUR5e, LoopbackWorld, WorldCamera
from robot.ur.script import (CARRY_PART, RELEASE_PART, SEAL_PART, SuctionIO, action_program,
                             action_programs)
from robot.ur.settings import UR5eSettings, VacuumInput

FIXTURES = Path(__file__).resolve().parents[3] / "shared" / "fixtures" / "ur"
#: Recordings with the e-Series masterboard layout (the CB-era packet has another).
ESERIES = ("robot_state_ursim58.bin", "robot_state_eseries_716.hex")
NO_WAIT = "recovery:\n  backoff_s: 0.0\n  backoff_max_s: 0.0\n"
SENSED = NO_WAIT + "ur5e:\n  vacuum_input: 0\n  vacuum_settle_s: 0.2\n"


def fixture_bytes(name: str) -> bytes:
    path = FIXTURES / name
    if not path.is_file():
        pytest.skip(f"recorded UR packets ({path}) are not present")
    raw = path.read_bytes()
    return bytes.fromhex(raw.decode().strip()) if name.endswith(".hex") else raw


def _sub_packages(payload: bytes) -> dict[int, tuple[int, int]]:
    """``{subtype: (offset of its body in payload, body length)}``."""
    out, pos = {}, 0
    while pos < len(payload):
        size, sub = struct.unpack_from(">IB", payload, pos)
        out[sub] = (pos + 5, size - 5)
        pos += size
    return out


# ----------------------------------------------------------------- primary decoding
@pytest.mark.parametrize("name", ESERIES)
def test_recorded_states_carry_the_digital_inputs_in_the_masterboard_data(name):
    """The recordings (URSim, nothing wired): the masterboard data's first word, the
    digital inputs, is 0, so no vacuum input reads a seal at its high level and every one
    does at its low level; the tool data (type 2, 32 bytes) carries no digital inputs:
    it decodes completely as analog ranges and inputs, voltage, output voltage, current,
    temperature and the tool mode (253, RUNNING)."""
    kind, payload = primary.split_messages(fixture_bytes(name))[0][0]
    state = primary.parse_robot_state(payload)
    assert state.masterboard.digital_inputs == 0 and state.masterboard.safety_mode == 1
    for pin, tool in ((0, True), (1, True), (0, False), (7, False)):
        assert not VacuumInput(pin, tool, True).sealed(state.masterboard.digital_inputs)
        assert VacuumInput(pin, tool, False).sealed(state.masterboard.digital_inputs)
    at, length = _sub_packages(payload)[2]
    assert length == struct.calcsize(">bbddfBffB") == 32
    *_, tool_mode = struct.unpack_from(">bbddfBffB", payload, at)
    assert tool_mode == 253


@pytest.mark.parametrize("name", ESERIES)
@pytest.mark.parametrize("pin, tool, bit", [(0, True, 16), (1, True, 17), (0, False, 0),
                                            (5, False, 5)])
def test_an_input_set_in_a_recorded_state_is_read_at_its_bit(name, pin, tool, bit):
    """The recorded bytes with one bit of the digital-input word set (tool inputs at
    bits 16-17, standard ones at 0-7): exactly that input reads high, the outputs and the
    rest of the state decode as recorded."""
    kind, payload = primary.split_messages(fixture_bytes(name))[0][0]
    at, _ = _sub_packages(payload)[primary.SUB_MASTERBOARD]
    edited = payload[:at] + struct.pack(">I", 1 << bit) + payload[at + 4:]
    before, after = primary.parse_robot_state(payload), primary.parse_robot_state(edited)
    assert primary.input_bit(pin, tool) == bit
    assert after.masterboard.digital_inputs == 1 << bit
    assert after.masterboard.digital_outputs == before.masterboard.digital_outputs
    np.testing.assert_array_equal(after.joints.q_actual, before.joints.q_actual)
    assert VacuumInput(pin, tool).sealed(after.masterboard.digital_inputs)
    others = [(p, t) for p, t in ((0, True), (1, True), (0, False), (5, False)) if
              (p, t) != (pin, tool)]
    assert not any(VacuumInput(p, t).sealed(after.masterboard.digital_inputs) for p, t in others)


# ----------------------------------------------------------------- configuration
def test_the_vacuum_settings_load_and_bad_ones_name_their_field(tmp_path):
    p = tmp_path / "cell.yaml"
    p.write_text("ur5e: {vacuum_input: 3, vacuum_input_tool: false, vacuum_active_level: "
                 "false, vacuum_settle_s: 0.8, suction_pin: 1, suction_on_value: false}\n")
    s = load_config(p).ur5e
    assert s.vacuum() == VacuumInput(3, False, False) and s.vacuum_settle_s == 0.8
    assert s.vacuum().bit == 3 and s.vacuum().sealed(0) and not s.vacuum().sealed(1 << 3)
    assert SuctionIO(s.suction_pin, s.suction_tool_output, s.suction_on_value).command(True) \
        == "set_tool_digital_out(1, False)"
    assert UR5eSettings().vacuum() is None
    for text, field in [("ur5e: {vacuum_input: 2}\n", "ur5e.vacuum_input"),
                        ("ur5e: {vacuum_input: 8, vacuum_input_tool: false}\n",
                         "ur5e.vacuum_input"),
                        ("ur5e: {vacuum_input: -1}\n", "ur5e.vacuum_input"),
                        ("ur5e: {vacuum_input: 0.5}\n", "ur5e.vacuum_input"),
                        ("ur5e: {vacuum_settle_s: 6.0}\n", "ur5e.vacuum_settle_s"),
                        ("ur5e: {vacuum_active_level: 1}\n", "ur5e.vacuum_active_level"),
                        ("ur5e: {suction_pin: 2}\n", "ur5e.suction_pin"),
                        ("ur5e: {suction_on_value: high}\n", "ur5e.suction_on_value")]:
        p.write_text(text)
        with pytest.raises(BadInputError) as err:
            load_config(p)
        assert err.value.field == field, text


# ----------------------------------------------------------------- the split programs
def _phases(kind: str):
    case = resolve_case("demo")
    model = RobotTimeModel()
    i = next(k for k, o in enumerate(case.objects) if (o.push_only if kind == "push"
                                                        else o.can_pick))
    action = Action.push(i, np.stack([case.start[i], case.goal[i]])) if kind == "push" \
        else Action.pick_place(i, case.start[i], case.goal[i])
    return (plan_action(action, case, model), model.home_joints_for(case.workspace),
            model.home_yaw_for(case.workspace))


@pytest.mark.parametrize("kind", ["pick", "push"])
def test_the_three_programs_are_the_single_program_cut_at_the_seal_and_the_release(kind):
    phases, q, yaw = _phases(kind)
    T = DEFAULT_TOOL.T_flange_tcp()
    payloads = ("set_payload(0.2, [0, 0, 0.05])", "set_payload(0.3, [0, 0, 0.07])")
    one = action_program("one", phases, T, SuctionIO(), q, yaw, payloads, (0.003, 0.01))
    parts = action_programs(phases, T, SuctionIO(), q, yaw, payloads, (0.003, 0.01))
    assert [p.label for p in parts] == [SEAL_PART, CARRY_PART, RELEASE_PART]
    assert one.split("\n")[3:-2] == [line for p in parts for line in p.body]
    seal, carry, rest = parts
    assert seal.phases[-1] == "suction_on" and rest.phases[0] == "release"
    assert carry.phases == (("drag",) if kind == "push" else ("lift", "transfer", "place"))
    # each starts with set_tcp and the payload of what the cup holds then
    assert [p.head[1].strip() for p in parts] == [payloads[0], payloads[1], payloads[1]]
    assert seal.body[-3:] == ("  set_tool_digital_out(0, True)", "  sleep(0.3000)",
                              f"  {payloads[1]}")
    assert not any("digital_out" in line for line in carry.body)
    # where a fault seen at a tool position happened
    assert carry.phase_at(carry.waypoints[-1]) == carry.phases[-1]
    mid = (carry.waypoints[0] + carry.waypoints[1]) / 2
    assert carry.phase_at(mid) == carry.phases[0]


@pytest.mark.parametrize("statement", [
    "get_tool_digital_in(0)", "x = get_standard_digital_in(0)",
    "while get_tool_digital_in(0) != True:", "halt", "thread watch():",
    "get_digital_in(0)"])
def test_input_reads_and_control_flow_stay_refused(statement):
    """The vacuum is read from the robot state, not in URScript: the envelope's grammar
    and the loopback's interpreter learned no statement for it."""
    text = f"def p():\n  {statement}\nend\n"
    with pytest.raises(EnvelopeViolation) as err:
        check_program(text, SafetyEnvelope(), np.zeros(6), 0.0)
    assert "not checkable" in err.value.what and err.value.line == 2
    with LoopbackController(state_hz=0.0, realtime_hz=0.0) as controller:
        controller._receive_script(text)
        assert not controller.executed and controller._program_thread is None


# ----------------------------------------------------------------- over the sockets
def _robot(vacuum: VacuumInput | None, driver_level: bool | None = None):
    """A loopback cell whose world drives ``vacuum``; the driver reads it at
    ``driver_level`` (default: the world's)."""
    case = resolve_case("demo")
    model = RobotTimeModel()
    world = LoopbackWorld(case, table_z=model.table_z, vacuum=vacuum)
    controller = LoopbackController(q_start=model.home_joints_for(case.workspace),
                                    world=world, state_hz=20.0, realtime_hz=0.0).start()
    robot = LoopbackUR5e(case, controller, world, time_model=model,
                         camera=WorldCamera(world))
    if driver_level is not None:
        robot.vacuum = VacuumInput(vacuum.pin, vacuum.tool, driver_level)
    return case, robot


def _pick(case):
    i = next(k for k, o in enumerate(case.objects) if o.can_pick)
    return i, Action.pick_place(i, case.start[i], case.goal[i])


@pytest.mark.parametrize("vacuum", [None, VacuumInput(0), VacuumInput(4, False, False)])
def test_programs_per_action_and_the_input_the_world_drives(vacuum):
    """Without an input one program per action, as before; with one, three, the input at
    its active level exactly while the object is on the cup (also a standard input
    that is low while sealed)."""
    case, robot = _robot(vacuum)
    try:
        i, action = _pick(case)
        robot.connect()
        robot.home()
        sealed = []
        world = robot.world
        on_motion = world.on_motion

        def record(T):
            on_motion(T)
            sealed.append((world.held is not None,
                           robot.vacuum is not None and robot.vacuum.sealed(
                               robot.controller._inputs())))

        world.on_motion = record
        start = len(robot.controller.scripts)
        robot.execute(action)
        names = [s.split("(")[0][4:] for s in robot.controller.scripts[start:]
                 if s.startswith("def ")]
        labels = [n.rsplit("_", 1)[0] for n in names]
        if vacuum is None:
            assert labels == ["remp_action"] and not any(s for _, s in sealed)
            assert robot.controller._inputs() == 0
        else:
            assert labels == ["remp_action", "remp_carry", "remp_release"]
            assert [h for h, _ in sealed] == [s for _, s in sealed] and any(h for h, _ in sealed)
            np.testing.assert_allclose(world.poses[i], case.goal[i], atol=1e-4)
    finally:
        robot.close()


def test_an_input_that_reads_sealed_with_the_cup_off_is_bad_input():
    """The driver expects the opposite level from the world's sensor: before anything
    of the action moves, exit 2 naming ur5e.vacuum_input."""
    case, robot = _robot(VacuumInput(0, True, True), driver_level=False)
    try:
        robot.connect()
        robot.home()
        q = robot.joints()
        with pytest.raises(BadInputError) as err:
            robot.execute(_pick(case)[1])
        assert err.value.field == "ur5e.vacuum_input" and "with the cup off" in str(err.value)
        np.testing.assert_allclose(robot.joints(), q)
    finally:
        robot.close()


def _run(tmp_path, inject, config_text=SENSED):
    config = tmp_path / "config.yaml"
    config.write_text(config_text)
    out = tmp_path / "run"
    code = main(["run", "--robot", "ur5e-loopback", "--case", "demo", "--perception", "truth",
                 "--no-images", "--inject", inject, "--config", str(config), "--out", str(out),
                 "--yes"])
    events = [json.loads(line) for line in (out / "events.jsonl").read_text().splitlines()]
    return code, json.loads((out / "summary.json").read_text()), events


def test_a_missed_seal_is_found_by_the_vacuum_input_before_the_lift(tmp_path):
    """The done-when check: ``--inject suction_miss@1`` with ``ur5e.vacuum_input`` is a
    ``suction_miss`` fault of the seal phase, detected by the vacuum input, the object
    where it was (not lifted); recovered, and the run solves the case."""
    code, summary, events = _run(tmp_path, "suction_miss@1")
    assert code == 0 and summary["solved"]
    fault = next(e for e in events if e["event"] == "fault")
    assert fault["kind"] == "suction_miss" and fault["injected"] == "suction_miss"
    assert fault["detected_by"] == "vacuum_input" and fault["phase"] == "suction_on"
    assert "vacuum input (tool input 0, high while sealed)" in fault["message"]
    assert "not lifted" in fault["message"]
    recovery = next(e for e in events if e["event"] == "recovery")
    assert recovery["outcome"] == "replanned" and recovery["kind"] == "suction_miss"
    started = next(e for e in events if e["event"] == "action_started")
    assert recovery["true_poses"][fault["object"]] == pytest.approx(started["path"][0],
                                                                    abs=1e-6)
    assert not any(e["event"] == "fault" and e["kind"] == "off_pose" for e in events)


@pytest.mark.parametrize("attempt, phase", [(1, "drag"), (2, "transfer")])
def test_a_drop_is_found_by_the_vacuum_input_during_the_carry(tmp_path, attempt, phase):
    """``--inject drop@N``: the object falls during the drag or the transfer; the vacuum
    input's loss stops the program there, a ``drop`` fault naming the phase and where the
    cup was; recovered, solved."""
    code, summary, events = _run(tmp_path, f"drop@{attempt}")
    assert code == 0 and summary["solved"]
    fault = next(e for e in events if e["event"] == "fault")
    assert fault["kind"] == "drop" and fault["injected"] == "drop" and fault["index"] == \
        attempt - 1
    assert fault["detected_by"] == "vacuum_input" and fault["phase"] == phase
    assert len(fault["at_xyz"]) == 3 and f"during the {phase}" in fault["message"]
    recovery = next(e for e in events if e["event"] == "recovery")
    assert recovery["outcome"] == "replanned"
    assert [e["kind"] for e in events if e["event"] == "fault"] == ["drop"]


def test_without_a_vacuum_input_a_drop_is_found_by_the_next_observation(tmp_path):
    """What is not detected without ``ur5e.vacuum_input``: the action finishes, the
    object lies where it fell, the observation after it is an ``off_pose`` fault."""
    code, summary, events = _run(tmp_path, "drop@2", config_text=NO_WAIT)
    assert code == 0 and summary["solved"]
    finished = [e for e in events if e["event"] == "action_finished"]
    assert finished[1]["injected"]["kind"] == "drop"
    fault = next(e for e in events if e["event"] == "fault")
    assert fault["kind"] == "off_pose" and fault["injected"] == "drop"
    assert finished[1]["injected"]["object"] in fault["objects"]


def test_a_watch_sees_the_states_of_its_program_and_a_broken_one_is_a_fault():
    """``PrimaryClient.run_program(watch=...)``: the watch is called with the robot states
    that arrive while its program runs (not before its STARTED message); a fault it
    returns, or an error it raises, is the program's fault."""
    from robot.errors import RobotFault
    from robot.ur.primary_client import PrimaryClient

    with LoopbackController(state_hz=0.0, realtime_hz=0.0) as controller:
        client = PrimaryClient("127.0.0.1", controller.ports["primary"]).connect()
        try:
            seen = []
            text = "def w1():\n  sleep(0.1)\nend\n"
            client.run_program("w1", text, 2.0, 5.0, watch=lambda st: seen.append(st))
            assert len(seen) >= 1  # the state sent just before STOPPED
            with pytest.raises(RobotFault, match="seal gone"):
                client.run_program("w2", text.replace("w1", "w2"), 2.0, 5.0,
                                   watch=lambda st: RobotFault("seal gone"))
            with pytest.raises(RobotFault, match="its watch failed"):
                client.run_program("w3", text.replace("w1", "w3"), 2.0, 5.0,
                                   watch=lambda st: 1 / 0)
            n = len(seen)
            client.run_program("w4", text.replace("w1", "w4"), 2.0, 5.0)
            assert len(seen) == n  # no watch: nothing called
        finally:
            client.close()
