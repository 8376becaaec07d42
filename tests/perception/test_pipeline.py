"""The pipeline on synthetic ray-cast frames: poses, names, remp-scene/1, errors."""
from __future__ import annotations

import json

import numpy as np
import pytest
from perception_synth import render_prisms

from perception.depth_noise import add_depth_noise
from perception.errors import ObjectCountError, OffWorkspaceError, PerceptionError
from perception.pipeline import FORMAT, perceive, poses_for_case
from perception.polygons import polygon_centroid
from perception.pose_fit import equivalent_pose
from planning.case import Case, ObjectSpec, Workspace, yaw_error

#: Synthetic frames are exact up to 1 mm depth quantisation.
SYNTH_POS_TOL = 0.002   # m
SYNTH_YAW_TOL_DEG = 2.0
#: With add_depth_noise (1.5 mm per pixel) and a region cut by the case's footprints.
NOISY_POS_TOL = 0.003   # m
NOISY_YAW_TOL_DEG = 3.0


def _rect(w, d):
    return np.array([[-w / 2, -d / 2], [w / 2, -d / 2], [w / 2, d / 2], [-w / 2, d / 2]])


OBJECTS = (
    ObjectSpec("box", ("pick_place",), _rect(0.10, 0.06), 0.05, 2, (0.85, 0.25, 0.2)),
    ObjectSpec("ell", ("push",), np.array([[0.06 * np.cos(t), 0.035 * np.sin(t)]
                                           for t in np.linspace(0, 2 * np.pi, 20, False)]),
               0.07, 2, (0.2, 0.4, 0.85)),
    ObjectSpec("L", ("pick_place",), np.array([[-0.03, -0.05], [0.05, -0.05], [0.05, -0.02],
                                               [0.0, -0.02], [0.0, 0.06], [-0.03, 0.06]]),
               0.04, 1, (0.3, 0.8, 0.3)),
)
START = np.array([[-0.15, -0.45, 0.3], [0.10, -0.60, -1.0], [0.25, -0.40, 2.6]])


def _case(start=START):
    return Case(name="synth3", workspace=Workspace(-0.36, 0.42, -0.76, -0.24),
                objects=OBJECTS, start=start, goal=start.copy())


def check_poses(state, case, truth, pos_tol, yaw_tol_deg):
    for j, obj in enumerate(case.objects):
        assert np.degrees(yaw_error(state[j, 2], truth[j, 2], obj.symmetry)) < yaw_tol_deg, obj.name
        same = equivalent_pose(state[j], obj.polygon, obj.symmetry, truth[j, 2])
        assert np.all(np.abs(same[:2] - truth[j, :2]) < pos_tol), obj.name


@pytest.fixture(scope="module")
def frame():
    return render_prisms(OBJECTS, START, name="synth_0")


def test_finds_every_object(frame):
    case = _case()
    res = perceive(frame, case)
    assert [o.name for o in res.objects] == ["box", "ell", "L"]
    state = poses_for_case(res, case)
    assert state.shape == (3, 3)
    check_poses(state, case, START, SYNTH_POS_TOL, SYNTH_YAW_TOL_DEG)
    assert res.complete and all(o.score > 0.85 for o in res.objects)
    for o, spec in zip(res.objects, case.objects):
        assert abs(o.height - spec.height) < 0.003


def test_noisy_frame(frame):
    case = _case()
    noisy = add_depth_noise(frame, seed=5, sigma=0.0015, drop=0.05)
    check_poses(poses_for_case(perceive(noisy, case), case), case, START, 0.004, 3.0)


def test_scene_document(frame):
    res = perceive(frame, _case())
    doc = json.loads(json.dumps(res.to_dict()))
    assert doc["format"] == FORMAT == "remp-scene/1"
    assert doc["frame"] == "synth_0"
    assert set(doc) >= {"format", "frame", "objects", "unmatched", "time_s"}
    assert doc["unmatched"] == [] and doc["time_s"] > 0
    for o in doc["objects"]:
        assert set(o) == {"name", "pose", "polygon", "height", "score"}
        assert len(o["pose"]) == 3 and all(len(v) == 2 for v in o["polygon"])
        assert 0.0 <= o["score"] <= 1.0


