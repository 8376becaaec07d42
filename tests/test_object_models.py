"""The optional ``model`` of an object: loading, round trips, every rejection rule, the
grasp height, derived geometry, and the robot-time model with models (prisms unchanged)."""
from __future__ import annotations

import math

import numpy as np
import pytest
import yaml

from planning.actions import Action
from planning.case import BOWL, BOX, CYLINDER, ObjectModel, ObjectSpec
from planning.case_io import case_from_dict, case_to_dict, dump_case, load_case, save_case
from planning.cost import RobotTimeModel, action_tool_yaws, trapezoid_time
from planning.errors import CaseFormatError
from planning.geometry import wrap_angle
from planning.object_models import (CENTRE_TOL, ROUND_TOL, BowlGeometry, bowl_geometry,
                                    rectangle_fit, rectangle_polygon, round_fit, round_polygon,
                                    solid_volume)


def models_case_dict() -> dict:
    """Three modelled objects (a cylinder, a box and a bowl) and a plain prism."""
    def obj(name, polygon, height, start, goal, model=None, prims=("pick_place",)):
        d = {"name": name, "primitives": list(prims), "polygon": np.asarray(polygon).tolist(),
             "height": height, "start": start, "goal": goal}
        if model is not None:
            d["model"] = model
        return d
    return {
        "format": "remp-case/1", "name": "models",
        "workspace": {"x": [-0.36, 0.42], "y": [-0.76, -0.24]},
        "objects": [
            obj("cyl", round_polygon(0.04), 0.09, [-0.2, -0.4, 0.3], [-0.2, -0.6, 0.0],
                {"type": "cylinder"}),
            obj("box", rectangle_polygon(0.12, 0.07), 0.06, [0.05, -0.4, 0.4],
                [0.05, -0.6, 0.0], {"type": "box"}, prims=("push",)),
            obj("bowl", round_polygon(0.08), 0.07, [0.28, -0.45, 0.0], [0.25, -0.65, 0.0],
                {"type": "bowl", "wall": 0.005}),
            obj("slab", rectangle_polygon(0.08, 0.05), 0.03, [-0.25, -0.68, 0.0],
                [-0.05, -0.7, 0.0]),
        ],
    }


@pytest.fixture
def mdict() -> dict:
    return models_case_dict()


def reject(data, *fragments) -> str:
    with pytest.raises(CaseFormatError) as info:
        case_from_dict(data, "bad.yaml")
    msg = info.value.one_line()
    assert "\n" not in msg and msg.startswith("bad.yaml"), msg
    for frag in fragments:
        assert frag in msg, msg
    return msg


def test_models_load(mdict):
    case = case_from_dict(mdict, "ok.yaml")
    cyl, box, bowl, slab = case.objects
    assert cyl.model == ObjectModel("cylinder") and cyl.model_type == CYLINDER
    assert box.model_type == BOX
    assert bowl.model == ObjectModel("bowl", {"wall": 0.005})
    assert bowl.model.value("wall") == 0.005 and bowl.model.value("base_ratio") == 0.6
    assert bowl.model.value("bottom") == 0.008
    assert slab.model is None and slab.model_type == "prism"


def test_round_trip_keeps_the_model_and_prisms_have_none(mdict, tmp_path):
    case = case_from_dict(mdict, "ok.yaml")
    data = case_to_dict(case)
    assert data["objects"][0]["model"] == {"type": "cylinder"}
    assert data["objects"][2]["model"] == {"type": "bowl", "wall": 0.005}
    assert "model" not in data["objects"][3]
    back = load_case(save_case(case, tmp_path / "m.yaml"))
    assert [o.model for o in back.objects] == [o.model for o in case.objects]
    assert dump_case(back) == dump_case(case)


def test_explicit_prism_and_null_are_the_default(mdict):
    mdict["objects"][3]["model"] = {"type": "prism"}
    mdict["objects"][1]["model"] = None
    case = case_from_dict(mdict, "ok.yaml")
    assert case.objects[3].model is None and case.objects[1].model is None
    assert "model" not in yaml.safe_load(dump_case(case))["objects"][3]


