"""Cases built from a start frame and a goal frame (``remp-app cases from-frames``):
recorded simulator frames replayed, bad input named, look-alikes paired by least travel."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from perception_synth import render_prisms
from shapely.geometry import Polygon

from app.cli import main
from perception.case_builder import build_case
from perception.errors import CaseBuildError
from perception.frame_io import load_frame
from planning.case import ObjectSpec
from planning.case_io import load_case
from planning.geometry import transform_vertices
from planning.planners import PlannerOptions, run_planner

PAIR = Path(__file__).resolve().parents[1] / "data" / "frame_pairs" / "rearrange"
FRAMES = Path(__file__).resolve().parents[1] / "data" / "frames"
#: Built footprints against the true ones on clean 848x480 simulator frames.
MIN_IOU = 0.88
#: Goal centroids against the true goal centroids (m).
GOAL_CENTROID_TOL = 0.004


def _rect(w, d):
    return np.array([[-w / 2, -d / 2], [w / 2, -d / 2], [w / 2, d / 2], [-w / 2, d / 2]])


def _true_partner(built_poly: Polygon, truth, poses):
    ious = [built_poly.intersection(Polygon(transform_vertices(o.polygon, p))).area
            / built_poly.union(Polygon(transform_vertices(o.polygon, p))).area
            for o, p in zip(truth.objects, poses)]
    k = int(np.argmax(ious))
    return k, ious[k]


def test_recorded_pair_builds_a_case_that_plans(tmp_path):
    out = tmp_path / "built.yaml"
    overlay = tmp_path / "built.png"
    assert main(["cases", "from-frames", str(PAIR / "start"), str(PAIR / "goal"),
                 "--out", str(out), "--overlay", str(overlay)]) == 0
    assert overlay.stat().st_size > 10_000
    case = load_case(out)
    truth = load_case(PAIR / "case.yaml")
    assert case.n == truth.n
    for obj, s, g in zip(case.objects, case.start, case.goal):
        k, iou = _true_partner(Polygon(transform_vertices(obj.polygon, s)), truth, truth.start)
        assert iou >= MIN_IOU, (obj.name, iou)
        # the goal pose places the built polygon on the true object's goal footprint
        true_goal = Polygon(transform_vertices(truth.objects[k].polygon, truth.goal[k]))
        built_goal = Polygon(transform_vertices(obj.polygon, g))
        d = np.hypot(true_goal.centroid.x - built_goal.centroid.x,
                     true_goal.centroid.y - built_goal.centroid.y)
        assert d <= GOAL_CENTROID_TOL, (obj.name, d)
        assert obj.push_only == truth.objects[k].push_only      # only the slab is large
        assert obj.symmetry == {"disc": 36, "square": 4, "bar": 2, "slab": 2,
                                "ell": 1}[truth.objects[k].name]
    plan = run_planner("astar", case, PlannerOptions(seed=0, budget_s=20.0))
    assert plan.solved and len(plan.actions) >= case.n


def test_push_only_by_name_and_by_area(tmp_path):
    out = tmp_path / "c.yaml"
    assert main(["cases", "from-frames", str(PAIR / "start"), str(PAIR / "goal"), "--out",
                 str(out), "--push-only", "obj3", "--push-only-above", "1.0"]) == 0
    case = load_case(out)
    assert [o.name for o in case.objects if o.push_only] == ["obj3"]


@pytest.mark.parametrize("args, says", [
    (["--push-only", "obj9"], "no object called obj9"),
    (["--push-only-above", "-1"], "--push-only-above"),
    (["--workspace", "-0.25", "0.3", "-0.7", "-0.3"], "leaves the workspace"),
])
def test_bad_options_are_one_line_errors(tmp_path, capsys, args, says):
    assert main(["cases", "from-frames", str(PAIR / "start"), str(PAIR / "goal"), "--out",
                 str(tmp_path / "c.yaml"), *args]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and says in err[0]


def test_different_counts_name_the_frames(tmp_path, capsys):
    # touching has 5 objects, twins 4
    assert main(["cases", "from-frames", str(FRAMES / "touching"), str(FRAMES / "twins"),
                 "--out", str(tmp_path / "c.yaml")]) == 2
    err = capsys.readouterr().err
    assert "5 objects in the start frame, 4 in the goal frame" in err
    assert "touching" in err


def test_object_without_a_counterpart():
    """The round object of the start is a long bar in the goal: no counterpart."""
    box = ObjectSpec("box", ("pick_place",), _rect(0.10, 0.06), 0.05, 2, (0.8, 0.3, 0.3))
    disc = ObjectSpec("disc", ("pick_place",), np.array(
        [[0.04 * np.cos(t), 0.04 * np.sin(t)] for t in np.linspace(0, 2 * np.pi, 24, False)]),
        0.07, 24, (0.9, 0.75, 0.2))
    bar = ObjectSpec("bar", ("pick_place",), _rect(0.22, 0.03), 0.03, 2, (0.2, 0.3, 0.85))
    poses = np.array([[-0.15, -0.45, 0.0], [0.15, -0.55, 0.0]])
    with pytest.raises(CaseBuildError, match="no counterpart"):
        build_case(render_prisms((box, disc), poses, name="s"),
                   render_prisms((box, bar), poses, name="g"))


def test_unreadable_frame(tmp_path, capsys):
    assert main(["cases", "from-frames", str(tmp_path / "nothing"), str(PAIR / "goal"),
                 "--out", str(tmp_path / "c.yaml")]) == 2
    assert "nothing" in capsys.readouterr().err


def test_look_alikes_are_paired_by_least_travel():
    box = ObjectSpec("b", ("pick_place",), _rect(0.10, 0.05), 0.05, 2, (0.8, 0.3, 0.3))
    objs = (box, box)
    start = np.array([[-0.15, -0.40, 0.0], [0.15, -0.40, 0.0]])
    goal = np.array([[-0.12, -0.60, 0.3], [0.18, -0.60, -0.3]])     # each moves straight down
    built = build_case(render_prisms(objs, start, name="s"), render_prisms(objs, goal, name="g"))
    assert built.alike == [["obj0", "obj1"]]
    for o in built.objects:
        # each copy goes to the goal below it, not across
        assert abs(o.goal[0] - o.start[0]) < 0.05


def test_isolated_small_object_is_named():
    big = ObjectSpec("big", ("pick_place",), _rect(0.10, 0.06), 0.05, 2, (0.8, 0.3, 0.3))
    tiny = ObjectSpec("tiny", ("pick_place",), _rect(0.018, 0.014), 0.03, 1, (0.2, 0.3, 0.8))
    poses = np.array([[-0.1, -0.45, 0.0], [0.2, -0.60, 0.0]])
    with pytest.raises(CaseBuildError, match="smaller than the minimum area"):
        build_case(render_prisms((big, tiny), poses, name="s"),
                   render_prisms((big, tiny), poses, name="g"))


def test_real_frame_pair_in_the_table_frame():
    real = Path(__file__).resolve().parents[3] / "shared" / "real-frames" / "uoc"
    if not (real / "000001-depth.png").is_file():
        pytest.skip("the real frames (../shared/real-frames/uoc) are not present")
    built = build_case(load_frame(real / "000000"), load_frame(real / "000001"))
    assert built.case.n == 10 and built.reference_frame == "table_plane"
    plan = run_planner("astar", built.case, PlannerOptions(seed=0, budget_s=20.0))
    assert plan.solved


def test_no_table_is_bad_input_naming_the_frame():
    """A frame whose dominant plane is a wall (tilted 60 degrees in the base frame)."""
    import dataclasses
    box = ObjectSpec("box", ("pick_place",), _rect(0.10, 0.06), 0.05, 2, (0.8, 0.3, 0.3))
    f = render_prisms((box,), np.array([[0.0, -0.5, 0.0]]), name="wall")
    tilt = np.eye(4)
    c, s = np.cos(np.radians(60)), np.sin(np.radians(60))
    tilt[:3, :3] = [[1, 0, 0], [0, c, -s], [0, s, c]]
    wall = dataclasses.replace(f, T_base_camera=tilt @ f.T_base_camera)
    with pytest.raises(CaseBuildError, match="no table in the start frame") as info:
        build_case(wall, f, start_source="wall_frame")
    assert "wall_frame" in info.value.one_line()


def _built(polygon, start, goal):
    from perception.case_builder import BuiltObject
    from perception.shape_model import ShapeEstimate

    shape = ShapeEstimate(polygon=np.asarray(polygon, float), pose=np.asarray(start, float),
                          height=0.05, color=None, symmetry=2,
                          area=float(Polygon(polygon).area), kind="rectangle")
    return BuiltObject(name="obj0", shape=shape, start=np.asarray(start, float),
                       goal=np.asarray(goal, float), start_index=0, goal_index=0,
                       match_cost=0.0, goal_fit=1.0, push_only=False)


def test_an_outline_over_the_workspace_edge_by_its_noise_is_cut_at_the_edge():
    """A goal 3 mm over the edge (a traced outline a little larger than the object, a
    regularized corner): cut there; 10 mm over is left for the size check to refuse."""
    from perception.case_builder import EDGE_CLIP_M, _check_sizes, _clipped_to_workspace

    ws = (0.0, 0.5, 0.0, 0.4)
    square = _rect(0.1, 0.1)
    near = _built(square, [0.2, 0.2, 0.0], [0.5 - 0.05 + 0.003, 0.2, 0.0])
    cut = _clipped_to_workspace(near, ws)
    v = cut.shape.placed(cut.goal)
    assert v[:, 0].max() <= 0.5 and cut.shape.area < near.shape.area
    assert Polygon(cut.shape.polygon).area > 0.96 * Polygon(square).area
    _check_sizes([cut], ws, "start", "goal")
    far = _built(square, [0.2, 0.2, 0.0], [0.5 - 0.05 + 0.010, 0.2, 0.0])
    assert 0.010 > EDGE_CLIP_M
    assert _clipped_to_workspace(far, ws) is far
    with pytest.raises(CaseBuildError, match="leaves the workspace by 10 mm"):
        _check_sizes([far], ws, "start", "goal")
