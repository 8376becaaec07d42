"""The PyBullet scene: object bodies, pose write/read round trip, resting stability."""
from __future__ import annotations

import numpy as np
import pytest

pb = pytest.importorskip("pybullet")

from robot.sim.convex import convex_pieces  # noqa: E402
from robot.sim.scene import Scene  # noqa: E402

#: Resting objects may creep at most this over the settling time (m, rad).
REST_POS_TOL = 2e-4
REST_YAW_TOL = np.radians(0.05)


@pytest.fixture
def scene(demo_case):
    from pybullet_utils import bullet_client
    client = bullet_client.BulletClient(connection_mode=pb.DIRECT)
    client.setPhysicsEngineParameter(fixedTimeStep=1 / 240, numSolverIterations=50,
                                     deterministicOverlappingPairs=1)
    client.setGravity(0, 0, -9.81)
    scene = Scene(client, demo_case)
    yield scene
    scene.close()
    client.disconnect()


def test_bodies_per_object(scene, demo_case):
    assert len(scene.objects) == demo_case.n
    for spec, obj in zip(demo_case.objects, scene.objects):
        assert obj.name == spec.name and obj.height == spec.height and obj.mass > 0
        # one rigid body whose compound shape has one convex piece per part
        assert scene.client.getNumJoints(obj.body) == 0
        shapes = scene.client.getCollisionShapeData(obj.body, -1)
        assert len(shapes) == len(convex_pieces(spec.polygon))
    assert len(convex_pieces(demo_case.objects[demo_case.index("L3")].polygon)) > 1


def test_pose_round_trip_and_heights(scene, demo_case):
    rng = np.random.default_rng(0)
    poses = demo_case.start + rng.uniform(-0.01, 0.01, demo_case.start.shape)
    poses[:, 2] = np.angle(np.exp(1j * rng.uniform(-4, 4, demo_case.n)))
    scene.set_poses(poses)
    got = scene.poses()
    assert np.allclose(got[:, :2], poses[:, :2], atol=1e-9)
    assert np.allclose(np.angle(np.exp(1j * (got[:, 2] - poses[:, 2]))), 0.0, atol=1e-9)
    for i, spec in enumerate(demo_case.objects):
        # AABBs include the collision margin (about 2 mm)
        lo, hi = scene.client.getAABB(scene.objects[i].body)
        assert lo[2] == pytest.approx(0.0, abs=3e-3) and hi[2] == pytest.approx(spec.height, abs=3e-3)


def test_objects_rest_on_the_table(scene, demo_case):
    scene.set_poses(demo_case.start)
    for _ in range(240 * 3):
        scene.client.stepSimulation()
    d = scene.poses() - demo_case.start
    assert np.abs(d[:, :2]).max() < REST_POS_TOL
    assert np.abs(np.angle(np.exp(1j * d[:, 2]))).max() < REST_YAW_TOL
    assert max(scene.tilt(i) for i in range(demo_case.n)) < np.radians(0.5)