def test_object_spec_keeps_its_old_constructor():
    spec = ObjectSpec("a", ("pick_place",), rectangle_polygon(0.05, 0.04), 0.05, 1, None)
    assert spec.model is None and spec.grasp_height == 0.05


def test_grasp_height(mdict):
    mdict["objects"][2]["model"]["bottom"] = 0.01
    cyl, box, bowl, slab = case_from_dict(mdict, "ok.yaml").objects
    assert cyl.grasp_height == 0.09 and box.grasp_height == 0.06 and slab.grasp_height == 0.03
    assert bowl.grasp_height == 0.01
    default = ObjectSpec("b", ("pick_place",), round_polygon(0.08), 0.07, model=ObjectModel(BOWL))
    assert default.grasp_height == 0.008


# -- rejections: each names the file, the object and the field ---------------------------
@pytest.mark.parametrize("raw, field, words", [
    ("cylinder", "model", "mapping"),
    ({"radius": 0.04}, "model.type", "missing"),
    ({"type": "cone"}, "model.type", "unknown model type"),
    ({"type": "cylinder", "wall": 0.01}, "model.wall", "unknown key"),
    ({"type": "bowl", "lid": True}, "model.lid", "unknown key"),
    ({"type": "bowl", "wall": "thin"}, "model.wall", "expected a number"),
    ({"type": "bowl", "wall": float("nan")}, "model.wall", "not finite"),
    ({"type": "bowl", "bottom": 0.0}, "model.bottom", "positive"),
    ({"type": "bowl", "base_ratio": -0.5}, "model.base_ratio", "positive"),
    ({"type": "bowl", "base_ratio": 1.2}, "model.base_ratio", "at most 1"),
    ({"type": "bowl", "bottom": 0.07}, "model.bottom", "thinner than the height"),
    ({"type": "bowl", "wall": 0.06}, "model.wall", "no floor"),
])
def test_bad_model_keys(mdict, raw, field, words):
    mdict["objects"][2]["model"] = raw
    reject(mdict, "object 'bowl'", f"field '{field}'", words)


def test_cylinder_needs_a_round_polygon(mdict):
    mdict["objects"][0]["polygon"] = rectangle_polygon(0.08, 0.08).tolist()
    msg = reject(mdict, "object 'cyl'", "field 'model'", "round polygon")
    assert f"{ROUND_TOL * 1000:g} mm" in msg
    # an ellipse 2 mm off round passes, 4 mm off does not
    t = np.linspace(0, 2 * np.pi, 32, endpoint=False)
    for dr, ok in ((0.002, True), (0.004, False)):
        mdict["objects"][0]["polygon"] = np.column_stack([0.04 * np.cos(t),
                                                          (0.04 - dr) * np.sin(t)]).tolist()
        if ok:
            case_from_dict(mdict, "ok.yaml")
        else:
            reject(mdict, "object 'cyl'", "field 'model'", "round polygon")


def test_round_models_need_their_centroid_at_the_origin(mdict):
    for k, name in ((0, "cyl"), (2, "bowl")):
        data = models_case_dict()
        shift = 2 * CENTRE_TOL
        data["objects"][k]["polygon"] = (round_polygon(0.04) + [shift, 0.0]).tolist()
        reject(data, f"object '{name}'", "field 'model'", "centroid", "origin")
    mdict["objects"][0]["polygon"] = (round_polygon(0.04) + [0.0005, 0.0]).tolist()
    case_from_dict(mdict, "ok.yaml")


def test_bowl_needs_a_round_polygon(mdict):
    mdict["objects"][2]["polygon"] = rectangle_polygon(0.16, 0.1).tolist()
    reject(mdict, "object 'bowl'", "field 'model'", "round polygon")


