"""The suction tool as configured (``tool:``): its TCP and payload in every program sent
and in the envelope's check, the suction clearances derived from the cup, the simulator's
cup link."""
from __future__ import annotations

import json
import re

import numpy as np
import pytest
import yaml

from app.config import load_config
from planning.actions import Action
from planning.arm.kinematics import fk
from planning.arm.mounts import T_flange_tool
from planning.arm.phases import plan_action
from planning.arm.tool import (DEFAULT_TOOL, GENERATOR_SPARE_M, PERCEPTION_SPARE_M, Tool,
                               suction_clearance)
from planning.case_io import resolve_case
from planning.cost import RobotTimeModel
from planning.errors import BadInputError
from robot.errors import EnvelopeViolation
from robot.suction_model import SuctionModel
from robot.ur.envelope import SafetyEnvelope, check_program
from robot.ur.script import action_program, payload_statement, urscript_pose

_TCP_LINE = re.compile(r"^\s*set_tcp\((p\[[^\]]*\])\)\s*$", re.M)
_PAYLOAD_LINE = re.compile(r"^\s*(set_payload|set_target_payload)\(.*\)\s*$", re.M)


# ----------------------------------------------------------------- the tool and its payload
def test_default_tool_is_todays_nominal_tcp_with_no_payload():
    np.testing.assert_array_equal(DEFAULT_TOOL.T_flange_tcp(), T_flange_tool())
    assert not DEFAULT_TOOL.sends_payload
    assert load_config(None).tool == DEFAULT_TOOL


def test_payload_of_the_tool_and_of_the_tool_with_a_held_object():
    tool = Tool(tcp_xyz_m=(0.0, 0.01, 0.12), mass_kg=0.8, cog_m=(0.0, 0.0, 0.04))
    alone = tool.payload()
    assert alone.mass_kg == 0.8 and alone.cog_m == (0.0, 0.0, 0.04)
    assert tool.payload(0.0) == alone  # a held object of unknown mass: the tool alone
    held = tool.payload(0.2)
    assert held.mass_kg == pytest.approx(1.0)
    # the object's mass at the cup tip, weighted with the tool's
    np.testing.assert_allclose(held.cog_m, [0.0, 0.2 * 0.01, 0.8 * 0.04 + 0.2 * 0.12],
                               atol=1e-12)


def test_tcp_pose_from_roll_pitch_yaw():
    tool = Tool(tcp_xyz_m=(0.01, 0.0, 0.15), tcp_rpy_deg=(0.0, 0.0, 90.0))
    T = tool.T_flange_tcp()
    np.testing.assert_allclose(T[:3, 3], [0.01, 0.0, 0.15])
    np.testing.assert_allclose(T[:3, 0], [0.0, 1.0, 0.0], atol=1e-12)  # x turned onto y
    np.testing.assert_allclose(T[:3, 2], [0.0, 0.0, 1.0], atol=1e-12)


@pytest.mark.parametrize("section, field", [
    ({"tcp_xyz_m": [0.0, 0.0, -0.1]}, "tool.tcp_xyz_m"),
    ({"tcp_xyz_m": [0.0, 0.0, 0.9]}, "tool.tcp_xyz_m"),
    ({"tcp_xyz_m": [0.0, 0.1]}, "tool.tcp_xyz_m"),
    ({"tcp_rpy_deg": [0.0, "x", 0.0]}, "tool.tcp_rpy_deg"),
    ({"mass_kg": 7.5}, "tool.mass_kg"),
    ({"mass_kg": -1.0}, "tool.mass_kg"),
    ({"cog_m": [0.0, 0.0, 2.0]}, "tool.cog_m"),
    ({"tcp_rpy_deg": [0.0, 85.0, 0.0]}, "tool.tcp_rpy_deg"),   # the cup's axis past 80 deg
    ({"tcp": [0, 0, 0.1]}, "tool.tcp"),
])
def test_bad_tool_values_name_the_file_and_field(tmp_path, section, field):
    path = tmp_path / "cell.yaml"
    path.write_text(yaml.safe_dump({"tool": section}))
    with pytest.raises(BadInputError) as info:
        load_config(str(path))
    assert info.value.field == field and str(path) in str(info.value)
    assert "\n" not in str(info.value)


