"""Hand-eye calibration on the UR5e cells (issue 25 item 1), over real sockets on
127.0.0.1 against the loopback controller: the loopback world's camera sits at a true
mount that differs from the nominal one by ``loopback.camera_mount_offset``, and
``remp-app calibrate --robot ur5e-loopback`` finds it, every view's program having
passed the envelope check and gone over the primary port; captures wait for the arm to
come to rest; ``--robot ur5e`` is brought up as ``run`` is; the printable board; the
configuration's board sizes and offset, and their one-line errors; the calibration used
by the loopback's runs."""
from __future__ import annotations

import argparse
import re
import threading

import numpy as np
import pytest
import yaml

import app.commands.calibrate as calibrate_command
from app.cli import main
from app.config import load_config
from app.options import backend_options
from calibration.board import MIN_MARGIN_MM, PAGE_PX_PER_MM, PAPERS, write_board_pdf
from calibration.hand_eye import pose_error
from planning.arm.kinematics import fk
from planning.arm.mounts import T_flange_camera
from planning.case_io import resolve_case
from planning.cost import RobotTimeModel
from robot.errors import RobotFault
from robot.registry import create_robot
from robot.ur.backend import STILL_JOINT_SPEED, UR5eRobot
from robot.ur.loopback import LoopbackController, LoopbackSettings
from robot.ur.settings import UR5eSettings

#: The issue's example offset: several mm and about a degree about each axis.
OFFSET = {"xyz_m": [0.004, -0.003, 0.005], "rpy_deg": [0.8, -0.6, 1.0]}
#: What the calibration must recover (mm, degrees): the done-when bound.
RECOVERY_TOL = (1.0, 0.3)
#: Views of each calibration (the command's default).
VIEWS = 15
#: How far (m) a perceived object may lie from the truth with a good mount (the pixel
#: size and the footprint fit's error; the offset's error at the observe height is ~1 cm).
PERCEIVED_TOL_M = 0.003
#: PDF points per millimetre.
PT_PER_MM = 72.0 / 25.4


def _write(tmp_path, name: str, doc: dict) -> str:
    path = tmp_path / name
    path.write_text(yaml.safe_dump(doc))
    return str(path)


@pytest.fixture
def robots(monkeypatch):
    """The backends ``calibrate`` creates (the real ones, recorded)."""
    made = []

    def recording(name, case, **options):
        robot = create_robot(name, case, **options)
        made.append(robot)
        return robot

    monkeypatch.setattr(calibrate_command, "create_robot", recording)
    return made


def _calibrate(tmp_path, robots, name: str, loopback: dict) -> tuple[dict, object]:
    """``calibrate --robot ur5e-loopback`` with the ideal camera and ``loopback``; the
    written document and the backend it used."""
    config = _write(tmp_path, f"{name}.yaml", {"loopback": loopback,
                                                "sim_camera": {"model": "ideal"}})
    out = tmp_path / f"{name}-calibration.yaml"
    assert main(["calibrate", "--robot", "ur5e-loopback", "--yes", "--views", str(VIEWS),
                 "--config", config, "--out", str(out)]) == 0
    return yaml.safe_load(out.read_text()), robots[-1]