def test_box_needs_a_rectangle(mdict):
    mdict["objects"][1]["polygon"] = round_polygon(0.05, 5).tolist()
    reject(mdict, "object 'box'", "field 'model'", "4 vertices")
    mdict["objects"][1]["polygon"] = [[-0.06, -0.035], [0.06, -0.035], [0.07, 0.035],
                                      [-0.05, 0.035]]
    reject(mdict, "object 'box'", "field 'model'", "deg off 90")
    # a rotated, off-centre rectangle is a box
    c, s = math.cos(0.3), math.sin(0.3)
    rect = rectangle_polygon(0.12, 0.07) @ np.array([[c, s], [-s, c]]) + [0.01, 0.0]
    mdict["objects"][1]["polygon"] = rect.tolist()
    box = case_from_dict(mdict, "ok.yaml").objects[1]
    centre, (length, width), yaw, corner = rectangle_fit(box.polygon)
    assert np.allclose(centre, [0.01, 0.0]) and corner < 1e-6
    assert sorted([length, width]) == pytest.approx([0.07, 0.12])


# -- derived geometry -----------------------------------------------------------------
def test_round_fit_and_volumes():
    poly = round_polygon(0.05)
    centre, radius, deviation = round_fit(poly)
    assert np.allclose(centre, 0.0, atol=1e-12) and radius == pytest.approx(0.05)
    # the outline comes nearest at the edge midpoints
    assert deviation == pytest.approx(0.05 * (1 - math.cos(math.pi / 32)))
    assert round_fit(rectangle_polygon(0.08, 0.08))[2] == pytest.approx(0.04 * (math.sqrt(2) - 1))
    cyl = ObjectSpec("c", ("pick_place",), poly, 0.1, model=ObjectModel(CYLINDER))
    assert solid_volume(cyl) == pytest.approx(math.pi * 0.05 ** 2 * 0.1)
    box = ObjectSpec("b", ("pick_place",), rectangle_polygon(0.1, 0.04), 0.05,
                     model=ObjectModel(BOX))
    assert solid_volume(box) == pytest.approx(0.1 * 0.04 * 0.05)
    prism = ObjectSpec("p", ("pick_place",), rectangle_polygon(0.1, 0.04), 0.05)
    assert solid_volume(prism) == pytest.approx(0.1 * 0.04 * 0.05)


def frustum(h, r1, r2):
    return math.pi * h / 3 * (r1 * r1 + r1 * r2 + r2 * r2)


def test_bowl_geometry_volume_and_centre_of_mass():
    spec = ObjectSpec("b", ("pick_place",), round_polygon(0.08), 0.07, model=ObjectModel(BOWL))
    geo = bowl_geometry(spec)
    assert geo.rim == pytest.approx(0.08) and geo.base == pytest.approx(0.048)
    assert geo.wall == 0.006 and geo.bottom == 0.008 and geo.height == 0.07
    assert 0.0 < geo.floor < geo.outer_at_bottom and geo.inner_rim < geo.rim
    # the wall is `wall` thick perpendicular to the slope
    slope = math.atan2(geo.rim - geo.base, geo.height)
    assert (geo.rim - geo.inner_rim) * math.cos(slope) == pytest.approx(geo.wall)
    # volume: the outer frustum minus the inner one
    outer = frustum(geo.height, geo.base, geo.rim)
    inner = frustum(geo.height - geo.bottom, geo.floor, geo.inner_rim)
    volume, com_z = geo.volume_and_com_z()
    assert volume == pytest.approx(outer - inner, rel=1e-9)
    assert solid_volume(spec) == pytest.approx(volume)
    assert 0.0 < com_z < geo.height / 2
    # a cylinder-shaped cup (base_ratio 1): shell volume by hand
    cup = BowlGeometry((0, 0), 0.05, 0.1, 0.05, 0.005, 0.01)
    v, _ = cup.volume_and_com_z()
    assert v == pytest.approx(math.pi * 0.05 ** 2 * 0.1 - math.pi * 0.045 ** 2 * 0.09)


