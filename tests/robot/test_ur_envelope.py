"""The real arm's safety envelope (:mod:`robot.ur.envelope`): programs from real plans
pass, violating ones are refused with the line named, the driver sends nothing it refused
(against the loopback controller and a recording client), the finish deadline follows the
speed slider, and a property test re-checks every program the driver sent with an
independent dense sampler."""
from __future__ import annotations

import dataclasses
import math
import re

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

from app.config import AppConfig, load_config
from planning.actions import Action
from planning.arm.kinematics import fk, ik, ik_all, tool_down_pose
from planning.arm.kinematics_batch import fk_frames, follow_path, ik_candidates, jacobian
from planning.arm.mounts import T_flange_tool
from planning.arm.phases import plan_action
from planning.arm.tool_motion import trapezoid_progress
from planning.case import Workspace
from planning.case_io import load_case
from planning.cost import RobotTimeModel, trapezoid_time
from planning.errors import BadInputError
from robot.errors import EnvelopeViolation, RobotFault
from robot.ur import primary
from robot.ur.backend import UR5eRobot
from robot.ur.envelope import MIN_RAMP_FRACTION, EnvelopeSettingError, SafetyEnvelope, check_program
from robot.ur.loopback import LoopbackController
from robot.ur.primary_client import PrimaryClient, ProgramReport, finish_deadline_s
from robot.ur.script import action_program, urscript_pose
from robot.ur.settings import UR5eSettings

DEMO = "planning/data/cases/demo.yaml"
#: Relative tolerance of the dense sampler's finite-difference speeds against the limits.
RATE_TOL = 0.01
#: Tolerance (m) of the dense sampler's positions against the box and the height.
POSITION_TOL = 1e-9


@pytest.fixture(scope="module")
def demo():
    return load_case(DEMO)


def _model() -> RobotTimeModel:
    return RobotTimeModel()


def _program(case, action, model, q_home, name="remp_action_0") -> str:
    return action_program(name, plan_action(action, case, model), T_flange_tool(),
                          q_start=q_home)


def _tcp_line() -> str:
    return f"  set_tcp({urscript_pose(T_flange_tool())})"


def _pose(x, y, z, yaw=np.pi) -> str:
    return urscript_pose(tool_down_pose(x, y, z, yaw))


def _refusal(text: str, q, envelope: SafetyEnvelope | None = None,
             table_z: float = 0.0) -> EnvelopeViolation:
    with pytest.raises(EnvelopeViolation) as info:
        check_program(text, envelope or SafetyEnvelope(), q, table_z)
    return info.value


# ----------------------------------------------------------------- real programs
def test_programs_of_real_actions_pass_the_default_envelope(demo):
    """A pick-n-place and a push of the demo case, as the driver builds them, pass; the
    nominal duration the check returns is the time model's (4-decimal durations)."""
    model = _model()
    q_home = model.home_joints_for(demo.workspace)
    pick = next(i for i, o in enumerate(demo.objects) if o.can_pick)
    push = next(i for i, o in enumerate(demo.objects) if o.push_only)
    for action in (Action.pick_place(pick, demo.start[pick], demo.goal[pick]),
                   Action.push(push, np.stack([demo.start[push], demo.goal[push]]))):
        text = _program(demo, action, model, q_home)
        assert "movel(" in text and "movej(" in text
        seconds = check_program(text, SafetyEnvelope(), q_home, model.table_z)
        assert seconds == pytest.approx(model.action_time(action, demo), abs=2e-3)


# ----------------------------------------------------------------- refusals
def _home_program(*lines: str, name: str = "probe") -> str:
    return "\n".join([f"def {name}():", _tcp_line(), *(f"  {x}" for x in lines), "end"]) + "\n"


