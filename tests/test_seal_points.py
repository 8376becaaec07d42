"""Seal points (issue 27, item 1): chosen with margin, refused before planning when there is
too little, recorded in plans, followed by the tool paths and checked by the validator.

The L-shaped objects are built here: arms ``w`` wide and ``a`` long, the frame's origin at
the area centroid (a hand-written case's reference point, ``case-format.md``).
"""
from __future__ import annotations

import json

import numpy as np
import pytest
import shapely
import yaml

from app.cli import main
from planning.actions import Action
from planning.arm.phases import ATTACH, plan_action, tip_lines
from planning.arm.tool_motion import ToolWaypoint, pivot_point, segment_samples
from planning.case import ObjectSpec
from planning.case_io import load_case
from planning.cost import RobotTimeModel
from planning.errors import PlanFormatError
from planning.plan_io import Plan, actions_from_dict, plan_to_dict
from planning.seal import (SEAL_TOLERANCE_M, SealCheck, choose_seal_point, cup_path,
                           seal_margin)
from planning.validator import validate_actions

#: The cup's reach with the default 16 mm cup: radius 8 mm and the 1 mm seal margin.
REACH = 0.009


def l_polygon(w: float, a: float) -> list[list[float]]:
    """An L of two arms ``w`` wide and ``a`` long (m), origin at its area centroid."""
    v = np.array([[0, 0], [a, 0], [a, w], [w, w], [w, a], [0, a]], dtype=float)
    c = shapely.Polygon(v).centroid
    return (v - [c.x, c.y]).round(6).tolist()


def l_spec(w: float, a: float, primitives=("push",)) -> ObjectSpec:
    return ObjectSpec("ell", tuple(primitives), np.array(l_polygon(w, a)))


def write_case(path, w: float, a: float, primitives=("push",)):
    """A two-object case: the L (moved and turned by 0.7 rad) and a small box."""
    case = {"format": "remp-case/1", "name": path.stem,
            "workspace": {"x": [-0.36, 0.42], "y": [-0.76, -0.24]},
            "objects": [{"name": "ell", "primitives": list(primitives),
                         "polygon": l_polygon(w, a), "height": 0.05,
                         "start": [0.0, -0.45, 0.3], "goal": [0.15, -0.55, -0.4]},
                        {"name": "box", "primitives": ["pick_place"],
                         "polygon": [[-0.03, -0.02], [0.03, -0.02], [0.03, 0.02], [-0.03, 0.02]],
                         "height": 0.04, "start": [-0.2, -0.6, 0.0], "goal": [-0.15, -0.4, 0.5]}]}
    path.write_text(yaml.safe_dump(case, sort_keys=False))
    return path


# -- the choice ------------------------------------------------------------------------
def test_a_rectangle_is_sealed_at_its_centroid_wherever_its_origin_is():
    poly = np.array([[0.0, 0.0], [0.08, 0.0], [0.08, 0.05], [0.0, 0.05]])  # origin at a corner
    choice = choose_seal_point(ObjectSpec("r", ("pick_place",), poly))
    assert choice.ok
    np.testing.assert_allclose(choice.point, [0.04, 0.025], atol=1e-9)
    assert choice.margin_m == pytest.approx(0.025 - REACH, abs=1e-6)
    assert choice.best_margin_m == pytest.approx(0.025 - REACH, abs=1e-4)


def test_a_25_mm_arm_has_margin_and_a_20_mm_arm_has_not():
    wide = choose_seal_point(l_spec(0.025, 0.08))
    assert wide.ok and wide.margin_m >= SEAL_TOLERANCE_M - 1e-9
    # the largest inscribed circle sits in the corner, wider than one arm
    assert wide.best_margin_m == pytest.approx(0.025 * np.sqrt(2) / (1 + np.sqrt(2)) - REACH,
                                               abs=1e-4)
    narrow = choose_seal_point(l_spec(0.020, 0.08))
    assert not narrow.ok and narrow.best_margin_m < SEAL_TOLERANCE_M
    np.testing.assert_allclose(narrow.point, narrow.best_point)


