"""Cylinders, boxes and bowls in the simulator: their bodies, resting poses, the wrist
camera's view into a bowl, and pick-n-place / push of each."""
from __future__ import annotations

import math

import numpy as np
import pytest

from planning.actions import Action
from planning.case_io import case_from_dict
from planning.object_models import bowl_geometry, rectangle_polygon, round_polygon, solid_volume

#: Settled objects must be at their set pose within these (m, degrees).
REST_POS_TOL = 0.001
REST_YAW_TOL_DEG = 0.5
#: An executed object must land within these of the commanded pose (m, degrees).
LANDING_POS_TOL = 0.005
LANDING_YAW_TOL_DEG = 3.0
#: Deprojected heights must match the model within this (m).
HEIGHT_TOL = 0.002


def models_case():
    def obj(name, prims, polygon, height, start, goal, model):
        return {"name": name, "primitives": prims, "polygon": np.round(polygon, 5).tolist(),
                "height": height, "start": start, "goal": goal, "model": model}
    return case_from_dict({
        "format": "remp-case/1", "name": "models",
        "workspace": {"x": [-0.36, 0.42], "y": [-0.76, -0.24]},
        "objects": [
            obj("cyl", ["pick_place"], round_polygon(0.04), 0.09, [-0.2, -0.4, 0.3],
                [-0.22, -0.62, -1.0], {"type": "cylinder"}),
            obj("box", ["push"], rectangle_polygon(0.12, 0.07), 0.06, [0.05, -0.4, 0.4],
                [0.03, -0.58, -0.2], {"type": "box"}),
            obj("bowl", ["pick_place"], round_polygon(0.08), 0.07, [0.28, -0.45, 0.0],
                [0.25, -0.64, 0.8], {"type": "bowl"}),
        ]}, "models.yaml")


@pytest.fixture
def case():
    return models_case()


@pytest.fixture
def robot(case):
    from robot.sim.backend import SimRobot
    with SimRobot(case) as r:
        yield r


def pose_error(a, b) -> tuple[float, float]:
    d = np.asarray(a) - np.asarray(b)
    return float(np.hypot(d[0], d[1])), float(abs(np.degrees(np.angle(np.exp(1j * d[2])))))


def test_bodies_shapes_and_masses(robot, case):
    from robot.sim.object_models import BOWL_PIECES
    from robot.sim.scene import HEAVY_DENSITY, LIGHT_DENSITY
    p = robot.client
    kinds = {"cyl": p.GEOM_CYLINDER, "box": p.GEOM_BOX}
    for spec, obj in zip(case.objects, robot.scene.objects):
        shapes = p.getCollisionShapeData(obj.body, -1)
        if spec.name in kinds:
            assert [s[2] for s in shapes] == [kinds[spec.name]]
        else:
            assert len(shapes) == 1 + BOWL_PIECES and all(s[2] == p.GEOM_MESH for s in shapes)
        density = LIGHT_DENSITY if spec.can_pick else HEAVY_DENSITY
        assert obj.mass == pytest.approx(density * solid_volume(spec), rel=1e-9)
        lo, hi = p.getAABB(obj.body)                   # AABBs include about 2 mm of margin
        assert lo[2] == pytest.approx(0.0, abs=3e-3)
        assert hi[2] == pytest.approx(spec.height, abs=3e-3)
    bowl = robot.scene.objects[case.index("bowl")]
    # the bowl's centre of mass sits low, on its axis
    assert np.allclose(bowl.com_offset[:2], 0.0, atol=1e-9)
    assert 0.0 < bowl.com_offset[2] < case.objects[2].height / 2


def test_pose_round_trip_is_exact(robot, case):
    poses = case.start + [[0.01, -0.02, 2.0], [-0.01, 0.0, -2.5], [0.0, 0.01, 3.1]]
    robot.scene.set_poses(poses)
    got = robot.scene.poses()
    assert np.allclose(got[:, :2], poses[:, :2], atol=1e-9)
    assert np.allclose(np.angle(np.exp(1j * (got[:, 2] - poses[:, 2]))), 0.0, atol=1e-9)