def test_payload_statement_follows_the_polyscope_version():
    p = Tool(mass_kg=0.5, cog_m=(0.0, 0.0, 0.03)).payload()
    assert payload_statement(p, (5, 12, 6)) == \
        "set_target_payload(0.500000, [0.000000, 0.000000, 0.030000])"
    assert payload_statement(p, (5, 10, 0)).startswith("set_target_payload(")
    assert payload_statement(p, (5, 9, 4)).startswith("set_payload(")
    assert payload_statement(p, None).startswith("set_payload(")


# ----------------------------------------------------------------- programs and envelope
def _action_text(tool: Tool, payloads=None) -> str:
    case = resolve_case("demo")
    model = RobotTimeModel()
    obj = next(i for i, o in enumerate(case.objects) if o.can_pick)
    phases = plan_action(Action.pick_place(obj, case.start[obj], case.goal[obj]), case, model)
    return action_program("remp_action_0", phases, tool.T_flange_tcp(),
                          q_start=model.home_joints_for(case.workspace), payloads=payloads)


def test_action_program_sets_the_configured_tcp_and_payloads():
    tool = Tool(tcp_xyz_m=(0.0, 0.0, 0.12), mass_kg=0.8, cog_m=(0.0, 0.0, 0.04))
    alone, held = (payload_statement(tool.payload(m), (5, 12, 6)) for m in (None, 0.3))
    text = _action_text(tool, (alone, held))
    lines = [line.strip() for line in text.splitlines()]
    assert lines[1] == f"set_tcp({urscript_pose(tool.T_flange_tcp())})"
    assert "0.120000" in lines[1]
    assert lines[2] == alone
    on = next(k for k, line in enumerate(lines) if line.startswith("set_tool_digital_out(0, True"))
    off = next(k for k, line in enumerate(lines) if line.startswith("set_tool_digital_out(0, False"))
    assert lines[on + 1].startswith("sleep(") and lines[on + 2] == held
    assert lines[off + 1].startswith("sleep(") and lines[off + 2] == alone
    # without payloads (no tool mass configured): no payload statement at all
    plain = _action_text(tool)
    assert not _PAYLOAD_LINE.search(plain)


def test_split_programs_carry_the_tool_and_the_held_object():
    """With a vacuum input each action is three programs (seal, carry, release): each
    starts with the configured TCP and the payload of what the cup holds at its start,
    the tool and the object from the seal until the release."""
    from robot.ur.script import action_programs

    case = resolve_case("demo")
    model = RobotTimeModel()
    obj = next(i for i, o in enumerate(case.objects) if o.can_pick)
    phases = plan_action(Action.pick_place(obj, case.start[obj], case.goal[obj]), case, model)
    tool = Tool(tcp_xyz_m=(0.0, 0.0, 0.12), mass_kg=0.8, cog_m=(0.0, 0.0, 0.04))
    alone, held = (payload_statement(tool.payload(m), (5, 12, 6)) for m in (None, 0.3))
    assert alone != held
    seal, carry, release = action_programs(phases, tool.T_flange_tcp(),
                                           q_start=model.home_joints_for(case.workspace),
                                           payloads=(alone, held))
    tcp_line = f"set_tcp({urscript_pose(tool.T_flange_tcp())})"
    assert [tuple(line.strip() for line in p.head) for p in (seal, carry, release)] == \
        [(tcp_line, alone), (tcp_line, held), (tcp_line, held)]
    assert held in [line.strip() for line in seal.body]        # set after the seal
    assert [line.strip() for line in release.body].count(alone) == 1  # after the release
    assert not any(line.strip().startswith("set_target_payload") for line in carry.body)


def _move_program(tcp: np.ndarray, extra: str = "") -> str:
    case = resolve_case("demo")
    model = RobotTimeModel()
    q = model.home_joints_for(case.workspace)
    T = fk(q) @ tcp
    T[2, 3] += 0.02
    return (f"def p():\n  set_tcp({urscript_pose(tcp)})\n{extra}"
            f"  movel({urscript_pose(T)}, t=1.0)\nend\n"), q


