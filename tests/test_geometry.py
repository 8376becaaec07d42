"""Geometry against brute-force references (shapely one pair at a time, numpy loops)."""
from __future__ import annotations

import math

import numpy as np
import pytest
import shapely
from shapely.geometry import Polygon, box

from planning.case import Tolerance, at_goal_mask, yaw_error
from planning.geometry import (OVERLAP_AREA_TOL, any_collision, footprint, footprints_batch,
                               inflate, inside_workspace, overlap_matrix, transform_vertices,
                               transform_vertices_batch, wrap_angle)
from planning.motion.sweep import first_collision, interpolate_path

#: Numerical agreement between vectorised and reference transforms (m).
TRANSFORM_TOL = 1e-12

L_SHAPE = np.array([[0, 0], [0.1, 0], [0.1, 0.03], [0.03, 0.03], [0.03, 0.08], [0, 0.08]]) - 0.02


def random_polys(rng, k, spread=0.3):
    poses = np.column_stack([rng.uniform(0, spread, k), rng.uniform(0, spread, k),
                             rng.uniform(-np.pi, np.pi, k)])
    return footprints_batch(L_SHAPE, poses), poses


def test_wrap_angle_range():
    xs = np.linspace(-20, 20, 4001)
    w = wrap_angle(xs)
    assert np.all(w > -math.pi) and np.all(w <= math.pi)
    assert np.allclose(np.cos(w), np.cos(xs)) and np.allclose(np.sin(w), np.sin(xs))
    assert wrap_angle(-math.pi) == pytest.approx(math.pi)


def test_batch_transform_matches_single():
    rng = np.random.default_rng(0)
    poses = rng.uniform(-1, 1, (50, 3))
    batch = transform_vertices_batch(L_SHAPE, poses)
    for p, b in zip(poses, batch):
        ref = np.array([[math.cos(p[2]) * x - math.sin(p[2]) * y + p[0],
                         math.sin(p[2]) * x + math.cos(p[2]) * y + p[1]] for x, y in L_SHAPE])
        assert np.abs(b - ref).max() < TRANSFORM_TOL
        assert np.abs(transform_vertices(L_SHAPE, p) - ref).max() < TRANSFORM_TOL


def test_overlap_matrix_matches_pairwise():
    rng = np.random.default_rng(1)
    polys, _ = random_polys(rng, 25)
    m = overlap_matrix(list(polys))
    for i in range(25):
        for j in range(25):
            ref = i != j and polys[i].intersection(polys[j]).area > OVERLAP_AREA_TOL
            assert m[i, j] == ref


def test_any_collision_matches_loop():
    rng = np.random.default_rng(2)
    cands, _ = random_polys(rng, 200)
    obstacles, _ = random_polys(rng, 5)
    got = any_collision(cands, list(obstacles))
    ref = [any(c.intersection(o).area > OVERLAP_AREA_TOL for o in obstacles) for c in cands]
    assert got.tolist() == ref
    assert 0 < got.sum() < len(cands)


def test_touching_squares_do_not_collide():
    a, b = box(0, 0, 1, 1), box(1, 0, 2, 1)
    assert not any_collision(np.array([a], dtype=object), [b])[0]
    assert any_collision(np.array([a], dtype=object), [box(0.999, 0, 2, 1)])[0]


def test_inside_workspace_matches_within():
    rng = np.random.default_rng(3)
    polys, _ = random_polys(rng, 300, spread=0.4)
    bounds = (0.05, 0.35, 0.02, 0.33)
    ws = box(bounds[0], bounds[2], bounds[1], bounds[3])
    got = inside_workspace(polys, bounds)
    ref = [ws.buffer(1e-9).contains(p) for p in polys]
    assert got.tolist() == ref
    assert 0 < got.sum() < len(polys)


def test_inflate_grows_by_margin():
    sq = box(0, 0, 0.1, 0.1)
    grown = inflate(sq, 0.004)
    assert grown.contains(sq)
    assert shapely.hausdorff_distance(grown.exterior, sq.exterior) == pytest.approx(
        0.004 * math.sqrt(2), rel=1e-6)


