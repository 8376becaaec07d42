"""Wrist camera geometry: depth deprojects onto the table plane and onto object tops."""
from __future__ import annotations

import numpy as np

from perception.frame import D455_848x480

#: Deprojected table / object-top heights must match within this (m).
HEIGHT_TOL = 0.002


def deproject(frame, u: int, v: int) -> np.ndarray:
    """Base-frame point of pixel (column u, row v) from the frame's depth."""
    z = float(frame.depth[v, u])
    K = frame.intrinsics
    p_cam = np.array([(u - K.cx) / K.fx * z, (v - K.cy) / K.fy * z, z])
    return frame.T_base_camera[:3, :3] @ p_cam + frame.T_base_camera[:3, 3]


def project(frame, p_base) -> tuple[int, int]:
    T_cam_base = np.linalg.inv(frame.T_base_camera)
    p = T_cam_base[:3, :3] @ np.asarray(p_base) + T_cam_base[:3, 3]
    K = frame.intrinsics
    return int(round(K.fx * p[0] / p[2] + K.cx)), int(round(K.fy * p[1] / p[2] + K.cy))


def test_frame_format(demo_robot):
    f = demo_robot.capture()
    assert f.color.shape == (480, 848, 3) and f.color.dtype == np.uint8
    assert f.depth.shape == (480, 848) and f.depth.dtype == np.float32
    assert f.intrinsics == D455_848x480
    assert f.source == "sim"
    assert f.timestamp == demo_robot.sim_time_s
    R = f.T_base_camera[:3, :3]
    assert np.allclose(R @ R.T, np.eye(3), atol=1e-9) and np.isclose(np.linalg.det(R), 1.0)
    # looking down: the optical axis is -z of the base
    assert np.allclose(R[:, 2], [0, 0, -1], atol=1e-6)
    assert 0.5 <= f.T_base_camera[2, 3] <= 0.6


def test_table_pixels_deproject_to_table_plane(demo_robot, demo_case):
    f = demo_robot.capture()
    ws = demo_case.workspace
    # free table points near the workspace corners (inside the outline)
    for x, y in [(ws.x_min + 0.02, ws.y_min + 0.02), (ws.x_min + 0.02, ws.y_max - 0.02),
                 (ws.x_max - 0.02, ws.y_max - 0.02), (-0.25, -0.30)]:
        u, v = project(f, [x, y, 0.0])
        p = deproject(f, u, v)
        assert abs(p[2]) < HEIGHT_TOL, (x, y, p)
        assert np.hypot(p[0] - x, p[1] - y) < 0.003


def test_workspace_corners_in_view(demo_robot, demo_case):
    """The whole workspace is seen, also the top of a 0.1 m object at its edges."""
    f = demo_robot.capture()
    ws = demo_case.workspace
    for z in (0.0, 0.1):
        for x in (ws.x_min, ws.x_max):
            for y in (ws.y_min, ws.y_max):
                u, v = project(f, [x, y, z])
                assert 0 <= u < f.intrinsics.width and 0 <= v < f.intrinsics.height, (x, y, z)


def test_object_tops_deproject_to_their_height(demo_robot, demo_case):
    f = demo_robot.capture()
    poses = demo_robot.true_poses()
    for spec, pose in zip(demo_case.objects, poses):
        u, v = project(f, [pose[0], pose[1], spec.height])
        p = deproject(f, u, v)
        assert abs(p[2] - spec.height) < HEIGHT_TOL, (spec.name, p)
        # and the colour is the object's
        assert np.allclose(f.color[v, u] / 255.0, spec.color, atol=0.35), spec.name


def test_background_depth_is_invalid_zero():
    from robot.sim.camera import FAR_M, NEAR_M, depth_from_buffer
    d = depth_from_buffer(np.array([[1.0, 0.0]]), NEAR_M, FAR_M)
    assert d[0, 0] == 0.0 and np.isclose(d[0, 1], NEAR_M)


def test_the_arm_and_cup_stay_out_of_view(demo_robot, demo_case):
    """Every pixel sees the table or an object: nothing nearer than the tallest top."""
    f = demo_robot.capture()
    tallest = max(o.height for o in demo_case.objects)
    cam_height = f.T_base_camera[2, 3]
    assert np.all(f.depth > 0.0)                         # the table fills the view
    assert f.depth.min() > cam_height - tallest - HEIGHT_TOL
    assert f.depth.max() < cam_height / np.cos(np.radians(60))