def test_envelope_refuses_a_set_tcp_other_than_the_configured_one():
    configured = Tool(tcp_xyz_m=(0.0, 0.0, 0.12)).T_flange_tcp()
    text, q = _move_program(configured)
    assert check_program(text, SafetyEnvelope(), q, 0.0, tcp=configured) > 0
    other, _ = _move_program(T_flange_tool())  # today's 0.10 m TCP
    with pytest.raises(EnvelopeViolation, match="differs from the configured TCP"):
        check_program(other, SafetyEnvelope(), q, 0.0, tcp=configured)
    # no set_tcp before the motion: the controller's TCP is unknown
    bare = "\n".join(line for line in text.splitlines() if "set_tcp" not in line) + "\n"
    with pytest.raises(EnvelopeViolation, match="before set_tcp"):
        check_program(bare, SafetyEnvelope(), q, 0.0, tcp=configured)


def test_envelope_allows_exactly_the_computed_payloads():
    tool = Tool(mass_kg=0.8, cog_m=(0.0, 0.0, 0.04))
    p = tool.payload()
    allowed = (("set_target_payload", p.mass_kg, p.cog_m),)
    good = f"  {payload_statement(p, (5, 12, 6))}\n"
    text, q = _move_program(tool.T_flange_tcp(), good)
    assert check_program(text, SafetyEnvelope(), q, 0.0, tcp=tool.T_flange_tcp(),
                         payloads=allowed) > 0
    for wrong in (payload_statement(Tool(mass_kg=0.9, cog_m=(0, 0, 0.04)).payload(), (5, 12)),
                  payload_statement(p, (5, 9)),  # the other statement
                  "set_target_payload(0.8, [0.0, 0.0, 0.05])"):
        text, q = _move_program(tool.T_flange_tcp(), f"  {wrong}\n")
        with pytest.raises(EnvelopeViolation):
            check_program(text, SafetyEnvelope(), q, 0.0, tcp=tool.T_flange_tcp(),
                          payloads=allowed)
    # no payload configured: every payload statement is refused, as before
    text, q = _move_program(tool.T_flange_tcp(), good)
    with pytest.raises(EnvelopeViolation, match="no payload is configured"):
        check_program(text, SafetyEnvelope(), q, 0.0)


def test_backend_allows_the_tool_and_the_tool_with_each_known_mass():
    import dataclasses

    from robot.ur.backend import UR5eRobot
    from robot.ur.settings import UR5eSettings

    case = resolve_case("demo")
    objects = list(case.objects)
    objects[0] = dataclasses.replace(objects[0], mass=0.25)
    case = dataclasses.replace(case, objects=tuple(objects))
    tool = Tool(mass_kg=0.8, cog_m=(0.0, 0.0, 0.04))
    robot = UR5eRobot(case, settings=UR5eSettings(host="127.0.0.1"), tool=tool)
    np.testing.assert_array_equal(robot.T_flange_tcp, tool.T_flange_tcp())
    robot.polyscope_version = (5, 12, 6)
    allowed = robot.allowed_payloads()
    assert [a[0] for a in allowed] == ["set_target_payload"] * 2
    assert allowed[0][1] == 0.8 and allowed[1][1] == pytest.approx(1.05)
    robot.polyscope_version = (5, 9, 1)
    assert robot.allowed_payloads()[0][0] == "set_payload"
    assert UR5eRobot(case, settings=UR5eSettings(host="127.0.0.1")).allowed_payloads() is None


# ----------------------------------------------------------------- done when
#: Each object's mass (kg) in the weighed demo of the done-when run.
_OBJECT_KG = 0.1


def _run_recording(tmp_path, monkeypatch, config: dict | None, name: str, extra=()):
    """``remp-app run --robot ur5e-loopback`` (with ``config`` and the arguments
    ``extra``): every script the loopback controller received over its socket, and every
    envelope check ``(tcp, payloads, (text, q, table_z))``."""
    from app.cli import main
    from robot.ur import backend as backend_module
    from robot.ur import envelope
    from robot.ur.loopback import LoopbackController

    monkeypatch.undo()  # the originals, not an earlier run's recorders
    received, checked = [], []
    receive = LoopbackController._receive_script

    def recording_receive(self, text):
        received.append(text)
        return receive(self, text)

    check = envelope.check_program

    def recording_check(text, envelope, q, table_z, tcp=None, payloads=None):
        checked.append((tcp, payloads, (text, np.array(q), table_z)))
        return check(text, envelope, q, table_z, tcp=tcp, payloads=payloads)

    monkeypatch.setattr(LoopbackController, "_receive_script", recording_receive)
    monkeypatch.setattr(backend_module, "check_program", recording_check)
    args = ["run", "--robot", "ur5e-loopback", "--out", str(tmp_path / name), "--no-images",
            "--yes", *extra]
    if config is not None:
        path = tmp_path / f"{name}.yaml"
        path.write_text(yaml.safe_dump(config))
        args += ["--config", str(path)]
    code = main(args)
    summary = json.loads((tmp_path / name / "summary.json").read_text())
    programs = [t for t in received if t.lstrip().startswith("def ")]
    return code, summary, programs, checked