def test_loopback_calibration_recovers_a_mount_offset_over_the_sockets(tmp_path, robots):
    zero, zero_robot = _calibrate(tmp_path, robots, "zero", {})
    off, robot = _calibrate(tmp_path, robots, "offset", {"camera_mount_offset": OFFSET})
    T_zero, T_off = np.array(zero["T_flange_camera"]), np.array(off["T_flange_camera"])
    T_offset = LoopbackSettings(camera_mount_offset=OFFSET).T_camera_offset()
    # the offset itself, against the calibration at zero offset
    mm, deg = pose_error(np.linalg.inv(T_zero) @ T_off, T_offset)
    assert mm < RECOVERY_TOL[0] and deg < RECOVERY_TOL[1], (mm, deg)
    # and the true mounts, each against its own calibration
    for doc, T in ((zero, T_zero), (off, T_off)):
        truth = np.array(doc["true_mount"])
        mm, deg = pose_error(T, truth)
        assert mm < RECOVERY_TOL[0] and deg < RECOVERY_TOL[1], (mm, deg)
        assert doc["error_vs_true_mount"]["mm"] == pytest.approx(mm, abs=1e-3)
    np.testing.assert_allclose(np.array(off["true_mount"]), T_flange_camera() @ T_offset,
                               atol=1e-9)
    # the calibration found what it was not told: far from the nominal mount it used
    assert off["error_vs_nominal_mount"]["mm"] > 5.0
    assert zero["error_vs_nominal_mount"]["mm"] < RECOVERY_TOL[0]
    # every view's program passed the envelope (counted after the check) and went over
    # the primary port: the controller received exactly those programs
    for doc, r in ((zero, zero_robot), (off, robot)):
        received = [s for s in r.controller.scripts if s.lstrip().startswith("def ")]
        names = [re.match(r"def (\w+)\(\)", s).group(1) for s in received]
        assert len(received) == r.programs_sent == doc["programs_sent"]
        views = [n for n in names if n.startswith("remp_reach_")]
        assert len(views) == VIEWS - sum(1 for v in doc["views"]["rejected"]
                                         if "unreachable" in v["reason"]
                                         or "envelope" in v["reason"])
        assert set(names) - set(views) <= {"remp_lift_0"}
        assert len(doc["views"]["used"]) >= VIEWS - 2
    assert off["robot"] == "ur5e-loopback" and off["solver"].endswith("+reprojection")


def test_the_configured_board_size_is_the_one_drawn_and_solved_with(tmp_path, robots):
    config = _write(tmp_path, "cell.yaml", {"calibration": {"square_m": 0.03, "marker_m": 0.022},
                                            "sim_camera": {"model": "ideal"}})
    out = tmp_path / "c.yaml"
    assert main(["calibrate", "--robot", "ur5e-loopback", "--yes", "--views", "6",
                 "--config", config, "--out", str(out)]) == 0
    doc = yaml.safe_load(out.read_text())
    assert doc["target"]["square_m"] == 0.03 and doc["target"]["marker_m"] == 0.022
    assert doc["error_vs_true_mount"]["mm"] < 2.0


def _cell(**settings):
    model = RobotTimeModel()
    case = resolve_case("demo")
    controller = LoopbackController(q_start=model.home_joints_for(case.workspace),
                                    state_hz=50.0, realtime_hz=0.0).start()
    s = UR5eSettings(host="127.0.0.1", primary_port=controller.ports["primary"],
                     dashboard_port=controller.ports["dashboard"], connect_timeout_s=2.0,
                     start_timeout_s=2.0, program_timeout_s=10.0)
    return controller, UR5eRobot(case, settings=s, time_model=model, **settings)


def test_a_still_capture_waits_until_the_reported_joint_speeds_are_low():
    controller, robot = _cell()
    try:
        robot.connect()
        controller.state.qd = np.full(6, 0.05)  # the arm still moving
        rested = threading.Event()

        def come_to_rest():
            controller.state.qd = np.zeros(6)
            rested.set()

        timer = threading.Timer(0.3, come_to_rest)
        timer.start()
        speed = robot.wait_until_still()
        assert rested.is_set() and speed < STILL_JOINT_SPEED
        timer.join()
        # an arm that never comes to rest: a fault naming the speed, nothing captured
        controller.state.qd = np.array([0.0, 0.0, 0.01, 0.0, 0.0, 0.0])
        robot.still_timeout_s = 0.3
        with pytest.raises(RobotFault, match="did not come to rest within 0.3 s: a joint "
                                             "still moved at 0.0100 rad/s"):
            robot.wait_until_still()
    finally:
        robot.close()
        controller.close()


