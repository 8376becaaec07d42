"""RANSAC table plane (real open3d): recovery, determinism, failures."""
from __future__ import annotations

import numpy as np
import pytest

from perception.errors import NoTablePlaneError, PerceptionError
from perception.table_plane import fit_table_plane

PLANE_ANGLE_TOL_DEG = 0.3
PLANE_OFFSET_TOL = 0.001


def _table(seed=0, tilt_deg=2.0, z0=0.01):
    rng = np.random.default_rng(seed)
    xy = rng.uniform([-0.4, -0.8], [0.4, -0.2], (30000, 2))
    t = np.radians(tilt_deg)
    z = z0 + np.tan(t) * xy[:, 0] + rng.normal(0, 0.001, len(xy))
    table = np.c_[xy, z]
    boxes = np.c_[rng.uniform(0, 0.1, (6000, 2)) + [0.0, -0.5], rng.uniform(0.02, 0.06, 6000)]
    normal = np.array([-np.sin(t), 0.0, np.cos(t)])
    return np.vstack([table, boxes]), normal, -normal @ np.array([0, 0, z0])


def test_recovers_tilted_table():
    pts, n_true, d_true = _table()
    p = fit_table_plane(pts, seed=3)
    ang = np.degrees(np.arccos(abs(p.normal @ n_true)))
    assert ang < PLANE_ANGLE_TOL_DEG
    assert abs(p.offset - d_true) < PLANE_OFFSET_TOL
    assert p.normal[2] > 0
    h = p.height_above(np.array([[0.0, -0.5, 0.05 + 0.01]]))
    assert abs(h[0] - 0.05) < 0.002


def test_seeded_fit_is_reproducible():
    # open3d's RANSAC is multithreaded; the least-squares refinement makes runs agree.
    pts, _, _ = _table(seed=1)
    a, b = fit_table_plane(pts, seed=7), fit_table_plane(pts, seed=7)
    assert np.allclose(a.normal, b.normal, atol=1e-9) and abs(a.offset - b.offset) < 1e-9


def test_no_plane_in_a_cloud():
    rng = np.random.default_rng(2)
    with pytest.raises(NoTablePlaneError) as info:
        fit_table_plane(rng.uniform(-1, 1, (5000, 3)), source="frame_x")
    assert isinstance(info.value, PerceptionError)
    assert "frame_x" in str(info.value) and "table_plane" in str(info.value)


def test_wall_is_not_a_table():
    rng = np.random.default_rng(3)
    wall = np.c_[np.zeros(5000), rng.uniform(-1, 1, (5000, 2))]
    with pytest.raises(NoTablePlaneError, match="tilted"):
        fit_table_plane(wall)


def test_too_few_points():
    with pytest.raises(NoTablePlaneError):
        fit_table_plane(np.zeros((2, 3)))
