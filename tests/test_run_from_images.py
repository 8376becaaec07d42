"""``remp-app run`` on tasks given by images: ``--shapes-from-image`` in the simulator
(the case built from the rendered goal and the start frame, judged by the true
geometry), ``--goal-frame`` with a recorded goal, and the flags' errors."""
from __future__ import annotations

import json

import numpy as np
import pytest

from app.cli import main
from app.run.truth_link import link_to_truth
from planning.case_io import load_case, resolve_case
from planning.geometry import se2_compose as compose
from planning.geometry import se2_inverse as inverse

#: The built footprints against the true ones, on the simulated D455's frames (the
#: default camera: flying pixels and the mount error cost the smallest object of ``demo``,
#: the T, 8 points of IoU against the ideal camera's 0.87, see docs/sim-camera.md).
MIN_START_IOU = 0.75
#: Goal poses of the built objects against the true goals carried to their frames.
MAX_GOAL_ERROR_MM = 6.0
MAX_GOAL_ERROR_DEG = 4.0


def _events(run_dir):
    return [json.loads(line) for line in (run_dir / "events.jsonl").read_text().splitlines()]


def test_shapes_from_image_solves_demo_with_true_geometry(tmp_path):
    out = tmp_path / "run"
    assert main(["run", "--robot", "sim", "--case", "demo", "--shapes-from-image",
                 "--no-images", "--out", str(out)]) == 0
    summary = json.loads((out / "summary.json").read_text())
    truth = resolve_case("demo")
    built = load_case(out / "case.yaml")
    # the planner planned with the built case: its own names and polygons
    assert summary["case"] == built.name and set(built.names) == {f"obj{k}" for k in range(truth.n)}
    assert summary["solved"] and summary["perceived_solved"] and summary["true_case"] == "demo"
    # the verdict and final errors are the true objects'
    assert set(summary["final_errors"]) == set(truth.names)
    for err in summary["final_errors"].values():
        assert abs(err["dx"]) <= truth.tolerance.position
        assert abs(err["dy"]) <= truth.tolerance.position
    shapes = summary["shapes"]
    assert sorted(v["true_object"] for v in shapes.values()) == sorted(truth.names)
    assert all(v["start_iou"] >= MIN_START_IOU for v in shapes.values())
    assert all(v["goal_error_mm"] <= MAX_GOAL_ERROR_MM for v in shapes.values())
    assert all(v["goal_error_deg"] <= MAX_GOAL_ERROR_DEG for v in shapes.values())
    # primitives come from the true objects (what a user labels on the overlay)
    for name, v in shapes.items():
        assert built.objects[built.index(name)].primitives == \
            truth.objects[truth.index(v["true_object"])].primitives
    kinds = [e["event"] for e in _events(out)]
    assert "case_built" in kinds and kinds.index("case_built") < kinds.index("start")
    for f in ("case.yaml", "case_built.png", "start_frame/frame.json", "goal_frame/frame.json"):
        assert (out / f).exists(), f


def test_goal_frame_recorded_then_run(tmp_path):
    """The real cell's workflow in the simulator: record the goal, look at the built case
    (here: find which built objects are the heavy ones, as a user reads the overlay),
    then run with them marked push-only."""
    goal, start = tmp_path / "goal", tmp_path / "start"
    assert main(["record", "--robot", "sim", "--case", "gen_4_a", "--state", "goal",
                 "--out", str(goal)]) == 0
    assert main(["record", "--robot", "sim", "--case", "gen_4_a", "--out", str(start)]) == 0
    assert main(["cases", "from-frames", str(start), str(goal), "--out",
                 str(tmp_path / "look.yaml"), "--overlay", str(tmp_path / "look.png")]) == 0
    truth = resolve_case("gen_4_a")
    look = load_case(tmp_path / "look.yaml")
    link = link_to_truth(look, truth, truth.start)
    heavy = [look.names[k] for k, i in enumerate(link.world_index) if truth.objects[i].push_only]
    out = tmp_path / "run"
    assert main(["run", "--robot", "sim", "--case", "gen_4_a", "--goal-frame", str(goal),
                 "--push-only", ",".join(heavy), "--no-images", "--out", str(out)]) == 0
    summary = json.loads((out / "summary.json").read_text())
    assert summary["solved"] and set(summary["final_errors"]) == set(truth.names)
    built = load_case(out / "case.yaml")
    assert sorted(o.name for o in built.objects if o.push_only) == sorted(heavy)


def test_link_to_truth_carries_poses_between_frames():
    truth = resolve_case("gen_4_a")
    offsets = np.array([[0.01, -0.02, 0.3], [0.0, 0.0, 0.0], [-0.015, 0.005, -1.0],
                        [0.002, 0.0, 3.0]])
    import dataclasses
    built = dataclasses.replace(truth, start=np.array([compose(p, o) for p, o in
                                                       zip(truth.start, offsets)]))
    # the built polygons are the true ones moved into the built frames
    from planning.geometry import transform_vertices
    objs = tuple(dataclasses.replace(obj, polygon=transform_vertices(obj.polygon, inverse(o)))
                 for obj, o in zip(truth.objects, offsets))
    built = dataclasses.replace(built, objects=objs)
    link = link_to_truth(built, truth, truth.start)
    assert list(link.world_index) == [0, 1, 2, 3]
    assert np.allclose(link.offsets, offsets, atol=1e-9)
    assert np.all(link.start_iou > 0.999)
    assert np.allclose(link.to_built(truth.start), built.start, atol=1e-9)