def test_the_configured_tcp_is_in_every_program_sent_and_in_the_envelope(tmp_path, monkeypatch):
    """Done when: change the TCP in the configuration, and both the programs sent over the
    loopback sockets (127.0.0.1) and the TCP the envelope checks change with it: the
    envelope passes each program sent for the configured TCP and refuses it for the
    default one. With the tool's mass configured and the objects' masses known, the
    payload while an object is held is the tool plus the object, as the envelope allows."""
    import dataclasses

    from planning.case_io import save_case

    _, _, default_programs, default_checked = _run_recording(tmp_path, monkeypatch, None,
                                                             "default")
    tool = {"tcp_xyz_m": [0.0, 0.0, 0.125], "mass_kg": 0.8, "cog_m": [0.0, 0.0, 0.04]}
    demo = resolve_case("demo")
    weighed = dataclasses.replace(demo, objects=tuple(
        dataclasses.replace(o, mass=_OBJECT_KG) for o in demo.objects))
    case_path = save_case(weighed, tmp_path / "weighed.yaml")
    _, summary, programs, checked = _run_recording(tmp_path, monkeypatch, {"tool": tool},
                                                   "longer", ("--case", str(case_path)))
    assert summary["actions"] >= 1 and programs and default_programs
    default_tcp = urscript_pose(T_flange_tool())
    configured_tcp = urscript_pose(Tool(tcp_xyz_m=(0.0, 0.0, 0.125)).T_flange_tcp())
    assert default_tcp != configured_tcp
    for text in default_programs:
        assert _TCP_LINE.findall(text) == [default_tcp]
        assert not _PAYLOAD_LINE.search(text)
    for text in programs:
        assert _TCP_LINE.findall(text) == [configured_tcp]
        # PolyScope 5.12 (the loopback's): set_target_payload, the tool's 0.8 kg first
        first = text.splitlines()[2].strip()
        assert first == "set_target_payload(0.800000, [0.000000, 0.000000, 0.040000])"
    assert any("set_tool_digital_out" in t for t in programs)  # an action was sent
    np.testing.assert_array_equal(default_checked[0][0], T_flange_tool())
    assert all(np.array_equal(tcp, T_flange_tool()) and payloads is None
               for tcp, payloads, _ in default_checked)
    configured = Tool(**tool)
    expected = configured.T_flange_tcp()
    held = configured.payload(_OBJECT_KG)
    assert held.mass_kg == pytest.approx(0.8 + _OBJECT_KG)
    held_line = payload_statement(held, (5, 12, 6))
    assert len(checked) == len(programs)
    for tcp, payloads, _ in checked:
        np.testing.assert_allclose(tcp, expected, atol=1e-12)
        assert payloads[0] == ("set_target_payload", 0.8, (0.0, 0.0, 0.04))
        # the tool with the held object (every object weighs the same)
        assert payloads[1] == ("set_target_payload", held.mass_kg, held.cog_m)
    actions = [t for t in programs if "set_tool_digital_out" in t]
    assert actions and all(held_line in [line.strip() for line in t.splitlines()]
                           for t in actions)
    # the envelope's verdict follows the configured TCP: each program sent passes for it
    # and is refused for the default TCP
    for tcp, payloads, (text, q, table_z) in checked:
        assert check_program(text, SafetyEnvelope(), q, table_z, tcp=tcp, payloads=payloads) > 0
        with pytest.raises(EnvelopeViolation, match="differs from the configured TCP"):
            check_program(text, SafetyEnvelope(), q, table_z, tcp=T_flange_tool(),
                          payloads=payloads)