def test_a_target_below_the_table_is_refused_at_its_line(demo):
    q = _model().home_joints_for(demo.workspace)
    text = _home_program("# down", f"movel({_pose(0.03, -0.50, 0.005)}, t=2.0)",
                         f"movel({_pose(0.03, -0.50, 0.45)}, t=2.0)")
    fault = _refusal(text, q, SafetyEnvelope(min_tool_height=0.01), table_z=0.0)
    assert (fault.program, fault.line) == ("probe", 4)
    assert fault.statement.startswith("movel(p[0.030000, -0.500000, 0.005000")
    assert "height z 0.0050 m < table_z + min_tool_height 0.0100 m" in fault.what
    # the table height comes from the caller (the time model): a raised table refuses more
    fault = _refusal(_home_program(f"movel({_pose(0.03, -0.50, 0.05)}, t=2.0)"), q,
                     table_z=0.06)
    assert fault.line == 3 and "height z 0.0500 m < table_z + min_tool_height 0.0600 m" \
        in fault.what


def test_a_target_outside_the_box_is_refused(demo):
    q = _model().home_joints_for(demo.workspace)
    box = (-0.5, 0.2, -0.9, 0.0, -0.05, 1.0)
    fault = _refusal(_home_program("sleep(0.5)", f"movel({_pose(0.30, -0.50, 0.30)}, t=2.0)"),
                     q, SafetyEnvelope(box=box))
    assert fault.line == 4 and "x 0.3000 m > box x_max 0.2000 m" in fault.what
    assert str(fault).startswith("program probe, line 4 movel(p[0.300000, -0.500000")


def test_a_joint_move_that_bulges_out_of_the_box_is_refused(demo):
    """Both ends of the movej lie inside the box, the tool's arc between them does not:
    the check samples the joint interpolation."""
    q0 = _model().home_joints_for(demo.workspace)
    q1 = q0 + np.array([2.0, 0.0, 0.0, 0.0, 0.0, 0.0])   # the base turns 2 rad
    tcp = T_flange_tool()
    x = np.array([fk(q0 + si * (q1 - q0), T_flange_tool=tcp)[0, 3]
                  for si in np.linspace(0, 1, 401)])
    assert x.max() > max(x[0], x[-1]) + 0.03   # the arc really bulges out in x
    x_max = 0.5 * (max(x[0], x[-1]) + x.max())
    program = _home_program(f"movej({_joint_list(q1)}, t=4.0)")
    fault = _refusal(program, q0, SafetyEnvelope(box=(-0.95, x_max, -0.95, 0.95, -0.05, 1.0)))
    assert fault.line == 3 and "> box x_max" in fault.what and "between samples" in fault.what
    # with room for the arc, the same move passes
    check_program(program, SafetyEnvelope(), q0, 0.0)


def test_a_line_too_fast_for_the_tool_is_refused(demo):
    """1 m of straight line in 0.1 s: at least 20 m/s at the peak (the triangle)."""
    q = _model().home_joints_for(demo.workspace)
    text = _home_program(f"movel({_pose(-0.45, -0.45, 0.30)}, t=3.0)",
                         f"movel({_pose(0.55, -0.45, 0.30)}, t=0.1)")
    fault = _refusal(text, q)
    assert fault.line == 4
    assert fault.what == "tool speed 20.000 m/s > max_tool_speed 1.000 m/s"
    # 3 s for the same line: 2 * 1 m / 3 s = 0.667 m/s peak, 0.69 m/s^2, under the limits
    check_program(text.replace("t=0.1)", "t=3.0)"), SafetyEnvelope(), q, 0.0)


def test_acceleration_uses_the_shortest_assumed_ramp(demo):
    q = _model().home_joints_for(demo.workspace)
    text = _home_program(f"movel({_pose(0.03, -0.50, 0.25)}, t=1.0)")  # 0.2 m down
    f = MIN_RAMP_FRACTION
    expected = 0.2 / (f * (1 - f))                                        # m/s^2
    fault = _refusal(text, q, SafetyEnvelope(max_tool_accel=expected * 0.99))
    assert f"tool acceleration {expected:.3f} m/s^2 > max_tool_accel" in fault.what
    check_program(text, SafetyEnvelope(max_tool_accel=expected * 1.01), q, 0.0)