def test_models_rest_at_their_poses(robot, case):
    robot._hold(1.0)                                  # on top of connect()'s settling
    for i, (got, want) in enumerate(zip(robot.true_poses(), case.start)):
        pos, yaw = pose_error(got, want)
        assert pos < REST_POS_TOL and yaw < REST_YAW_TOL_DEG, (case.objects[i].name, pos, yaw)
        assert robot.scene.tilt(i) < math.radians(0.5)
        assert abs(robot.scene.object_transform(i)[2, 3]) < 1e-3


def height_at(frame, xy, z_guess: float) -> float:
    """Height (m, base frame) of the surface the camera sees at table point ``xy``."""
    T_cam_base = np.linalg.inv(frame.T_base_camera)
    p = T_cam_base[:3, :3] @ np.array([xy[0], xy[1], z_guess]) + T_cam_base[:3, 3]
    K = frame.intrinsics
    u, v = int(round(K.fx * p[0] / p[2] + K.cx)), int(round(K.fy * p[1] / p[2] + K.cy))
    z = float(frame.depth[v, u])
    ray = np.array([(u - K.cx) / K.fx * z, (v - K.cy) / K.fy * z, z])
    return float((frame.T_base_camera[:3, :3] @ ray + frame.T_base_camera[:3, 3])[2])


def test_wrist_camera_sees_into_the_bowl(robot, case):
    frame = robot.capture()
    poses = robot.true_poses()
    i = case.index("bowl")
    geo = bowl_geometry(case.objects[i])
    x, y = poses[i, :2]
    floor = height_at(frame, (x, y), geo.bottom)
    rim_r = (geo.rim + geo.inner_rim) / 2
    rims = [height_at(frame, (x + rim_r * math.cos(a), y + rim_r * math.sin(a)), geo.height)
            for a in np.linspace(0, 2 * np.pi, 8, endpoint=False)]
    assert floor == pytest.approx(geo.bottom, abs=HEIGHT_TOL)
    assert np.allclose(rims, geo.height, atol=HEIGHT_TOL), rims
    # half way up the inside wall: below the rim, above the floor
    r_mid = (geo.floor + geo.inner_rim) / 2
    wall = height_at(frame, (x + r_mid, y), (geo.bottom + geo.height) / 2)
    assert geo.bottom + 0.01 < wall < geo.height - 0.01
    # the cylinder and the box show their tops
    for name in ("cyl", "box"):
        k = case.index(name)
        top = height_at(frame, poses[k, :2], case.objects[k].height)
        assert top == pytest.approx(case.objects[k].height, abs=HEIGHT_TOL), name


@pytest.mark.parametrize("name", ["cyl", "bowl"])
def test_pick_place(robot, case, name):
    i = case.index(name)
    p = robot.true_poses()
    action = Action.pick_place(i, p[i], case.goal[i])
    res = robot.execute(action)
    pos, yaw = pose_error(res.poses_after[i], case.goal[i])
    assert pos < LANDING_POS_TOL and yaw < LANDING_YAW_TOL_DEG, (pos, yaw)
    assert robot.scene.tilt(i) < math.radians(1.0)
    others = [k for k in range(case.n) if k != i]
    assert np.allclose(res.poses_after[others, :2], p[others, :2], atol=0.001)


def test_push_of_a_box(robot, case):
    i = case.index("box")
    p = robot.true_poses()[i]
    action = Action.push(i, [p, p + [0.0, -0.08, -0.3], case.goal[i]])
    res = robot.execute(action)
    pos, yaw = pose_error(res.poses_after[i], case.goal[i])
    assert pos < LANDING_POS_TOL and yaw < LANDING_YAW_TOL_DEG, (pos, yaw)
    assert robot.scene.tilt(i) < math.radians(1.0)