def test_the_43_mm_l_is_not_sealed_at_its_centroid_origin():
    """Arms 43 mm wide and 90.2 mm long: the centroid lies 6 mm from the inner edges'
    lines (8.5 mm from the inner corner): the 16 mm cup overhangs there."""
    spec = l_spec(0.043, 0.0902)
    assert seal_margin(spec, (0.0, 0.0)) < 0.0
    choice = choose_seal_point(spec)
    assert choice.ok
    assert choice.margin_m == pytest.approx(SEAL_TOLERANCE_M, abs=1e-4)  # the nearest point
    assert np.hypot(*choice.point) > 0.003
    # the nearest point to the centroid with enough margin: nothing nearer has it
    region = shapely.Polygon(spec.polygon)
    feasible = region.buffer(-(REACH + SEAL_TOLERANCE_M))
    assert feasible.distance(shapely.Point(0, 0)) == pytest.approx(np.hypot(*choice.point),
                                                                   abs=1e-4)


def test_the_tolerance_and_the_cup_come_from_the_check():
    spec = l_spec(0.025, 0.08)
    assert not choose_seal_point(spec, SealCheck(tolerance_m=0.006)).ok
    assert choose_seal_point(spec, SealCheck(cup_diameter_m=0.010, tolerance_m=0.006)).ok


# -- plans -----------------------------------------------------------------------------
def test_plans_record_the_seal_point_and_read_it_back(tmp_path):
    case = load_case(write_case(tmp_path / "l43.yaml", 0.043, 0.0902))
    action = Action.push(0, [case.start[0], case.goal[0]], seal_point=(-0.0026, -0.0024))
    doc = plan_to_dict(Plan(case.name, "x", {}, [action], True, 0.0), case, RobotTimeModel())
    assert doc["actions"][0]["seal_point"] == [-0.0026, -0.0024]
    back = actions_from_dict(json.loads(json.dumps(doc)), case)
    assert back[0].seal_point == (-0.0026, -0.0024)
    doc["actions"][0]["seal_point"] = [0.01]
    with pytest.raises(PlanFormatError, match=r"actions\[0\]\.seal_point"):
        actions_from_dict(doc, case)
    del doc["actions"][0]["seal_point"]  # optional: older plans have none
    assert actions_from_dict(doc, case)[0].seal_point is None


def test_the_validator_refuses_a_recorded_seal_point_without_margin(tmp_path):
    case = load_case(write_case(tmp_path / "l43.yaml", 0.043, 0.0902))
    path = [case.start[0], case.goal[0]]
    at_origin = validate_actions(case, [Action.push(0, path, seal_point=(0.0, 0.0))])
    assert not at_origin.valid
    assert "seal point (+0.0, +0.0) mm" in at_origin.errors[0] and "margin" in at_origin.errors[0]
    chosen = tuple(choose_seal_point(case.objects[0]).point)
    assert validate_actions(case, [Action.push(0, path, seal_point=chosen)]).valid


# -- where the cup goes ----------------------------------------------------------------
def test_the_cup_goes_to_the_seal_point_of_each_pose(tmp_path):
    case = load_case(write_case(tmp_path / "l43.yaml", 0.043, 0.0902))
    seal = (0.01, -0.004)
    action = Action.push(0, [case.start[0], [0.05, -0.5, 0.0], case.goal[0]], seal_point=seal)
    model = RobotTimeModel()
    phases = plan_action(action, case, model)
    cup = cup_path(action.path, seal)
    x, y, yaw = case.start[0]
    expected = [x + np.cos(yaw) * seal[0] - np.sin(yaw) * seal[1],
                y + np.sin(yaw) * seal[0] + np.cos(yaw) * seal[1]]
    np.testing.assert_allclose(cup[0, :2], expected, atol=1e-12)
    descend = next(p for p in phases if p.name == "descend")
    np.testing.assert_allclose(descend.segments[-1].end.xyz[:2], cup[0, :2], atol=1e-12)
    drag = next(p for p in phases if p.name == "drag")
    for k, seg in enumerate(drag.segments, start=1):
        np.testing.assert_allclose(seg.end.xyz[:2], cup[k, :2], atol=1e-12)
        assert seg.pivot is not None
    # the durations still equal the time model's (which times the cup's path too)
    assert [(p.name, p.seconds) for p in phases] == model.phases(action, case)
    assert next(p for p in phases if p.kind == ATTACH).name == "suction_on"