def test_a_joint_too_fast_is_refused(demo):
    q0 = _model().home_joints_for(demo.workspace)
    q1 = q0 + np.array([0.0, 0.0, 0.0, 0.0, 0.0, 1.0])   # wrist 3 turns 1 rad in 0.5 s
    joints = _joint_list(q1)
    fault = _refusal(_home_program("textmsg(\"turn\")", f"movej({joints}, t=0.5)"), q0)
    assert fault.line == 4
    assert fault.what == "wrist 3 joint speed 4.000 rad/s > max_joint_speed 3.142 rad/s"
    # without t the controller's trapezoid from a and v: 1 rad at 1.05 rad/s is fine
    seconds = check_program(_home_program(f"movej({joints}, a=1.4, v=1.05)"),
                            SafetyEnvelope(), q0, 0.0)
    assert seconds == pytest.approx(trapezoid_time(1.0, 1.05, 1.4))


def test_untimed_line_uses_its_a_and_v(demo):
    q = _model().home_joints_for(demo.workspace)
    line = f"movel({_pose(0.03, -0.50, 0.05)}, a=10.0, v=2.0)"   # 0.4 m: peaks at 2 m/s
    fault = _refusal(_home_program(line), q)
    assert fault.what == "tool speed 2.000 m/s > max_tool_speed 1.000 m/s"
    seconds = check_program(_home_program(line.replace("v=2.0", "v=0.5")), SafetyEnvelope(
        max_tool_accel=10.0), q, 0.0)
    assert seconds == pytest.approx(trapezoid_time(0.4, 0.5, 10.0))


@pytest.mark.parametrize("statement, what", [
    ("popup(\"hi\")", "not checkable: unknown statement 'popup'"),
    ("movel(p[0.03, -0.5, 0.3, 0, 3.14159, 0], t=1.0, r=0.01)", "not checkable: blend radius"),
    ("movel(get_target(), t=1.0)", "not checkable: arguments are not literals"),
    ("x = 3", "not checkable: not a function call"),
    ("movel([0, 0, 0, 0, 0, 0], t=1.0)", "not checkable: movel to a joint vector"),
    ("sleep(-1)", "not checkable: sleep takes one number"),
])
def test_unknown_or_uncheckable_statements_are_refused(demo, statement, what):
    q = _model().home_joints_for(demo.workspace)
    fault = _refusal(_home_program("sleep(0.1)", "# a comment", statement), q)
    assert fault.line == 5 and fault.statement == statement and fault.what.startswith(what)


def test_a_program_must_be_one_def_block(demo):
    q = _model().home_joints_for(demo.workspace)
    assert "starts with 'def NAME():'" in str(_refusal("movel(p[0,0,0,0,0,0], t=1)\n", q))
    fault = _refusal("def open_end():\n  sleep(1)\n", q)
    assert fault.program == "open_end" and "ends with 'end'" in fault.what


def test_a_line_through_the_base_axis_has_no_joint_path(demo):
    """A straight line through the column above the base has no continuous IK."""
    q = _model().home_joints_for(demo.workspace)
    text = _home_program(f"movel({_pose(-0.30, 0.0, 0.30)}, t=3.0)",
                         f"movel({_pose(0.30, 0.0, 0.30)}, t=3.0)")
    fault = _refusal(text, q)
    assert fault.line == 4 and fault.what.startswith("not checkable: no continuous joint path")


# ----------------------------------------------------------------- the envelope itself
def test_envelope_fields_are_checked():
    with pytest.raises(EnvelopeSettingError) as info:
        SafetyEnvelope(box=(0.5, 0.2, -1, 1, -1, 1))
    assert info.value.field == "box" and "x_min 0.5 must be below x_max 0.2" in str(info.value)
    for name in ("max_tool_speed", "max_tool_accel", "max_joint_speed"):
        with pytest.raises(EnvelopeSettingError) as info:
            SafetyEnvelope(**{name: 0.0})
        assert info.value.field == name
    with pytest.raises(EnvelopeSettingError):
        SafetyEnvelope(min_tool_height=-0.01)


