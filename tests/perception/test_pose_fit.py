"""Polygons and SE(2) pose fits from masks, modulo symmetry."""
from __future__ import annotations

import numpy as np
import pytest
from matplotlib.path import Path as MplPath

from perception.heightmap import Grid
from perception.polygons import mask_polygon, polygon_area, polygon_centroid, polygon_extents
from perception.pose_fit import equivalent_pose, fit_pose, principal_yaw, reduce_yaw
from planning.case import yaw_error

POS_TOL = 0.0015   # m, on exact rasterised masks at 2 mm pixels
YAW_TOL_DEG = 1.0

GRID = Grid.over((0.0, 0.4, -0.3, 0.0), 0.002)
RECT = np.array([[-0.06, -0.03], [0.06, -0.03], [0.06, 0.03], [-0.06, 0.03]])
SQUARE = np.array([[-0.04, -0.04], [0.04, -0.04], [0.04, 0.04], [-0.04, 0.04]])
L_SHAPE = np.array([[-0.03, -0.05], [0.05, -0.05], [0.05, -0.02], [0.0, -0.02],
                    [0.0, 0.06], [-0.03, 0.06]])


def rasterise(polygon, pose, grid=GRID):
    c, s = np.cos(pose[2]), np.sin(pose[2])
    world = polygon @ np.array([[c, s], [-s, c]]) + pose[:2]
    rc = np.stack(np.meshgrid(np.arange(grid.rows), np.arange(grid.cols), indexing="ij"), -1)
    centres = grid.pixel_to_world(rc.reshape(-1, 2))       # pixel centres inside the polygon
    return MplPath(world).contains_points(centres).reshape(grid.shape)


@pytest.mark.parametrize("polygon, k, pose", [
    (L_SHAPE, 1, [0.2, -0.15, 2.3]),
    (L_SHAPE, 1, [0.17, -0.12, -1.1]),
    (RECT, 2, [0.21, -0.16, 2.5]),
    (SQUARE, 4, [0.19, -0.14, -2.0]),
])
def test_fit_recovers_pose_modulo_symmetry(polygon, k, pose):
    fit = fit_pose(rasterise(polygon, pose), GRID, polygon, k)
    assert -np.pi / k < fit.pose[2] <= np.pi / k + 1e-12
    assert np.degrees(yaw_error(fit.pose[2], pose[2], k)) < YAW_TOL_DEG
    same = equivalent_pose(fit.pose, polygon, k, pose[2])
    assert np.all(np.abs(same[:2] - np.array(pose[:2])) < POS_TOL)
    assert fit.score > 0.9


def test_off_centre_origin_and_symmetry_keep_the_footprint():
    poly = RECT + [0.02, 0.01]                # the object frame's origin is not the centroid
    pose = np.array([0.2, -0.15, 2.8])
    fit = fit_pose(rasterise(poly, pose), GRID, poly, 2)
    # The reported yaw differs by pi, but the footprint is the same.
    placed = rasterise(poly, fit.pose)
    truth = rasterise(poly, pose)
    assert (placed & truth).sum() / (placed | truth).sum() > 0.95


def test_reduce_yaw_and_equivalent_pose():
    assert np.isclose(reduce_yaw(np.pi, 1), np.pi)
    assert np.isclose(reduce_yaw(-np.pi, 1), np.pi)
    assert np.isclose(reduce_yaw(2.5, 2), 2.5 - np.pi)
    assert np.isclose(reduce_yaw(np.radians(100), 4), np.radians(10))
    p = equivalent_pose([0.1, 0.2, 0.1], RECT, 2, 3.0)
    assert np.allclose(p, [0.1, 0.2, 0.1 + np.pi])


def test_mask_polygon_in_world_coordinates():
    pose = [0.2, -0.15, 0.4]
    m = rasterise(RECT, pose)
    poly = mask_polygon(m, GRID)
    assert 4 <= len(poly) <= 8
    assert np.allclose(polygon_centroid(poly), pose[:2], atol=0.0015)
    # Boundary through pixel centres: about half a pixel smaller all round.
    assert abs(polygon_area(poly) - 0.0072) < 0.0072 * 0.06
    assert np.allclose(polygon_extents(poly), [0.06, 0.12], atol=0.004)
    assert np.isclose(np.degrees(principal_yaw(m)), np.degrees(0.4), atol=1.0)


def test_nearest_equivalent_picks_the_reference_side():
    # A rectangle declared symmetry 1: the camera cannot tell yaw 0.3 from 0.3 + pi.
    from perception.pose_fit import nearest_equivalent, yaw_ambiguities
    assert np.allclose(yaw_ambiguities(RECT), [0.0, np.pi])
    assert np.allclose(yaw_ambiguities(SQUARE), np.arange(4) * np.pi / 2)
    assert np.allclose(yaw_ambiguities(L_SHAPE), [0.0])
    off = yaw_ambiguities(RECT)
    p = nearest_equivalent(np.array([0.2, -0.15, 0.3]), RECT, 1, off, reference_yaw=3.3)
    assert np.isclose(p[2], 0.3 + np.pi - 2 * np.pi) and np.allclose(p[:2], [0.2, -0.15])
    p = nearest_equivalent(np.array([0.2, -0.15, 0.3]), RECT, 1, off, reference_yaw=0.0)
    assert np.isclose(p[2], 0.3)
    # An L has no such ambiguity: the reference does not change the answer.
    p = nearest_equivalent(np.array([0.2, -0.15, 0.3]), L_SHAPE, 1, [0.0], reference_yaw=3.3)
    assert np.isclose(p[2], 0.3)
    # A nearly round decagon: ten look-alike yaws, 36 degrees apart.
    t = np.arange(10) * np.pi / 5
    deca = np.c_[0.045 * np.cos(t), 0.0445 * np.sin(t)]
    assert len(yaw_ambiguities(deca)) >= 5