def test_a_moving_loopback_arm_reports_its_joint_speeds():
    """With a time scale the loopback's motions take wall time and report the joints'
    speeds while they run (zero again at the end)."""
    model = RobotTimeModel()
    case = resolve_case("demo")
    q0 = model.home_joints_for(case.workspace)
    with LoopbackController(q_start=q0, time_scale=1.0, state_hz=50.0,
                            realtime_hz=0.0) as controller:
        seen = []
        q1 = q0 + np.array([0.2, 0.0, 0.0, 0.0, 0.0, 0.0])
        thread = threading.Thread(target=controller._move_joints, args=(q1, 0.4))
        thread.start()
        while thread.is_alive():
            seen.append(float(np.max(np.abs(controller.state.qd))))
            thread.join(0.02)
        assert max(seen) == pytest.approx(0.5) and not np.any(controller.state.qd)
        np.testing.assert_allclose(controller.state.q, q1)


def test_the_still_frame_is_stamped_with_the_flange_of_the_reported_joints():
    controller, robot = _cell(camera=None)
    try:
        from robot.ur.loopback_world import LoopbackWorld, WorldCamera

        robot.camera = WorldCamera(LoopbackWorld(robot.case))
        frame, T_flange = robot.capture_still()
        q = controller.state.q
        np.testing.assert_allclose(T_flange, fk(q), atol=1e-12)
        np.testing.assert_allclose(frame.T_base_camera, fk(q) @ robot.T_flange_cam, atol=1e-12)
    finally:
        robot.close()
        controller.close()