def test_config_safety_section(tmp_path):
    path = tmp_path / "cell.yaml"
    path.write_text("safety:\n  box: [-0.5, 0.5, -0.9, -0.1, 0.0, 0.8]\n"
                    "  min_tool_height: 0.01\n  max_tool_speed: 0.8\n")
    config = load_config(path)
    assert config.safety == SafetyEnvelope(box=(-0.5, 0.5, -0.9, -0.1, 0.0, 0.8),
                                           min_tool_height=0.01, max_tool_speed=0.8)
    assert AppConfig().safety == SafetyEnvelope()
    for body, field in [("max_tool_speed: -1", "safety.max_tool_speed"),
                        ("max_tool_speed: 0", "safety.max_tool_speed"),
                        ("min_tool_height: -0.01", "safety.min_tool_height"),
                        ("box: [0, 1, 2]", "safety.box"),
                        ("box: [0.5, 0.2, -1, 1, -1, 1]", "safety.box"),
                        ("max_speed: 1", "safety.max_speed")]:
        path.write_text(f"safety:\n  {body}\n")
        with pytest.raises(BadInputError) as info:
            load_config(path)
        assert info.value.field == field and str(path) in str(info.value)


# ----------------------------------------------------------------- batched kinematics
def test_batched_kinematics_match_the_scalar_ones():
    rng = np.random.default_rng(7)
    Q = rng.uniform(-3.0, 3.0, (60, 6))
    frames = fk_frames(Q)
    tcp = T_flange_tool()
    for q, F in zip(Q, frames):
        np.testing.assert_allclose(F[6], fk(q), atol=1e-12)
    C = ik_candidates(frames[:, 6])
    for k, q in enumerate(Q):
        for sol in ik_all(frames[k, 6]):
            d = np.max(np.abs((C[k] - sol + np.pi) % (2 * np.pi) - np.pi), axis=1)
            assert np.nanmin(d) < 1e-9
    # the Jacobian's linear rows are the derivative of the cup tip's position
    q, dq = Q[0], rng.normal(size=6) * 1e-6
    def tip(x):
        return fk(x, T_flange_tool=tcp)[:3, 3]

    F = fk_frames(q[None])
    J = jacobian(F, (F[:, 6] @ tcp)[:, :3, 3])[0]
    np.testing.assert_allclose(J[:3] @ dq, tip(q + dq) - tip(q), atol=1e-11)


def test_follow_path_is_the_continuous_branch():
    """Along a line the followed joints equal scalar IK seeded sample by sample."""
    tcp = T_flange_tool()
    q0 = ik(tool_down_pose(0.35, -0.45, 0.2, 0.3), np.array([-1.6, -1.7, -2.2, -0.8, 1.6, 0]),
            T_flange_tool=tcp)
    s = np.linspace(0, 1, 60)
    poses = np.stack([tool_down_pose(0.35 - 0.6 * si, -0.45 + 0.15 * si, 0.2, 0.3 - 2.5 * si)
                      for si in s])
    Q = follow_path(poses, q0, T_flange_tool=tcp)
    q = q0
    for k in range(1, len(s)):
        q = ik(poses[k], q, T_flange_tool=tcp)
        np.testing.assert_allclose(Q[k], q, atol=1e-7)
    assert np.max(np.abs(np.diff(Q, axis=0))) < 0.2


# ----------------------------------------------------------------- the driver
def _joint_list(q) -> str:
    return "[" + ", ".join(f"{v:.6f}" for v in q) + "]"


def _programs_received(controller) -> list[str]:
    return [s for s in controller.scripts if s.lstrip().startswith("def ")]


def test_driver_refuses_a_violating_move_and_sends_nothing(demo):
    """UR5eRobot against the loopback controller: a move below the table raises
    EnvelopeViolation and the controller receives no program; a good one still runs."""
    model = _model()
    q_home = model.home_joints_for(demo.workspace)
    with LoopbackController(q_start=q_home, state_hz=50.0, realtime_hz=0.0) as controller:
        settings = UR5eSettings(host="127.0.0.1", primary_port=controller.ports["primary"],
                                dashboard_port=controller.ports["dashboard"],
                                start_timeout_s=2.0, program_timeout_s=10.0)
        robot = UR5eRobot(demo, settings=settings, time_model=model,
                          envelope=SafetyEnvelope(min_tool_height=0.02))
        try:
            robot.connect()
            with pytest.raises(EnvelopeViolation) as info:
                robot.reach(tool_down_pose(0.03, -0.5, 0.01, np.pi))
            assert info.value.program == "remp_reach_0" and info.value.line == 3
            assert "height z" in info.value.what
            assert _programs_received(controller) == [] and controller.executed == []
            np.testing.assert_allclose(controller.state.q, q_home)
            robot.reach(tool_down_pose(0.03, -0.5, 0.30, np.pi))
            assert len(_programs_received(controller)) == 1
            assert _programs_received(controller)[0].startswith("def remp_reach_1():")
        finally:
            robot.close()