def test_without_case_objects_are_named_in_their_own_frame(frame):
    res = perceive(frame)
    assert sorted(o.name for o in res.objects) == ["obj0", "obj1", "obj2"]
    for o in res.objects:
        # Polygons are in the object frame: centred on the pose.
        assert np.linalg.norm(polygon_centroid(o.polygon)) < 0.003
        near = np.min(np.linalg.norm(START[:, :2] - o.pose[:2], axis=1))
        assert near < 0.03


def test_missing_object_raises_with_its_name():
    case = _case()
    f = render_prisms(OBJECTS[:2], START[:2])
    with pytest.raises(ObjectCountError) as info:
        perceive(f, case)
    assert "object 'L'" in info.value.one_line()
    res = perceive(f, case, strict=False)
    assert res.missing == ["L"] and not res.complete
    with pytest.raises(PerceptionError, match="object 'L'"):
        poses_for_case(res, case)


def test_object_off_the_workspace_is_named():
    start = START.copy()
    start[1, :2] = [0.43, -0.60]                 # half over the +x edge (heightmap margin)
    case = _case(start)
    f = render_prisms(OBJECTS, start)
    with pytest.raises(OffWorkspaceError) as info:
        perceive(f, case)
    assert "object 'ell'" in info.value.one_line()


def test_touching_look_alikes_are_split_when_the_case_says_two():
    grey = (0.6, 0.6, 0.6)
    objs = (ObjectSpec("sq", ("pick_place",), _rect(0.08, 0.08), 0.05, 4, grey),
            ObjectSpec("bar", ("pick_place",), _rect(0.12, 0.05), 0.05, 2, grey))
    start = np.array([[-0.05, -0.5, 0.0], [0.05, -0.5, 0.0]])   # touching, no gap
    case = Case(name="lookalike", workspace=Workspace(-0.36, 0.42, -0.76, -0.24),
                objects=objs, start=start, goal=start.copy())
    f = render_prisms(objs, start)
    assert len(perceive(f).objects) == 1          # one region without the case
    check_poses(poses_for_case(perceive(f, case), case), case, start, 0.003, 3.0)


def test_touching_look_alikes_are_split_past_a_larger_look_alike():
    """A 20 x 10 cm box and a 6 cm cube against its end, all grey, with a 23 x 10 cm box
    elsewhere, on a noisy frame: the long box's footprint lies 95 % inside the region of
    the pair, and the cut must still give the pair (not the long box and a leftover)."""
    grey = (0.6, 0.6, 0.6)
    objs = (ObjectSpec("box", ("pick_place",), _rect(0.20, 0.10), 0.05, 2, grey),
            ObjectSpec("cube", ("pick_place",), _rect(0.06, 0.06), 0.05, 4, grey),
            ObjectSpec("long", ("pick_place",), _rect(0.23, 0.10), 0.05, 2, grey))
    start = np.array([[-0.08, -0.45, 0.0], [0.05, -0.45, 0.0], [0.0, -0.62, 0.0]])
    case = Case(name="decoy", workspace=Workspace(-0.36, 0.42, -0.76, -0.24),
                objects=objs, start=start, goal=start.copy())
    f = add_depth_noise(render_prisms(objs, start), seed=0)
    res = perceive(f, case)
    assert [o.name for o in res.objects] == ["box", "cube", "long"]
    check_poses(poses_for_case(res, case), case, start, NOISY_POS_TOL, NOISY_YAW_TOL_DEG)


def test_bad_reference_is_bad_input(frame):
    from planning.errors import BadInputError
    with pytest.raises(BadInputError, match="reference"):
        perceive(frame, _case(), reference=np.zeros((2, 3)))


def test_a_raised_table_is_rejected(frame):
    import dataclasses

    from perception.errors import NoTablePlaneError
    T = np.array(frame.T_base_camera, dtype=float)
    T[2, 3] += 0.05                      # the camera thinks it is 5 cm higher than it is
    with pytest.raises(NoTablePlaneError, match="nominal table top"):
        perceive(dataclasses.replace(frame, T_base_camera=T), _case())