# ----------------------------------------------------------------- the time model and reach
def _configured(tmp_path, tool: dict | None):
    path = tmp_path / "cell.yaml"
    path.write_text(yaml.safe_dump({} if tool is None else {"tool": tool}))
    return load_config(str(path))


def test_the_time_model_times_the_configured_tcp(tmp_path):
    """The ``tool`` section reaches the robot-time model: the transits' joints are solved
    for the configured cup tip (its full pose), so an action's robot time changes with
    the TCP; ``robot_time.tool`` is not a key of its own."""
    from planning.arm.transit import home_joints

    case = resolve_case("demo")
    obj = next(i for i, o in enumerate(case.objects) if o.can_pick)
    action = Action.pick_place(obj, case.start[obj], case.goal[obj])
    default = _configured(tmp_path, None).robot_time
    assert default.tool == DEFAULT_TOOL
    times = {}
    for name, tool in (("longer", {"tcp_xyz_m": [0.0, 0.0, 0.13]}),
                       ("offset", {"tcp_xyz_m": [0.04, 0.0, 0.12], "tcp_rpy_deg": [0, 15, 0]})):
        config = _configured(tmp_path, tool)
        model = config.robot_time
        assert model.tool == config.tool == Tool(**tool)
        q = model.home_joints_for(case.workspace)
        # home puts the configured cup tip where the model says, pointing down
        T = fk(q) @ config.tool.T_flange_tcp()
        np.testing.assert_allclose(T[:3, 3], model.home_for(case.workspace), atol=1e-9)
        np.testing.assert_allclose(T[:3, 2], [0.0, 0.0, -1.0], atol=1e-9)
        assert np.max(np.abs(q - default.home_joints_for(case.workspace))) > 0.01
        np.testing.assert_array_equal(q, home_joints(case.workspace, model.home_for(
            case.workspace), model.home_yaw_for(case.workspace), config.tool))
        times[name] = dict(model.phases(action, case))
    base = dict(default.phases(action, case))
    for name in times:
        # the transits (a straight longer tool can leave one of them unchanged: the
        # joint that paces it may swing as far with either length)
        transits = times[name]["approach"] + times[name]["return"]
        assert transits != pytest.approx(base["approach"] + base["return"], abs=1e-6), name
        # straight tool lines do not depend on the mount
        assert times[name]["descend"] == base["descend"]
    with pytest.raises(BadInputError) as info:
        load_config(str(_write(tmp_path, {"robot_time": {"tool": {"mass_kg": 1.0}}})))
    assert info.value.field == "robot_time.tool"


def _write(tmp_path, doc: dict):
    path = tmp_path / "other.yaml"
    path.write_text(yaml.safe_dump(doc))
    return path


def test_plan_robot_time_follows_the_configured_tcp(tmp_path):
    """``remp-app plan --config``: the same plan, timed for the configured cup tip."""
    from app.cli import main

    totals = {}
    for name, tool in (("default", None), ("offset", {"tcp_xyz_m": [0.04, 0.0, 0.12],
                                                      "tcp_rpy_deg": [0, 15, 0]})):
        out = tmp_path / f"{name}.json"
        args = ["plan", "demo", "--planner", "greedy", "--json", str(out)]
        if tool is not None:
            args += ["--config", str(_write(tmp_path, {"tool": tool}))]
        assert main(args) == 0
        totals[name] = json.loads(out.read_text())["totals"]
    assert totals["offset"]["cost"] == totals["default"]["cost"]
    assert totals["offset"]["robot_time_s"] != pytest.approx(totals["default"]["robot_time_s"],
                                                             abs=1e-3)


def test_backends_time_the_tool_they_move():
    """A backend given the configured tool times it, whatever time model it is given."""
    from robot.ur.backend import UR5eRobot
    from robot.ur.settings import UR5eSettings

    case = resolve_case("demo")
    tool = Tool(tcp_xyz_m=(0.0, 0.02, 0.13))
    robot = UR5eRobot(case, settings=UR5eSettings(host="127.0.0.1"), tool=tool)
    assert robot.time_model.tool == tool == robot.tool
    timed = RobotTimeModel(tool=tool)
    assert UR5eRobot(case, settings=UR5eSettings(host="127.0.0.1"),
                     time_model=timed).tool == tool  # no tool given: the model's
    assert RobotTimeModel().for_tool(None) == RobotTimeModel()