def test_loopback_backend_checks_with_the_configured_envelope(demo):
    """``--robot ur5e-loopback`` with a ``safety`` section: the action's program is refused
    (named with the action and the object) before it reaches the controller."""
    from robot.ur.loopback_world import create

    config = AppConfig(safety=SafetyEnvelope(max_tool_speed=0.2))
    robot = create(demo, config=config)
    try:
        assert robot.envelope == config.safety
        pick = next(i for i, o in enumerate(demo.objects) if o.can_pick)
        with pytest.raises(EnvelopeViolation) as info:
            robot.execute(Action.pick_place(pick, demo.start[pick], demo.goal[pick]))
        fault = info.value
        assert fault.action_index == 0 and fault.obj == demo.objects[pick].name
        assert str(fault).startswith(f"action 0, object '{demo.objects[pick].name}': program "
                                     f"remp_action_")
        assert "> max_tool_speed 0.200 m/s" in str(fault)
        assert _programs_received(robot.controller) == []
    finally:
        robot.close()


# ----------------------------------------------------------------- speed scaling
def test_finish_deadline_follows_the_speed_slider():
    assert finish_deadline_s(120.0, None, 0.5) == 120.0
    assert finish_deadline_s(10.0, 20.0, 1.0) == pytest.approx(32.0)      # 20 * 1.5 + 2
    assert finish_deadline_s(10.0, 20.0, 0.5) == pytest.approx(62.0)      # 40 * 1.5 + 2
    assert finish_deadline_s(10.0, 20.0, None) == pytest.approx(32.0)     # no state: 1.0
    assert finish_deadline_s(10.0, 20.0, 0.0) == pytest.approx(602.0)     # floor 0.05
    assert finish_deadline_s(10.0, 20.0, float("nan")) == pytest.approx(602.0)
    assert finish_deadline_s(100.0, 20.0, 1.0) == 100.0                   # the floor wins
    assert finish_deadline_s(10.0, 1.0, 1.0) == 10.0


def test_client_reads_the_slider_and_stretches_its_deadline():
    """The client reads ``target_speed_fraction`` from the loopback's robot mode data, and a
    program slower than the settings' timeout finishes within the stretched deadline."""
    with LoopbackController(time_scale=1.0, state_hz=50.0, realtime_hz=0.0) as controller:
        controller.state.speed_fraction = 0.5
        with PrimaryClient("127.0.0.1", controller.ports["primary"]) as client:
            assert client.speed_fraction() == pytest.approx(0.5)
            with pytest.raises(RobotFault, match="did not stop within 0.2 s"):
                client.run_program("slow_1", "def slow_1():\n  sleep(0.4)\nend\n", 2.0, 0.2)
            report = client.run_program("slow_2", "def slow_2():\n  sleep(0.4)\nend\n", 2.0,
                                        0.2, expected_s=0.4)
            assert 0.35 < report.wall_s < finish_deadline_s(0.2, 0.4, 0.5)


# ----------------------------------------------------------------- the property
class RecordingPrimary:
    """Stands in for :class:`PrimaryClient` (this layer's test): a state with the given
    joints, and a record of every program and script it was asked to send."""

    def __init__(self, q: np.ndarray):
        mode = primary.RobotModeData(0, True, True, True, False, False, False, False,
                                     primary.ROBOT_MODE_RUNNING, 0, 1.0, 1.0, 1.0)
        zeros = np.zeros(6)
        joints = primary.JointData(np.array(q, dtype=float), np.array(q, dtype=float), zeros,
                                   zeros, zeros, zeros, np.full(6, 253))
        self.state = primary.RobotState(robot_mode=mode, joints=joints)
        self.connected = True
        self.programs: list[tuple[str, str, float | None]] = []
        self.scripts: list[str] = []

    def run_program(self, name, text, start_timeout_s=5.0, finish_timeout_s=120.0,
                    expected_s=None, watch=None) -> ProgramReport:
        self.programs.append((name, text, expected_s))
        return ProgramReport(name, 0.0)

    def send_script(self, text: str) -> None:
        self.scripts.append(text)

    def close(self) -> None:
        self.connected = False