def _noisy_outline(seed: int = 9) -> np.ndarray:
    """A 100 x 60 mm rectangle as a case builder traces it: 11 vertices, each up to about
    1.5 mm off the true outline (seed 9: its half turn overlaps it by 0.949, the issue's
    rectangle)."""
    rng = np.random.default_rng(seed)
    w, h = 0.05, 0.03
    pts = [(-w, -h), (-0.02, -h), (0.02, -h), (w, -h), (w, 0.0), (w, h), (0.025, h),
           (-0.01, h), (-0.03, h), (-w, h), (-w, 0.002)]
    out = []
    for x, y in pts:
        nx = 0.0 if abs(abs(x) - w) > 1e-9 else np.sign(x)
        ny = 0.0 if abs(abs(y) - h) > 1e-9 else np.sign(y)
        d = rng.uniform(-0.0015, 0.0015)
        out.append((x + nx * d, y + ny * d))
    return np.array(out)


@pytest.mark.parametrize("hypothesis", [0.0, np.pi])
def test_a_near_symmetric_object_keeps_its_yaw_hypothesis_across_observations(hypothesis):
    """A true rectangle whose built outline (symmetry 1) overlaps itself turned half round
    by about 0.95: the mask cannot tell the two yaws apart, so each observation keeps the
    branch of the one before (the issue's 7 ``off_pose`` faults "obj3 1 mm 180 deg" on
    objects that had not moved)."""
    from shapely.geometry import Polygon

    from perception.outline_fit import self_overlap
    from perception.pose_fit import yaw_ambiguities

    outline = _noisy_outline()
    assert 0.94 < self_overlap(Polygon(outline), 180.0) < 0.95
    # not a look-alike rotation by the known-shape rule (0.96): only the branch rule holds it
    assert np.allclose(yaw_ambiguities(outline), [0.0])
    true = ObjectSpec("box", ("pick_place",), _rect(0.10, 0.06), 0.05, 2, (0.85, 0.25, 0.2))
    truth = np.array([[0.05, -0.5, 0.7]])
    built = ObjectSpec("obj0", ("pick_place",), outline, 0.05, 1, (0.85, 0.25, 0.2))
    start = truth.copy()
    start[0, 2] += hypothesis
    case = Case(name="near", workspace=Workspace(-0.36, 0.42, -0.76, -0.24),
                objects=(built,), start=start, goal=start.copy())
    reference = case.start
    for seed in (1, 2):
        frame = add_depth_noise(render_prisms((true,), truth, name=f"n{seed}"), seed=seed,
                                sigma=0.0015, drop=0.02)
        state = poses_for_case(perceive(frame, case, reference=reference), case)
        turn = np.degrees(yaw_error(state[0, 2], start[0, 2], 1))
        assert turn < NOISY_YAW_TOL_DEG, (seed, turn)
        reference = state


def test_a_fit_that_tells_the_yaws_apart_wins_over_the_reference():
    """A notched rectangle (its half turn overlaps it by 0.90): a reference half a turn
    off does not turn the fit."""
    notched = np.array([[-0.05, -0.03], [0.05, -0.03], [0.05, 0.015], [0.03, 0.015],
                        [0.03, 0.03], [-0.05, 0.03]])
    spec = ObjectSpec("notch", ("pick_place",), notched, 0.05, 1, (0.2, 0.4, 0.85))
    truth = np.array([[0.05, -0.5, -0.4]])
    case = Case(name="notch", workspace=Workspace(-0.36, 0.42, -0.76, -0.24),
                objects=(spec,), start=truth, goal=truth.copy())
    frame = add_depth_noise(render_prisms((spec,), truth), seed=3, sigma=0.0015, drop=0.02)
    wrong = truth.copy()
    wrong[0, 2] += np.pi
    state = poses_for_case(perceive(frame, case, reference=wrong), case)
    assert np.degrees(yaw_error(state[0, 2], truth[0, 2], 1)) < NOISY_YAW_TOL_DEG