def test_a_pivot_moves_the_held_object_straight_while_the_wrist_turns():
    pivot = (0.012, -0.007)
    a = ToolWaypoint.at(0.1, -0.4, 0.1, 0.2)
    b = ToolWaypoint.at(0.2, -0.5, 0.1, 1.6)
    samples = segment_samples(a, b, 1.0, 1 / 240, 0.2, pivot)
    p0, p1 = pivot_point(a, pivot), pivot_point(b, pivot)
    for w in samples:
        p = pivot_point(w, pivot)
        u = float(np.dot(p - p0, p1 - p0) / np.dot(p1 - p0, p1 - p0))
        np.testing.assert_allclose(p, p0 + u * (p1 - p0), atol=1e-12)   # on the line ...
        assert (w.yaw - a.yaw) / (b.yaw - a.yaw) == pytest.approx(u, abs=1e-9)  # ... in step
    assert samples[-1] is b
    # without a pivot the tip itself moves straight (the old behaviour)
    plain = segment_samples(a, b, 1.0, 1 / 240, 0.2)
    mid = plain[len(plain) // 2]
    u = (mid.yaw - a.yaw) / (b.yaw - a.yaw)
    np.testing.assert_allclose(mid.xyz, a.xyz + u * (b.xyz - a.xyz), atol=1e-12)


def test_tip_lines_split_a_pivoted_drag_into_short_straight_lines(tmp_path):
    case = load_case(write_case(tmp_path / "l43.yaml", 0.043, 0.0902))
    seal = (0.01, -0.004)
    action = Action.push(0, [case.start[0], case.goal[0]], seal_point=seal)   # turns 0.7 rad
    phases = plan_action(action, case, RobotTimeModel())
    lines = tip_lines(phases)
    drag, split = (next(p for p in ps if p.name == "drag") for ps in (phases, lines))
    assert len(drag.segments) == 1 and len(split.segments) == int(np.ceil(0.7 / np.radians(5)))
    assert sum(s.seconds for s in split.segments) == pytest.approx(drag.segments[0].seconds)
    assert all(s.pivot is None for s in split.segments)
    np.testing.assert_allclose(split.segments[-1].end.xyz, drag.segments[0].end.xyz)
    # each line's end holds the object on its planned straight path
    descend = next(p for p in phases if p.name == "descend").segments[-1].end
    p0 = pivot_point(descend, drag.segments[0].pivot)
    p1 = pivot_point(drag.segments[0].end, drag.segments[0].pivot)
    for s in split.segments:
        p = pivot_point(s.end, drag.segments[0].pivot)
        assert np.linalg.norm(np.cross(p1 - p0, p - p0)) / np.linalg.norm(p1 - p0) < 1e-12
    # phases without a pivot are unchanged
    plain = plan_action(Action.push(0, action.path, seal_point=(0.0, 0.0)), case,
                        RobotTimeModel())
    assert tip_lines(plain)[4].segments == plain[4].segments


# -- the application: refused before planning, or solved ---------------------------------
@pytest.mark.parametrize("command", ["plan", "run"])
def test_a_20_mm_arm_is_refused_before_planning_naming_the_object_and_margin(
        tmp_path, capsys, command):
    case = write_case(tmp_path / "l20.yaml", 0.020, 0.08)
    out = tmp_path / "out"
    argv = (["plan", str(case)] if command == "plan"
            else ["run", "--robot", "sim", "--case", str(case), "--out", str(out)])
    assert main(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1
    assert "object 'ell'" in err[0] and "2.7 mm of margin" in err[0] and "3.0 mm" in err[0]
    assert not (out / "events.jsonl").exists()     # nothing ran, nothing moved


def _run(tmp_path, case, *extra):
    out = tmp_path / "run"
    code = main(["run", "--robot", "sim", "--case", str(case), "--seed", "0",
                 "--no-images", "--out", str(out), *extra])
    summary = json.loads((out / "summary.json").read_text())
    events = [json.loads(line) for line in (out / "events.jsonl").read_text().splitlines()]
    return code, summary, events


def test_a_push_only_l_with_25_mm_arms_is_solved_with_rgbd_perception(tmp_path):
    code, summary, events = _run(tmp_path, write_case(tmp_path / "l25.yaml", 0.025, 0.08))
    assert code == 0 and summary["solved"], summary.get("error")
    assert summary["faults"]["count"] == 0
    started = [e for e in events if e["event"] == "action_started" and e["object"] == "ell"]
    spec = load_case(tmp_path / "l25.yaml").objects[0]
    assert started and all(seal_margin(spec, e["seal_point"]) >= SEAL_TOLERANCE_M - 1e-6
                           for e in started)


def test_the_43_mm_l_is_solved_with_the_cup_off_its_origin(tmp_path):
    code, summary, events = _run(tmp_path, write_case(tmp_path / "l43.yaml", 0.043, 0.0902),
                                 "--perception", "truth")
    assert code == 0 and summary["solved"], summary.get("error")
    assert summary["faults"]["count"] == 0
    started = [e for e in events if e["event"] == "action_started" and e["object"] == "ell"]
    assert started and all(np.hypot(*e["seal_point"]) > 0.003 for e in started)
    # the object followed its planned path while held 3+ mm off its origin and turned
    assert summary["execution_error"]["max_mm"] < 0.5


def test_the_seal_tolerance_is_configured_and_checked(tmp_path, capsys):
    from app.config import load_config
    from planning.errors import BadInputError

    cfg = tmp_path / "cell.yaml"
    cfg.write_text("suction:\n  seal_tolerance_m: -0.001\n")
    with pytest.raises(BadInputError, match="suction.seal_tolerance_m"):
        load_config(cfg)
    # 25 mm arms leave 5.6 mm at best: a 6 mm tolerance refuses the L
    cfg.write_text("suction:\n  seal_tolerance_m: 0.006\n")
    assert load_config(cfg).suction.seal_check().tolerance_m == 0.006
    case = write_case(tmp_path / "l25.yaml", 0.025, 0.08)
    assert main(["plan", str(case), "--config", str(cfg)]) == 2
    err = capsys.readouterr().err
    assert "5.6 mm of margin" in err and "6.0 mm" in err and "object 'ell'" in err


def test_the_ur5e_programs_hold_a_drag_off_its_origin_on_the_planned_path(tmp_path):
    """Over the loopback sockets: the push's program sends the cup to the seal point and
    splits the turning drag into lines whose ends keep the object on its straight path."""
    from scipy.spatial.transform import Rotation

    from planning.arm.kinematics import tool_yaw
    from robot.ur.loopback_world import create

    case = load_case(write_case(tmp_path / "l43.yaml", 0.043, 0.0902))
    seal = tuple(choose_seal_point(case.objects[0]).point)
    action = Action.push(0, [case.start[0], case.goal[0]], seal_point=seal)   # 0.7 rad
    robot = create(case, power_on=True, confirm=lambda text: True)
    try:
        robot.connect()
        robot.home()
        robot.execute(action)
        moves = [args for _, fn, args in robot.controller.executed if fn == "movel"]
        final = robot.true_poses()[0]
    finally:
        robot.close()
    np.testing.assert_allclose(final[:2], case.goal[0, :2], atol=1e-6)
    # the drag's lines: every end of them holds the object's origin on the path
    phases = plan_action(action, case, RobotTimeModel())
    pivot = next(p for p in phases if p.name == "drag").segments[0].pivot
    path = case.goal[0, :2] - case.start[0, :2]
    on_path = 0
    for args in moves:
        pose = np.asarray(args[0], dtype=float)
        T = np.eye(4)
        T[:3, :3] = Rotation.from_rotvec(pose[3:6]).as_matrix()
        T[:3, 3] = pose[:3]
        origin = pivot_point(ToolWaypoint(pose[:3], tool_yaw(T)), pivot)[:2] - case.start[0, :2]
        off = abs(path[0] * origin[1] - path[1] * origin[0]) / np.linalg.norm(path)
        if off < 1e-5 \
                and -1e-6 <= np.dot(origin, path) / np.dot(path, path) <= 1 + 1e-6:
            on_path += 1
    # the descend, the lines of the drag (14 for 0.7 rad) and the retreat start or end on it
    assert on_path >= int(np.ceil(0.7 / np.radians(5)))