_MOVE = re.compile(r"^\s*(movel|movej)\((p?\[[^\]]*\]),\s*t=([0-9.]+)\)\s*$")
_TCP = re.compile(r"^\s*set_tcp\(p\[([^\]]*)\]\)\s*$")
_SAMPLES = 200


def _numbers(text: str) -> np.ndarray:
    return np.array([float(v) for v in text.strip("p[]").split(",")])


def _matrix(pose: np.ndarray) -> np.ndarray:
    T = np.eye(4)
    T[:3, :3] = Rotation.from_rotvec(pose[3:]).as_matrix()
    T[:3, 3] = pose[:3]
    return T


def _line_joints(T0, T1, q0, tcp, n=_SAMPLES) -> np.ndarray:
    """Joints at ``n`` points of the straight line from ``T0`` to ``T1`` (the rotation
    about one axis), each the analytic solution nearest to the previous one."""
    w = Rotation.from_matrix(T0[:3, :3].T @ T1[:3, :3]).as_rotvec()
    s = np.linspace(0, 1, n)
    poses = np.stack([np.block([[T0[:3, :3] @ Rotation.from_rotvec(si * w).as_matrix(),
                                 (T0[:3, 3] + si * (T1[:3, 3] - T0[:3, 3]))[:, None]],
                                [np.zeros((1, 3)), np.ones((1, 1))]]) for si in s])
    C = ik_candidates(poses @ np.linalg.inv(tcp))
    Q = [np.asarray(q0, dtype=float)]
    for k in range(1, n):
        step = (C[k] - Q[-1] + np.pi) % (2 * np.pi) - np.pi
        dist = np.where(np.isnan(step).any(axis=1), np.inf, np.abs(step).max(axis=1))
        Q.append(Q[-1] + step[int(np.argmin(dist))])
    return np.array(Q)


def _profiles(seconds: float) -> list[tuple[np.ndarray, np.ndarray]]:
    """Time samples and progress of the two extremes of the assumed family: the triangle
    and the trapezoid with the shortest ramps."""
    t = np.linspace(0.0, seconds, _SAMPLES)
    return [(t, trapezoid_progress(t, seconds, ramp))
            for ramp in (seconds / 2, MIN_RAMP_FRACTION * seconds)]


def _dense_violations(text: str, q_start, envelope: SafetyEnvelope, table_z: float) -> list:
    """What the dense sampler finds wrong with a program of ``set_tcp``, timed ``movel`` /
    ``movej`` (joints) and other statements: positions at 200 points of each path, speeds
    and accelerations by finite differences over 200 time samples of each profile."""
    q, tcp, found = np.asarray(q_start, dtype=float), np.eye(4), []
    lo, hi = np.array(envelope.box[0::2]), np.array(envelope.box[1::2])
    for line in text.splitlines():
        if (m := _TCP.match(line)):
            tcp = _matrix(_numbers(m.group(1)))
            continue
        if not (m := _MOVE.match(line)):
            continue
        fn, target, seconds = m.group(1), m.group(2), float(m.group(3))
        if fn == "movej":
            q1 = _numbers(target)
            path_q = q + np.linspace(0, 1, _SAMPLES)[:, None] * (q1 - q)
        else:
            path_q = _line_joints(fk(q, T_flange_tool=tcp), _matrix(_numbers(target)), q, tcp)
            q1 = path_q[-1]
        points = (fk_frames(path_q)[:, 6] @ tcp)[:, :3, 3]
        if np.any(points < lo - POSITION_TOL) or np.any(points > hi + POSITION_TOL):
            found.append((line, "box"))
        if np.any(points[:, 2] < table_z + envelope.min_tool_height - POSITION_TOL):
            found.append((line, "height"))
        s_path = np.linspace(0, 1, _SAMPLES)
        for t, s in _profiles(seconds):
            dt = t[1] - t[0]
            xyz = np.stack([np.interp(s, s_path, points[:, k]) for k in range(3)], axis=1)
            qs = np.stack([np.interp(s, s_path, path_q[:, k]) for k in range(6)], axis=1)
            speed = np.linalg.norm(np.diff(xyz, axis=0), axis=1) / dt
            accel = np.linalg.norm(np.diff(xyz, 2, axis=0), axis=1) / dt ** 2
            joint = np.abs(np.diff(qs, axis=0)).max(axis=1) / dt
            for value, limit, what in ((speed.max(), envelope.max_tool_speed, "speed"),
                                       (accel.max(), envelope.max_tool_accel, "accel"),
                                       (joint.max(), envelope.max_joint_speed, "joint")):
                if value > limit * (1 + RATE_TOL):
                    found.append((line, f"{what} {value:.3f} > {limit:.3f}"))
        q = q1
    return found