@pytest.mark.parametrize("args, field", [
    (["--shapes-from-image", "--goal-frame", "x"], "--goal-frame"),
    (["--shapes-from-image", "--goal-from-image"], "--goal-from-image"),
    (["--push-only", "obj0"], "--push-only"),
    (["--shapes-from-image", "--robot", "ur5e"], "--shapes-from-image"),
])
def test_image_flags_that_do_not_go_together(tmp_path, capsys, args, field):
    assert main(["run", *args, "--out", str(tmp_path / "run")]) == 2
    assert field in capsys.readouterr().err


def test_goal_frame_that_does_not_match_is_bad_input_and_recorded(tmp_path, capsys):
    goal = tmp_path / "goal"
    assert main(["record", "--robot", "sim", "--case", "gen_6_a", "--out", str(goal)]) == 0
    out = tmp_path / "run"
    assert main(["run", "--robot", "sim", "--case", "gen_4_a", "--goal-frame", str(goal),
                 "--no-images", "--out", str(out)]) == 2
    assert "objects in the start frame" in capsys.readouterr().err
    events = _events(out)
    errors = [e for e in events if e["event"] == "error"]
    assert errors and errors[0]["reason"] == "case_build_failed"
    assert events[-1]["event"] == "stop"
    summary = json.loads((out / "summary.json").read_text())
    assert summary["stop_reason"] == "case_build_failed" and not summary["solved"]
    assert "objects in the start frame" in summary["error"]


def test_shapes_from_image_over_the_loopback_sockets(tmp_path):
    """The UR5e driver over real sockets, the programs made from the built case, the
    loopback world holding the true one."""
    out = tmp_path / "run"
    assert main(["run", "--robot", "ur5e-loopback", "--case", "demo", "--shapes-from-image",
                 "--no-images", "--out", str(out), "--yes"]) == 0
    summary = json.loads((out / "summary.json").read_text())
    assert summary["solved"] and summary["robot"] == "ur5e-loopback"
    assert set(summary["final_errors"]) == set(resolve_case("demo").names)


def test_true_verdict_forgives_only_what_a_camera_cannot_tell():
    """A rectangle declared without symmetry, at its goal but turned half round, passes
    the image-defined verdict and fails the literal one; turned a quarter, fails both."""
    from app.run.truth_link import true_verdict
    from planning.case import Case, ObjectSpec, Workspace

    rect = np.array([[-0.05, -0.03], [0.05, -0.03], [0.05, 0.03], [-0.05, 0.03]])
    obj = ObjectSpec("r", ("pick_place",), rect, 0.05, 1)
    goal = np.array([[0.0, -0.5, 0.3]])
    case = Case(name="r", workspace=Workspace(-0.36, 0.42, -0.76, -0.24), objects=(obj,),
                start=goal.copy(), goal=goal)
    half = true_verdict(case, goal + [0.0, 0.0, np.pi])
    assert half["solved"] and not half["solved_exact_yaw"]
    assert half["final_errors"]["r"]["dyaw_deg"] < 1e-6
    assert abs(half["final_errors"]["r"]["dyaw_exact_deg"] - 180.0) < 1e-6
    quarter = true_verdict(case, goal + [0.0, 0.0, np.pi / 2])
    assert not quarter["solved"] and not quarter["solved_exact_yaw"]


def test_goal_frame_on_an_unreachable_ur5e_is_a_recorded_robot_fault(tmp_path):
    """The real cell's image task without a controller: no case needed, the capture of
    the start frame fails as a robot fault, and the run directory says so."""
    import socket
    from pathlib import Path

    import yaml
    goal = Path(__file__).resolve().parent / "data" / "frame_pairs" / "rearrange" / "goal"
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))  # bound, never listening: connections are refused
        config = tmp_path / "cell.yaml"
        config.write_text(yaml.safe_dump({"ur5e": {"host": "127.0.0.1",
                                                   "primary_port": s.getsockname()[1],
                                                   "dashboard_port": s.getsockname()[1],
                                                   "connect_timeout_s": 1.0},
                                          "cell": {"workspace": [-0.36, 0.42, -0.76,
                                                                 -0.24]}}))
        out = tmp_path / "run"
        assert main(["run", "--robot", "ur5e", "--config", str(config), "--goal-frame",
                     str(goal), "--no-images", "--out", str(out), "--yes"]) == 3
    summary = json.loads((out / "summary.json").read_text())
    assert summary["stop_reason"] == "robot_fault" and summary["case"] == "cell"
    assert "cannot connect to the controller" in summary["error"]