def test_calibrate_on_the_arm_is_brought_up_as_run_is(tmp_path, capsys, monkeypatch):
    # no cell.workspace: exit 2 naming it, before any socket is opened
    config = _write(tmp_path, "cell.yaml", {"ur5e": {"host": "127.0.0.1"}})
    assert main(["calibrate", "--robot", "ur5e", "--config", config, "--yes"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "cell.workspace" in err[0]
    # no terminal and no --yes: exit 2 naming --yes
    monkeypatch.setattr("sys.stdin", open("/dev/null"))
    config = _write(tmp_path, "cell.yaml", {"ur5e": {"host": "127.0.0.1"},
                                            "cell": {"workspace": [-0.36, 0.42, -0.76, -0.24]}})
    assert main(["calibrate", "--robot", "ur5e", "--config", config]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--yes" in err[0]
    # a controller in Local mode: the dashboard's refusal, before any program
    with LoopbackController(settings=LoopbackSettings(remote_control=False),
                            realtime_hz=0.0) as controller:
        config = _write(tmp_path, "cell.yaml", {
            "ur5e": {"host": "127.0.0.1", "primary_port": controller.ports["primary"],
                     "dashboard_port": controller.ports["dashboard"]},
            "cell": {"workspace": [-0.36, 0.42, -0.76, -0.24]}})
        assert main(["calibrate", "--robot", "ur5e", "--config", config, "--yes"]) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and "remote control" in err[0]
        assert controller.scripts == []


def _pdf_page(path) -> tuple[float, float]:
    text = path.read_bytes().decode("latin-1")
    box = re.search(r"/MediaBox \[ *0 0 ([\d.]+) ([\d.]+) *\]", text)
    return float(box.group(1)), float(box.group(2))


@pytest.mark.parametrize("paper", sorted(PAPERS))
def test_the_board_command_writes_a_landscape_page_of_the_paper(tmp_path, capsys, paper):
    out = tmp_path / f"board-{paper}.pdf"
    assert main(["board", "--paper", paper, "--out", str(out)]) == 0
    w, h = _pdf_page(out)
    portrait = PAPERS[paper]
    assert w == pytest.approx(max(portrait) * PT_PER_MM, abs=0.01)
    assert h == pytest.approx(min(portrait) * PT_PER_MM, abs=0.01)
    # the board embedded unresampled: 245 x 175 mm at PAGE_PX_PER_MM
    text = out.read_bytes().decode("latin-1")
    assert f"/Width {245 * PAGE_PX_PER_MM} /Height {175 * PAGE_PX_PER_MM}" in text
    assert "squares 35 mm, markers 26 mm" in " ".join(capsys.readouterr().out.split())


def test_the_board_fits_both_papers_with_margins(tmp_path):
    for paper in PAPERS:
        drawn = write_board_pdf(tmp_path / "b.pdf", paper)
        assert min(drawn["margins_mm"]) >= MIN_MARGIN_MM
        assert drawn["board_mm"] == pytest.approx((245.0, 175.0))


@pytest.mark.parametrize("flags, field", [
    (["--square-mm", "40"], "--square-mm"),  # 280 mm does not fit Letter
    (["--square-mm", "0"], "--square-mm"),
    (["--marker-mm", "35"], "--marker-mm"),
    (["--paper", "a3"], None),  # argparse's choices
])
def test_a_board_that_does_not_fit_is_exit_2(tmp_path, capsys, flags, field):
    with pytest.raises(SystemExit) if field is None else _no_raise():
        assert main(["board", "--out", str(tmp_path / "b.pdf"), *flags]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err and (field is None or (len(err) == 1 and field in err[0]))
    assert not (tmp_path / "b.pdf").exists()


class _no_raise:
    def __enter__(self):
        return self

    def __exit__(self, *exc):
        return False


@pytest.mark.parametrize("section, field", [
    ({"calibration": {"square_m": 0}}, "calibration.square_m"),
    ({"calibration": {"square_m": -0.03}}, "calibration.square_m"),
    ({"calibration": {"marker_m": 0.04}}, "calibration.marker_m"),
    ({"calibration": {"square_m": ".nan"}}, "calibration.square_m"),
    ({"loopback": {"camera_mount_offset": [1, 2, 3]}}, "loopback.camera_mount_offset"),
    ({"loopback": {"camera_mount_offset": {"xyz_m": [0, 0]}}},
     "loopback.camera_mount_offset.xyz_m"),
    ({"loopback": {"camera_mount_offset": {"rpy_deg": [0, ".inf", 0]}}},
     "loopback.camera_mount_offset.rpy_deg"),
    ({"loopback": {"camera_mount_offset": {"rpy_deg": [0, True, 0]}}},
     "loopback.camera_mount_offset.rpy_deg"),
    ({"loopback": {"camera_mount_offset": {"xyz": [0, 0, 0]}}},
     "loopback.camera_mount_offset.xyz"),
])
def test_bad_board_and_offset_values_are_one_line_errors(tmp_path, capsys, section, field):
    text = yaml.safe_dump(section).replace("'.nan'", ".nan").replace("'.inf'", ".inf")
    config = tmp_path / "cell.yaml"
    config.write_text(text)
    assert main(["calibrate", "--robot", "ur5e-loopback", "--yes", "--config", str(config),
                 "--out", str(tmp_path / "c.yaml")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and f"field '{field}'" in err[0] and str(config) in err[0]
    assert not (tmp_path / "c.yaml").exists()


def test_the_offset_is_rz_ry_rx_in_the_nominal_camera_frame():
    T = LoopbackSettings(camera_mount_offset={"rpy_deg": [0.0, 0.0, 90.0]}).T_camera_offset()
    np.testing.assert_allclose(T[:3, :3] @ [1, 0, 0], [0, 1, 0], atol=1e-12)
    r, p, y = np.radians([10.0, 20.0, 30.0])
    Rx = np.array([[1, 0, 0], [0, np.cos(r), -np.sin(r)], [0, np.sin(r), np.cos(r)]])
    Ry = np.array([[np.cos(p), 0, np.sin(p)], [0, 1, 0], [-np.sin(p), 0, np.cos(p)]])
    Rz = np.array([[np.cos(y), -np.sin(y), 0], [np.sin(y), np.cos(y), 0], [0, 0, 1]])
    T = LoopbackSettings(camera_mount_offset={"xyz_m": [0.01, 0.02, 0.03],
                                              "rpy_deg": [10.0, 20.0, 30.0]}).T_camera_offset()
    np.testing.assert_allclose(T[:3, :3], Rz @ Ry @ Rx, atol=1e-12)
    np.testing.assert_allclose(T[:3, 3], [0.01, 0.02, 0.03])
    np.testing.assert_allclose(LoopbackSettings().T_camera_offset(), np.eye(4))


def test_the_loopback_cell_stamps_its_frames_with_the_calibration(tmp_path):
    """``ur5e.calibration`` on ``ur5e-loopback``: the backend stamps frames with the
    calibrated mount (as on the arm), while its world still renders from the true one."""
    T_cal = T_flange_camera().copy()
    T_cal[:3, 3] += [0.002, -0.001, 0.003]
    calibration = tmp_path / "calibration.yaml"
    calibration.write_text(yaml.safe_dump({"format": "remp-calibration/1",
                                           "T_flange_camera": T_cal.tolist()}))
    config = load_config(_write(tmp_path, "cell.yaml", {
        "ur5e": {"calibration": str(calibration)},
        "loopback": {"camera_mount_offset": OFFSET}}))
    args = argparse.Namespace(robot="ur5e-loopback", camera=None, yes=True, power_on=False)
    options = backend_options(args, config)
    np.testing.assert_allclose(options["camera_mount"], T_cal)
    case = resolve_case("demo")
    robot = create_robot("ur5e-loopback", case, time_model=config.robot_time, config=config,
                         **options)
    try:
        np.testing.assert_allclose(robot.T_flange_cam, T_cal)
        frame, T_flange = robot.capture_still()
        np.testing.assert_allclose(frame.T_base_camera, T_flange @ T_cal, atol=1e-12)
        np.testing.assert_allclose(robot.camera.T_flange_camera_true,
                                   T_flange_camera() @ LoopbackSettings(
                                       camera_mount_offset=OFFSET).T_camera_offset())
    finally:
        robot.close()


def test_a_loopback_record_is_corrected_by_the_calibration_calibrate_wrote(tmp_path):
    """The chain of item 4 on ``ur5e-loopback``: with the world camera off its nominal
    mount, the frames ``record`` takes put the objects where they are not (the nominal
    mount's error, projected); with ``ur5e.calibration`` set to what ``calibrate`` wrote,
    perception finds them where they are (the frames ``cases from-frames`` reads carry
    the calibrated pose)."""
    from perception.pipeline import perceive, poses_for_case
    from perception.frame_io import load_frame

    offset = {"camera_mount_offset": OFFSET}
    base = {"loopback": offset, "sim_camera": {"model": "ideal"}}
    calibration = tmp_path / "calibration.yaml"
    assert main(["calibrate", "--robot", "ur5e-loopback", "--yes", "--views", str(VIEWS),
                 "--config", _write(tmp_path, "cell.yaml", base),
                 "--out", str(calibration)]) == 0
    case = resolve_case("demo")
    errors = {}
    for name, extra in (("nominal", {}), ("calibrated", {"ur5e": {"calibration": str(calibration)}})):
        out = tmp_path / f"frame-{name}"
        assert main(["record", "--robot", "ur5e-loopback", "--yes", "--config",
                     _write(tmp_path, f"{name}.yaml", {**base, **extra}),
                     "--out", str(out)]) == 0
        found = poses_for_case(perceive(load_frame(out), case), case)
        errors[name] = float(np.max(np.linalg.norm(found[:, :2] - case.start[:, :2], axis=1)))
    assert errors["nominal"] > 3 * PERCEIVED_TOL_M, errors
    assert errors["calibrated"] < PERCEIVED_TOL_M, errors