def _waypoints(text: str, q_start) -> np.ndarray:
    """``(k, 3)`` cup-tip positions (m) where the program's motions start and end."""
    q, tcp = np.asarray(q_start, dtype=float), np.eye(4)
    points = []
    for line in text.splitlines():
        if (m := _TCP.match(line)):
            tcp = _matrix(_numbers(m.group(1)))
            points = [fk(q, T_flange_tool=tcp)[:3, 3]]
        elif (m := _MOVE.match(line)):
            target = _numbers(m.group(2))
            if m.group(1) == "movej":
                q = target
                points.append(fk(q, T_flange_tool=tcp)[:3, 3])
            else:
                points.append(target[:3])
    return np.array(points)


@dataclasses.dataclass(frozen=True)
class Scenario:
    """One property example: a workspace, what the driver is asked to do (an action, or a
    transit of the tool to ``target`` ``(4, 4)``), and the envelope's limits. ``slack``:
    ``None`` for the default box, else 6 margins (m) of a box fitted around the
    program's waypoints (so a curved joint path can leave it between them)."""

    workspace: Workspace
    action: Action | None
    target: np.ndarray | None
    slack: tuple | None
    min_tool_height: float
    max_tool_speed: float
    max_tool_accel: float
    max_joint_speed: float

    def envelope(self, waypoints: np.ndarray) -> SafetyEnvelope:
        box = SafetyEnvelope().box
        if self.slack is not None:
            lo, hi = waypoints.min(axis=0), waypoints.max(axis=0)
            box = tuple(v for k in range(3) for v in (lo[k] - self.slack[2 * k],
                                                       hi[k] + self.slack[2 * k + 1]))
        return SafetyEnvelope(box=box, min_tool_height=self.min_tool_height,
                              max_tool_speed=self.max_tool_speed,
                              max_tool_accel=self.max_tool_accel,
                              max_joint_speed=self.max_joint_speed)


@st.composite
def _scenarios(draw):
    """A workspace around the base (centre 0.5-0.65 m away, any azimuth); an action in it
    with poses 0.35-0.8 m from the base axis (pick-n-place, or a push through 1-3
    waypoints), or a transit to a pose anywhere 0.35-0.8 m from the axis; an envelope,
    default or tighter."""
    azimuth = draw(st.floats(-math.pi, math.pi))
    radius = draw(st.floats(0.5, 0.65))
    half = draw(st.floats(0.06, 0.15))
    cx, cy = radius * math.cos(azimuth), radius * math.sin(azimuth)

    def around_base(x, y):
        r = math.hypot(x, y)
        k = min(max(r, 0.35), 0.8) / r
        return x * k, y * k

    def pose():
        x, y = around_base(cx + draw(st.floats(-1, 1)) * half, cy + draw(st.floats(-1, 1)) * half)
        return np.array([x, y, draw(st.floats(-math.pi, math.pi))])

    action, target = None, None
    kind = draw(st.sampled_from(["pick_place", "push", "transit"]))
    obj = draw(st.integers(0, 4))
    if kind == "pick_place":
        action = Action.pick_place(obj, pose(), pose())
    elif kind == "push":
        action = Action.push(obj, np.stack([pose() for _ in range(draw(st.integers(2, 4)))]))
    else:
        a, r = draw(st.floats(-math.pi, math.pi)), draw(st.floats(0.35, 0.8))
        target = tool_down_pose(r * math.cos(a), r * math.sin(a), draw(st.floats(0.1, 0.6)),
                                draw(st.floats(-math.pi, math.pi)))
    default = SafetyEnvelope()
    slack = None
    if draw(st.booleans()):
        slack = tuple(draw(st.floats(0.0, 0.08)) for _ in range(6))
    return Scenario(Workspace(cx - half, cx + half, cy - half, cy + half), action, target,
                    slack, min_tool_height=draw(st.sampled_from([0.0, 0.0, 0.03, 0.06])),
                    max_tool_speed=draw(st.sampled_from([default.max_tool_speed, 0.4, 0.7])),
                    max_tool_accel=draw(st.sampled_from([default.max_tool_accel, 1.0, 2.0])),
                    max_joint_speed=draw(st.sampled_from([default.max_joint_speed, 1.5, 2.5])))