def test_yaw_error_with_symmetry():
    assert yaw_error(math.pi / 2 + 0.01, 0.0, 4) == pytest.approx(0.01)
    assert yaw_error(math.pi, 0.0, 2) == pytest.approx(0.0, abs=1e-12)
    assert yaw_error(math.pi, 0.0, 1) == pytest.approx(math.pi)


def test_goal_test_per_axis_and_angle():
    tol = Tolerance(0.015, 10.0)
    goal = np.array([[0.0, 0.0, 0.0]])
    cases = [([0.015, -0.015, math.radians(10)], True), ([0.0151, 0, 0], False),
             ([0.0, 0.0, math.radians(10.5)], False), ([0.014, 0.014, -math.radians(9)], True)]
    for pose, expected in cases:
        assert at_goal_mask(np.array([pose]), goal, np.array([1]), tol)[0] == expected
    assert at_goal_mask(np.array([[0, 0, math.pi]]), goal, np.array([2]), tol)[0]


def test_interpolate_path_step_bound():
    path = np.array([[0, 0, 0], [0.2, 0.1, 3.0], [0.25, -0.1, -2.9]])
    radius = 0.1
    poses = interpolate_path(path, radius, max_step=0.001)
    d = np.linalg.norm(np.diff(poses[:, :2], axis=0), axis=1) + radius * np.abs(
        wrap_angle(np.diff(poses[:, 2])))
    assert d.max() <= 0.001 + 1e-12
    assert np.allclose(poses[0], path[0]) and np.allclose(poses[-1], path[-1])
    # the second segment goes the short way round (3.0 -> -2.9 is 0.38 rad, not 5.9)
    assert np.abs(wrap_angle(np.diff(poses[:, 2]))).sum() < 3.0 + 0.4 + 1e-9


def test_first_collision_detects_thin_wall():
    sq = np.array([[-0.02, -0.02], [0.02, -0.02], [0.02, 0.02], [-0.02, 0.02]])
    wall = Polygon([(0.1, -0.2), (0.102, -0.2), (0.102, 0.2), (0.1, 0.2)])
    bounds = (-0.5, 0.5, -0.5, 0.5)
    hit = first_collision(sq, np.array([[0, 0, 0], [0.3, 0, 0]]), [wall], bounds)
    assert hit is not None and hit[1] == "collision"
    assert first_collision(sq, np.array([[0, 0, 0], [0, 0.3, 0]]), [wall], bounds) is None
    out = first_collision(sq, np.array([[0, 0, 0], [0, 0.49, 0]]), [wall], bounds)
    assert out is not None and out[1] == "workspace"
    assert footprint(sq, [0, 0, 0]).area == pytest.approx(0.0016)


def test_object_footprint_memo_is_exact_and_not_pickled():
    import pickle

    from planning.case import ObjectSpec

    spec = ObjectSpec("box", ("pick_place",), np.array([[-0.02, -0.01], [0.02, -0.01],
                                                         [0.02, 0.01], [-0.02, 0.01]]))
    a = spec.footprint(np.array([0.1, 0.2, 0.3]))
    assert spec.footprint([0.1, 0.2, 0.3]) is a  # same pose: the memoised polygon
    b = spec.footprint([0.1, 0.2, 0.3 + 1e-12])  # any other pose: a new one
    assert b is not a and b.equals_exact(a, 1e-9)
    clone = pickle.loads(pickle.dumps(spec))
    assert "_footprint_cache" not in clone.__dict__
    assert clone.footprint([0.1, 0.2, 0.3]).equals_exact(a, 0.0)


def test_se2_compose_and_inverse():
    from planning.geometry import se2_compose, se2_inverse, transform_vertices
    a = np.array([0.3, -0.2, 2.5])
    b = np.array([0.05, 0.01, -1.0])
    ab = se2_compose(a, b)
    # placing a polygon at b, then the result at a, is placing it at a o b
    poly = np.array([[0.01, 0.0], [0.0, 0.02], [-0.01, -0.01]])
    assert np.allclose(transform_vertices(transform_vertices(poly, b), a),
                       transform_vertices(poly, ab))
    assert np.allclose(se2_compose(a, se2_inverse(a)), 0.0, atol=1e-12)
    assert np.allclose(se2_compose(se2_inverse(ab), ab), 0.0, atol=1e-12)