# -- the robot-time model --------------------------------------------------------------
def old_phases(model: RobotTimeModel, action: Action, case) -> list[tuple[str, float]]:
    """The time model as it was before object models (object tops at ``height``); the
    transits are the joint-space ones of the cell layout."""
    obj = case.objects[action.obj]
    free = lambda d: trapezoid_time(d, model.tool_speed, model.tool_accel)  # noqa: E731
    top = model.table_z + obj.height
    above = model.table_z + model.approach_height
    start = np.array([*action.from_pose[:2], above])
    end = np.array([*action.to_pose[:2], above])
    yaws = action_tool_yaws(action.path, model.home_yaw_for(case.workspace))
    out = [("approach", model.transit_time(case.workspace, start, yaws[0])),
           ("descend", free(above - top)),
           ("suction_on", model.suction_on_s)]
    tallest = max(o.height for o in case.objects)
    transfer_z = max(above, model.table_z + tallest + obj.height + model.lift_clearance)
    d_xy = float(np.linalg.norm(action.to_pose[:2] - action.from_pose[:2]))
    d_yaw = abs(float(wrap_angle(action.to_pose[2] - action.from_pose[2])))
    rot = trapezoid_time(d_yaw, model.wrist_speed, model.wrist_accel)
    floor = model.line_joint_floor(action.from_pose, action.to_pose, d_yaw)
    out += [("lift", free(transfer_z - top)), ("transfer", max(free(d_xy), rot, floor)),
            ("place", free(transfer_z - top)), ("release", model.suction_off_s),
            ("retreat", free(above - top)),
            ("return", model.transit_time(case.workspace, end, yaws[-1]))]
    return out


def test_time_model_is_unchanged_for_prisms(small_case):
    model = RobotTimeModel(table_z=0.01, approach_height=0.05)   # transfer above the approach
    for i in (0, 1):
        action = Action.pick_place(i, small_case.start[i], small_case.goal[i])
        assert model.phases(action, small_case) == old_phases(model, action, small_case)


def test_time_model_uses_the_grasp_height(mdict):
    case = case_from_dict(mdict, "ok.yaml")
    model = RobotTimeModel()
    i = case.index("bowl")
    bowl = case.objects[i]
    action = Action.pick_place(i, case.start[i], case.goal[i])
    phases = dict(model.phases(action, case))
    free = lambda d: trapezoid_time(d, model.tool_speed, model.tool_accel)  # noqa: E731
    assert phases["descend"] == free(model.approach_height - bowl.grasp_height)
    tallest = max(o.height for o in case.objects)
    transfer_z = max(model.approach_height, tallest + bowl.grasp_height + model.lift_clearance)
    assert phases["lift"] == pytest.approx(free(transfer_z - bowl.grasp_height))
    assert phases["retreat"] == phases["descend"]
    # the same footprint as a prism of the bowl's height descends less far
    prism = ObjectSpec("p", bowl.primitives, bowl.polygon, bowl.height)
    assert phases["descend"] > free(model.approach_height - prism.grasp_height)


def test_sim_tool_plan_seals_on_the_bowl_floor(mdict):
    from planning.arm.phases import SEAL_GAP, plan_action
    case = case_from_dict(mdict, "ok.yaml")
    model = RobotTimeModel()
    for name in ("bowl", "cyl"):
        i = case.index(name)
        action = Action.pick_place(i, case.start[i], case.goal[i])
        phases = {p.name: p for p in plan_action(action, case, model)}
        grasp_z = phases["descend"].segments[-1].end.xyz[2]
        assert grasp_z == pytest.approx(case.objects[i].grasp_height + SEAL_GAP)
        assert phases["place"].segments[-1].end.xyz[2] == pytest.approx(grasp_z)
        # carried, the object's bottom clears the tallest object by the lift clearance
        lift_z = phases["lift"].segments[-1].end.xyz[2]
        tallest = max(o.height for o in case.objects)
        assert lift_z - grasp_z >= tallest + model.lift_clearance - 1e-12


def test_loopback_world_seals_on_the_bowl_floor(mdict):
    from planning.arm.kinematics import tool_down_pose
    from planning.arm.phases import SEAL_GAP
    from robot.ur.loopback_world import LoopbackWorld
    case = case_from_dict(mdict, "ok.yaml")
    i = case.index("bowl")
    x, y, _ = case.start[i]
    world = LoopbackWorld(case)
    world.on_suction(0, True, tool_down_pose(x, y, case.objects[i].height + SEAL_GAP, 0.0))
    assert world.held is None                       # the rim height is not the grasp surface
    world.on_suction(0, True, tool_down_pose(x, y, case.objects[i].grasp_height + SEAL_GAP, 0.0))
    assert world.held == i