def _send(robot: UR5eRobot, scenario: Scenario, case, q_home) -> tuple[str, SafetyEnvelope]:
    """Ask ``robot`` for the scenario's motion; the program it was built from (the text
    before the driver names it) and the envelope it was checked against."""
    model = robot.time_model
    if scenario.action is not None:
        text = _program(case, scenario.action, model, q_home)
        robot.envelope = scenario.envelope(_waypoints(text, q_home))
        robot._run(lambda name: text.replace("remp_action_0", name), "action")
        return text, robot.envelope
    start = fk(q_home, T_flange_tool=robot.T_flange_tcp)[:3, 3]
    robot.envelope = scenario.envelope(np.stack([start, scenario.target[:3, 3]]))
    robot.move_tool(scenario.target)
    return "", robot.envelope


def _limit_of(what: str) -> str:
    """Which limit a violation's text names."""
    for key in ("box", "height", "tool speed", "tool acceleration", "joint speed"):
        if key in what:
            return key
    return what


def test_every_program_sent_stays_inside_its_envelope(demo):
    """Random workspaces, actions, transits and envelopes: every program the driver sent
    through its (recording) client passes the dense re-check, and every refused one
    raised EnvelopeViolation naming one of its lines and sent nothing; both outcomes occur
    often, and for each kind of limit."""
    model = _model()
    outcomes, refusals = [], set()

    @settings(max_examples=500, deadline=None, derandomize=True, database=None,
              suppress_health_check=[HealthCheck.too_slow])
    @given(_scenarios())
    def check(scenario):
        case = dataclasses.replace(demo, workspace=scenario.workspace)
        q_home = model.home_joints_for(scenario.workspace)
        robot = UR5eRobot(case, settings=UR5eSettings(host="127.0.0.1"), time_model=model)
        robot.primary = recorder = RecordingPrimary(q_home)
        try:
            text, envelope = _send(robot, scenario, case, q_home)
        except EnvelopeViolation as fault:
            assert recorder.programs == [] and recorder.scripts == []
            assert fault.program.startswith("remp_") and fault.line >= 3
            if scenario.action is not None:
                line = _program(case, scenario.action, model, q_home,
                                fault.program).splitlines()[fault.line - 1]
                assert line.strip().startswith(fault.statement.rstrip("."))
            refusals.add(_limit_of(fault.what))
            outcomes.append("refused")
            return
        except RobotFault:               # no IK for a waypoint: nothing to send
            assert recorder.programs == []
            outcomes.append("unbuildable")
            return
        if not recorder.programs:        # the transit target is where the tool is
            outcomes.append("nothing")
            return
        ((name, sent, expected_s),) = recorder.programs
        assert sent.startswith(f"def {name}():")
        if scenario.action is not None:
            assert sent == text.replace("remp_action_0", name)
            assert expected_s == pytest.approx(model.action_time(scenario.action, case),
                                               abs=2e-3)
        assert _dense_violations(sent, q_home, envelope, model.table_z) == []
        outcomes.append("sent")

    check()
    n = len(outcomes)
    assert outcomes.count("sent") >= 0.2 * n and outcomes.count("refused") >= 0.2 * n
    assert outcomes.count("unbuildable") + outcomes.count("nothing") <= 0.05 * n
    assert refusals >= {"box", "height", "tool speed", "tool acceleration", "joint speed"}