def test_reach_follows_the_full_tcp_pose():
    """An off-axis TCP puts the flange beside the tip, on a side that turns with the yaw:
    the reach annulus shrinks by about the offset; a straight longer tool barely."""
    from robot.reach import ik_radius_limit

    z = 0.1
    straight = ik_radius_limit(z, 0.10)
    assert ik_radius_limit(z, T_flange_tool()) == straight
    offset = ik_radius_limit(z, Tool(tcp_xyz_m=(0.05, 0.0, 0.10)).T_flange_tcp())
    assert offset == pytest.approx(straight - 0.05, abs=0.005)
    tilted = ik_radius_limit(z, Tool(tcp_rpy_deg=(0.0, 20.0, 0.0)).T_flange_tcp())
    assert tilted < straight - 0.05
    assert abs(ik_radius_limit(z, Tool(tcp_xyz_m=(0.0, 0.0, 0.13)).T_flange_tcp())
               - straight) < 0.01


def test_a_case_at_the_edge_of_reach_is_refused_for_an_offset_tcp():
    import dataclasses

    from robot.reach import case_reach, check_case_reach

    case = resolve_case("demo")
    model = RobotTimeModel()
    r_max = case_reach(case, model, T_flange_tool())[1]
    # an object moved out to 0.02 m inside the straight tool's reach
    k = 0
    r = r_max - 0.02
    start = np.array(case.start, dtype=float)
    start[k, :2] = [0.0, -r]
    edge = dataclasses.replace(case, start=start)
    assert check_case_reach(edge, model, T_flange_tool()).workspace.reach[1] == r_max
    tool = Tool(tcp_xyz_m=(0.05, 0.0, 0.10))
    with pytest.raises(BadInputError, match="out of the arm's reach"):
        check_case_reach(edge, model.for_tool(tool), tool.T_flange_tcp())


@pytest.mark.parametrize("robot", ["sim", "ur5e-loopback"])
def test_calibrate_moves_the_configured_tool(tmp_path, monkeypatch, robot):
    """``remp-app calibrate``: the views are reached with the configured TCP, by a
    backend that carries and times that tool (the solver itself is tested elsewhere:
    here the procedure only records what it is given and stops)."""
    from app.cli import main
    from app.commands import calibrate

    seen = {}

    class Stop(Exception):
        pass

    def recording(robot_, target, centre, views, rng, T_nominal, T_flange_tool, progress=None):
        seen.update(T=T_flange_tool, tool=robot_.tool, model_tool=robot_.time_model.tool)
        raise Stop

    monkeypatch.setattr(calibrate, "run_calibration", recording)
    tool = {"tcp_xyz_m": [0.0, 0.01, 0.13], "tcp_rpy_deg": [0.0, 0.0, 30.0]}
    path = _write(tmp_path, {"tool": tool})
    with pytest.raises(Stop):
        main(["calibrate", "--robot", robot, "--config", str(path), "--views", "3", "--yes",
              "--out", str(tmp_path / "calibration.yaml")])
    np.testing.assert_allclose(seen["T"], Tool(**tool).T_flange_tcp(), atol=1e-12)
    assert seen["tool"] == seen["model_tool"] == Tool(**tool)


# ----------------------------------------------------------------- clearances, sim
def test_suction_clearances_are_derived_from_the_cup():
    from perception.shape_model import MIN_CENTROID_CLEARANCE
    from planning.generator.shapes import SUCTION_CLEARANCE

    default = SuctionModel()
    assert default.clearance() == suction_clearance() == pytest.approx(0.009)
    assert MIN_CENTROID_CLEARANCE == default.clearance(PERCEPTION_SPARE_M) == 0.013
    assert SUCTION_CLEARANCE == default.clearance(GENERATOR_SPARE_M) == 0.011
    wide = SuctionModel(cup_diameter_m=0.03, seal_margin_m=0.002)
    assert wide.clearance(PERCEPTION_SPARE_M) == pytest.approx(0.015 + 0.002 + 0.004)


