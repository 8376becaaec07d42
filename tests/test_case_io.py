"""Every loading rule of remp-case/1, paper import, and lossless round trips."""
from __future__ import annotations

import ast
import math

import numpy as np
import pytest
import yaml

from planning.case_io import (case_from_dict, case_to_dict, dump_case, import_paper_case, load_case,
                              resolve_case, save_case)
from planning.errors import CaseFormatError

#: Poses must survive import and YAML round trips to this precision (m, rad).
POSE_TOL = 1e-9


def reject(data, *fragments):
    with pytest.raises(CaseFormatError) as info:
        case_from_dict(data, "bad.yaml")
    msg = info.value.one_line()
    assert "\n" not in msg
    assert msg.startswith("bad.yaml")
    for frag in fragments:
        assert frag in msg, msg
    return msg


def test_valid_case_loads(case_dict):
    case = case_from_dict(case_dict, "ok.yaml")
    assert case.n == 3 and case.names == ("a", "b", "slab")
    assert case.objects[2].push_only and not case.objects[0].push_only
    assert case.tolerance.position == 0.015 and case.tolerance.angle_deg == 10.0
    assert case.frame == "robot_base"
    assert case.objects[0].height == 0.05 and case.objects[2].height == 0.04


@pytest.mark.parametrize("key", ["format", "name", "workspace", "objects"])
def test_missing_required_top_level(case_dict, key):
    del case_dict[key]
    reject(case_dict, f"field '{key}'", "missing")


@pytest.mark.parametrize("key", ["name", "primitives", "polygon", "start", "goal"])
def test_missing_required_object_field(case_dict, key):
    del case_dict["objects"][1][key]
    reject(case_dict, f"field '{key}'", "missing")


def test_unknown_format(case_dict):
    case_dict["format"] = "remp-case/2"
    reject(case_dict, "field 'format'", "unknown format")


def test_unknown_top_level_key(case_dict):
    case_dict["colour_scheme"] = "x"
    reject(case_dict, "unknown top-level key", "colour_scheme")


def test_meta_keys_are_kept(case_dict):
    case_dict["meta"] = {"source": "lab", "anything": [1, 2]}
    assert case_from_dict(case_dict).meta == {"source": "lab", "anything": [1, 2]}


@pytest.mark.parametrize("value", ["0.1", None, True, float("nan"), float("inf")])
def test_non_numeric_or_non_finite(case_dict, value):
    case_dict["objects"][0]["start"][0] = value
    reject(case_dict, "object 'a'", "field 'start'")


def test_non_finite_in_polygon(case_dict):
    case_dict["objects"][1]["polygon"][2][0] = float("nan")
    reject(case_dict, "object 'b'", "field 'polygon'", "not finite")


def test_self_intersecting_polygon(case_dict):
    case_dict["objects"][0]["polygon"] = [[-0.03, -0.03], [0.03, 0.03], [0.03, -0.03],
                                          [-0.03, 0.03]]
    reject(case_dict, "object 'a'", "field 'polygon'", "self-intersecting")


def test_degenerate_polygon(case_dict):
    case_dict["objects"][0]["polygon"] = [[0, 0], [0.01, 0.01], [0.02, 0.02]]
    reject(case_dict, "object 'a'", "field 'polygon'")


def test_too_few_vertices_after_closing_vertex_dropped(case_dict):
    case_dict["objects"][0]["polygon"] = [[0, 0], [0.05, 0], [0, 0]]
    reject(case_dict, "object 'a'", "polygon", "at least 3")


def test_unknown_primitive(case_dict):
    case_dict["objects"][2]["primitives"] = ["push", "throw"]
    reject(case_dict, "object 'slab'", "field 'primitives'", "throw")


def test_empty_primitives(case_dict):
    case_dict["objects"][2]["primitives"] = []
    reject(case_dict, "object 'slab'", "field 'primitives'")


def test_duplicate_names(case_dict):
    case_dict["objects"][1]["name"] = "a"
    reject(case_dict, "object 'a'", "duplicate")


def test_bad_name(case_dict):
    case_dict["objects"][1]["name"] = "bad name!"
    reject(case_dict, "field 'name'")


def test_start_collision(case_dict):
    case_dict["objects"][1]["start"] = [0.12, 0.1, 0.0]
    reject(case_dict, "field 'start'", "overlaps")


def test_goal_outside_workspace(case_dict):
    case_dict["objects"][0]["goal"] = [0.59, 0.1, 0.0]
    reject(case_dict, "object 'a'", "field 'goal'", "workspace")


def test_touching_is_not_overlap(case_dict):
    # a at x=0.1 spans [0.07, 0.13]; b at 0.19 spans [0.16, 0.22]; place b touching a
    case_dict["objects"][1]["start"] = [0.16, 0.1, 0.0]
    case_from_dict(case_dict)


