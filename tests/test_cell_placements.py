"""The cell anywhere the arm reaches: the same commands on tables in front of, behind and to
either side of the base, and a table beyond reach refused before any motion.

End to end through the CLI with the real PyBullet backend (headless) and RGB-D
perception; the cases come from the generator on each workspace.
"""
from __future__ import annotations

import json

import numpy as np
import pytest

from app.cli import main
from app.exit_codes import EXIT_BAD_INPUT
from planning.case_io import save_case
from planning.cost import RobotTimeModel
from planning.generator.random_cases import generate_case

#: Workspaces ``(x_min, x_max, y_min, y_max)`` (m, base frame) around the base.
PLACEMENTS = {
    "front": (-0.36, 0.42, -0.76, -0.24),       # the paper's
    "behind": (-0.40, 0.40, 0.25, 0.85),        # its mirror image across the base
    "right": (0.25, 0.80, -0.40, 0.40),
    "left": (-0.80, -0.25, -0.35, 0.45),
}
#: A table whose near edge is beyond the arm's reach.
BEYOND_REACH = (0.95, 1.40, -0.20, 0.20)


@pytest.mark.parametrize("placement", sorted(PLACEMENTS))
def test_record_and_run_on_a_workspace_around_the_base(tmp_path, placement):
    case = generate_case(4, seed=3, workspace=PLACEMENTS[placement], name=f"cell_{placement}")
    path = tmp_path / "case.yaml"
    save_case(case, path)
    frame_dir = tmp_path / "frame"
    assert main(["record", "--robot", "sim", "--case", str(path), "--state", "start",
                 "--out", str(frame_dir)]) == 0
    frame = json.loads((frame_dir / "frame.json").read_text())
    # the camera looked down at the workspace centre from the observe pose
    T = np.asarray(frame["T_base_camera"])
    ws = PLACEMENTS[placement]
    centre = np.array([(ws[0] + ws[1]) / 2, (ws[2] + ws[3]) / 2])
    assert np.allclose(T[:2, 3], centre, atol=1e-6)
    assert T[2, 2] == pytest.approx(-1.0)

    out = tmp_path / "run"
    assert main(["run", "--robot", "sim", "--case", str(path), "--seed", "0", "--no-images",
                 "--out", str(out)]) == 0
    summary = json.loads((out / "summary.json").read_text())
    assert summary["solved"] and summary["stop_reason"] == "solved"
    events = [json.loads(line) for line in (out / "events.jsonl").read_text().splitlines()]
    assert not any(e["event"] == "error" for e in events)


def test_home_follows_the_workspace():
    model = RobotTimeModel()
    case = generate_case(3, seed=1, workspace=PLACEMENTS["behind"])
    assert np.allclose(model.home_for(case.workspace), [0.0, 0.55, 0.45])
    assert model.home_yaw_for(case.workspace) == pytest.approx(0.0)
    front = generate_case(3, seed=1, workspace=PLACEMENTS["front"])
    # the paper's cell keeps its home pose
    assert np.allclose(model.home_for(front.workspace), [0.03, -0.50, 0.45])
    assert model.home_yaw_for(front.workspace) == pytest.approx(np.pi)
    # the same posture, turned with the table: the joints differ in the shoulder pan only
    # (and in the last wrist joint, which turns with the yaw)
    q_front = model.home_joints_for(front.workspace)
    q_behind = model.home_joints_for(case.workspace)
    assert np.allclose(q_front[1:5], q_behind[1:5], atol=0.15)


@pytest.mark.parametrize("command", ["run", "record", "plan"])
def test_a_table_beyond_reach_is_refused_before_any_motion(tmp_path, capsys, command):
    case = generate_case(3, seed=2, workspace=BEYOND_REACH, name="far")
    path = tmp_path / "far.yaml"
    save_case(case, path)
    out = tmp_path / "out"
    argv = {"run": ["run", "--robot", "sim", "--case", str(path), "--out", str(out)],
            "record": ["record", "--robot", "sim", "--case", str(path), "--out", str(out)],
            "plan": ["plan", str(path)]}[command]
    assert main(argv) == EXIT_BAD_INPUT
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1
    assert str(path) in err[0]
    first = case.objects[0].name
    assert f"object '{first}'" in err[0] and "field 'start'" in err[0]
    assert "out of the arm's reach" in err[0]
    assert not out.exists()   # nothing was started: no run directory, no frame


def test_the_loopback_cell_serves_a_table_behind_the_base_in_the_model_time(tmp_path):
    """The UR5e driver over sockets (loopback controller) on the mirrored table: solved, and
    its robot time (the controller's clock running the URScript) is the simulator's."""
    case = generate_case(4, seed=3, workspace=PLACEMENTS["behind"], name="cell_behind")
    path = tmp_path / "case.yaml"
    save_case(case, path)
    times = {}
    for robot in ("sim", "ur5e-loopback"):
        out = tmp_path / robot
        assert main(["run", "--robot", robot, "--case", str(path), "--perception", "truth",
                     "--no-images", "--out", str(out), "--yes"]) == 0
        summary = json.loads((out / "summary.json").read_text())
        assert summary["solved"]
        times[robot] = summary["robot_time_s"]
    assert times["ur5e-loopback"] == pytest.approx(times["sim"], abs=1e-2)