def test_sim_cup_link_reaches_the_configured_tcp():
    from robot.sim.ur5e_urdf import tool_links

    text = tool_links(0.008, Tool(tcp_xyz_m=(0.0, 0.0, 0.13)))
    assert 'length="0.13"' in text and 'xyz="0.000000 0.000000 0.130000"' in text
    assert 'length="0.1"' in tool_links(0.008)


def test_sim_cup_link_follows_a_tilted_tcp():
    """The cup is a cylinder along the TCP's z axis, from the flange plane to the tip."""
    import xml.etree.ElementTree as ET

    from robot.sim.ur5e_urdf import CUP_LINK, tool_links

    tool = Tool(tcp_xyz_m=(0.02, 0.0, 0.12), tcp_rpy_deg=(0.0, 20.0, 0.0))
    root = ET.fromstring(f"<robot>{tool_links(0.008, tool)}</robot>")
    link = next(k for k in root.iter("link") if k.get("name") == CUP_LINK)
    for part in ("visual", "collision"):
        shape = link.find(part)
        centre = np.array(shape.find("origin").get("xyz").split(), dtype=float)
        rpy = np.array(shape.find("origin").get("rpy").split(), dtype=float)
        length = float(shape.find("geometry/cylinder").get("length"))
        axis = Tool(tcp_rpy_deg=tuple(np.degrees(rpy))).T_flange_tcp()[:3, 2]
        np.testing.assert_allclose(axis, tool.T_flange_tcp()[:3, 2], atol=1e-9)
        np.testing.assert_allclose(centre + axis * length / 2, tool.tcp_xyz_m, atol=2e-6)
        assert (centre - axis * length / 2)[2] == pytest.approx(0.0, abs=2e-6)


# ----------------------------------------------------------------- the press of a seal
def test_action_program_presses_the_seal_at_a_limited_speed():
    from planning.arm.phases import SEAL_GAP

    case = resolve_case("demo")
    model = RobotTimeModel()
    obj = next(i for i, o in enumerate(case.objects) if o.can_pick)
    phases = plan_action(Action.pick_place(obj, case.start[obj], case.goal[obj]), case, model)
    q = model.home_joints_for(case.workspace)
    plain = action_program("a", phases, T_flange_tool(), q_start=q)
    pressed = action_program("a", phases, T_flange_tool(), q_start=q, press=(0.003, 0.01))
    extra = [line for line in pressed.splitlines() if line not in plain.splitlines()]
    assert len(extra) == 1 and extra[0].strip().endswith("a=0.5, v=0.010000)")
    z = float(extra[0].split("p[")[1].split(",")[2])
    surface = model.table_z + case.objects[obj].grasp_height
    assert z == pytest.approx(surface - 0.003, abs=1e-6)
    lines = pressed.splitlines()
    k = lines.index(extra[0])
    assert lines[k - 2].strip() == "# descend" and "set_tool_digital_out" in lines[k + 2]
    assert surface + SEAL_GAP == pytest.approx(float(lines[k - 1].split("p[")[1].split(",")[2]))


def test_bad_press_values_name_the_field(tmp_path):
    path = tmp_path / "cell.yaml"
    path.write_text(yaml.safe_dump({"suction": {"press_depth_m": 0.05}}))
    with pytest.raises(BadInputError) as info:
        load_config(str(path))
    assert info.value.field == "suction.press_depth_m"
    path.write_text(yaml.safe_dump({"suction": {"press_speed_mps": 0.0}}))
    with pytest.raises(BadInputError) as info:
        load_config(str(path))
    assert info.value.field == "suction.press_speed_mps"


def test_a_pressed_seal_runs_on_the_loopback(tmp_path, monkeypatch):
    """``suction.press_depth_m`` on ``ur5e-loopback``: every action's program presses
    (a speed-limited movel after the descent), the envelope admits it, the world seals and
    the demo is solved."""
    code, summary, programs, _ = _run_recording(
        tmp_path, monkeypatch, {"suction": {"press_depth_m": 0.003, "press_speed_mps": 0.02}},
        "pressed")
    assert code == 0 and summary["solved"]
    actions = [t for t in programs if "set_tool_digital_out" in t]
    assert actions and all("a=0.5, v=0.020000)" in t for t in actions)