def test_workspace_needs_min_below_max(case_dict):
    case_dict["workspace"]["x"] = [0.6, 0.0]
    reject(case_dict, "field 'workspace.x'")


def test_bad_symmetry_and_color(case_dict):
    case_dict["objects"][0]["symmetry"] = 0
    reject(case_dict, "object 'a'", "field 'symmetry'")
    case_dict["objects"][0]["symmetry"] = 4
    case_dict["objects"][0]["color"] = [1.2, 0, 0]
    reject(case_dict, "object 'a'", "field 'color'")


def test_unknown_object_key(case_dict):
    case_dict["objects"][0]["weight"] = 1.0
    reject(case_dict, "object 'a'", "weight")


def test_an_objects_mass_is_read_checked_and_written(case_dict):
    case_dict["objects"][0]["mass"] = 0.4
    case = case_from_dict(case_dict)
    assert case.objects[0].mass == 0.4 and case.objects[1].mass is None
    assert case_to_dict(case)["objects"][0]["mass"] == 0.4
    assert "mass" not in case_to_dict(case)["objects"][1]
    case_dict["objects"][0]["mass"] = -1.0
    reject(case_dict, "object 'a'", "mass")


def test_clockwise_polygon_normalised_and_closing_vertex_dropped(case_dict):
    cw = [[-0.03, -0.03], [-0.03, 0.03], [0.03, 0.03], [0.03, -0.03], [-0.03, -0.03]]
    case_dict["objects"][0]["polygon"] = cw
    poly = case_from_dict(case_dict).objects[0].polygon
    assert poly.shape == (4, 2)
    x, y = poly[:, 0], poly[:, 1]
    assert 0.5 * (np.dot(x, np.roll(y, -1)) - np.dot(np.roll(x, -1), y)) > 0


def test_yaw_wrapped(case_dict):
    case_dict["objects"][2]["goal"][2] = 0.5 + 2 * math.pi
    case = case_from_dict(case_dict)
    assert abs(case.goal[2, 2] - 0.5) < POSE_TOL


def test_not_yaml(tmp_path):
    p = tmp_path / "x.yaml"
    p.write_text("format: [unclosed\n")
    with pytest.raises(CaseFormatError, match="x.yaml.*not valid YAML"):
        load_case(p)


def test_missing_file(tmp_path):
    with pytest.raises(CaseFormatError, match="cannot read"):
        load_case(tmp_path / "nope.yaml")


def test_yaml_round_trip(case_dict, tmp_path):
    case = case_from_dict(case_dict)
    back = load_case(save_case(case, tmp_path / "c.yaml"))
    assert np.abs(back.start - case.start).max() <= POSE_TOL
    assert np.abs(back.goal - case.goal).max() <= POSE_TOL
    for a, b in zip(case.objects, back.objects):
        assert np.array_equal(a.polygon, b.polygon) and a.primitives == b.primitives


def test_packaged_demo_loads():
    case = resolve_case("demo")
    assert case.n >= 4


def test_unknown_packaged_name():
    with pytest.raises(CaseFormatError, match="no packaged case"):
        resolve_case("no_such_case_name")


def test_paper_text_rejects_non_literals(tmp_path):
    p = tmp_path / "evil.txt"
    p.write_text("obj_poses = __import__('os').system('true')\n")
    with pytest.raises(CaseFormatError, match="obj_poses"):
        load_case(p)


def test_paper_import_is_lossless(paper_dir, tmp_path):
    files = sorted(paper_dir.glob("*.txt"))
    assert len(files) == 40
    for f in files:
        raw = {}
        for line in f.read_text().splitlines():
            if "=" in line:
                k, v = line.split("=", 1)
                raw[k.strip()] = ast.literal_eval(v.strip())
        case = import_paper_case(f)
        back = case_from_dict(yaml.safe_load(dump_case(case)), "rt")
        for c in (case, back):
            assert c.n == len(raw["obj_poses"])
            start, goal = np.array(raw["obj_poses"], float), np.array(raw["obj_goal_poses"], float)
            assert np.abs(c.start[:, :2] - start[:, :2]).max() <= POSE_TOL
            assert np.abs(c.goal[:, :2] - goal[:, :2]).max() <= POSE_TOL
            dyaw = np.angle(np.exp(1j * (c.start[:, 2] - start[:, 2])))
            assert np.abs(dyaw).max() <= POSE_TOL
            for obj, poly, kind in zip(c.objects, raw["obj_polys"], raw["action_types"]):
                verts = {tuple(np.round(v, 12)) for v in poly}
                assert {tuple(np.round(v, 12)) for v in obj.polygon} == verts
                assert obj.primitives == (("pick_place",) if kind == 0 else ("push",))
