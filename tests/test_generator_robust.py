"""``planning.robust_dependency``: dependency edges that no placement within the goal
tolerance avoids. Seeded Monte Carlo checks of the sufficient test; no timing."""
from __future__ import annotations

import math

import numpy as np
import pytest

from planning.case import Tolerance
from planning.generator.random_cases import GeneratorParams, generate_case
from planning.geometry import footprint, overlaps_elementwise
from planning.lower_bound import action_lower_bound, dependency_graph
from planning.robust_dependency import (RobustOverlap, robust_dependency_graph, robust_lower_bound,
                                        robust_overlap)

SQUARE = np.array([[-0.05, -0.05], [0.05, -0.05], [0.05, 0.05], [-0.05, 0.05]])
NARROW = np.array([[-0.10, -0.02], [0.10, -0.02], [0.10, 0.02], [-0.10, 0.02]])


def accepted_poses(rng, goal, symmetry, tol: Tolerance, k: int) -> np.ndarray:
    """``k`` random poses the goal test accepts around ``goal`` (corners of the box included)."""
    dx = rng.uniform(-tol.position, tol.position, (k, 2))
    dx[:4] = np.array([[1, 1], [1, -1], [-1, 1], [-1, -1]]) * tol.position
    turn = rng.integers(0, symmetry, k) * 2 * math.pi / symmetry
    dyaw = rng.uniform(-tol.angle, tol.angle, k)
    dyaw[:4] = tol.angle * np.array([1, -1, -1, 1])
    return np.column_stack([goal[0] + dx[:, 0], goal[1] + dx[:, 1], goal[2] + turn + dyaw])


def always_overlaps(polygon, goal, symmetry, other, rng, k=400) -> bool:
    poses = accepted_poses(rng, goal, symmetry, Tolerance(), k)
    polys = np.array([footprint(polygon, p) for p in poses], dtype=object)
    return bool(overlaps_elementwise(polys, other).all())


def test_a_deep_overlap_is_robust_and_a_thin_one_is_not():
    other = footprint(SQUARE, [0.0, 0.0, 0.0])
    assert robust_overlap(SQUARE, np.array([0.03, 0.0, 0.3]), 1, other)
    # 1 cm of overlap: a 1.5 cm shift dodges it
    thin = np.array([0.09, 0.0, 0.0])
    assert footprint(SQUARE, thin).intersection(other).area > 1e-4
    assert not robust_overlap(SQUARE, thin, 1, other)
    assert not always_overlaps(SQUARE, thin, 1, other, np.random.default_rng(0))


def test_an_object_narrower_than_the_tolerance_reach_is_never_robust():
    test = RobustOverlap(NARROW, 2)
    assert test.core.is_empty
    assert not test(np.array([0.0, 0.0, 0.0]), footprint(SQUARE, [0.0, 0.0, 0.0]))


L_SHAPE = np.array([[-0.06, -0.04], [0.07, -0.04], [0.07, 0.01], [0.0, 0.01], [0.0, 0.05],
                    [-0.06, 0.05]])
RECT = np.array([[-0.07, -0.045], [0.07, -0.045], [0.07, 0.045], [-0.07, 0.045]])


@pytest.mark.parametrize("poly, symmetry", [(L_SHAPE, 1), (RECT, 2), (SQUARE, 4)])
def test_robust_answers_hold_for_random_accepted_poses(poly, symmetry):
    rng = np.random.default_rng(symmetry)
    other = footprint(SQUARE, [0.0, 0.0, 0.4])
    robust = 0
    for _ in range(60):
        goal = np.array([rng.uniform(-0.07, 0.07), rng.uniform(-0.07, 0.07),
                         rng.uniform(-np.pi, np.pi)])
        if robust_overlap(poly, goal, symmetry, other):
            robust += 1
            assert always_overlaps(poly, goal, symmetry, other, rng, k=200), goal
    assert robust >= 5


def test_robust_graph_of_hard_cases_survives_the_tolerance():
    rng = np.random.default_rng(7)
    for n, seed in ((5, 0), (8, 1)):
        case = generate_case(n, seed, params=GeneratorParams(difficulty="hard"))
        adj = robust_dependency_graph(case)
        assert (adj <= dependency_graph(case, case.start)).all()
        for i, j in zip(*np.nonzero(adj)):
            o = case.objects[i]
            assert always_overlaps(o.polygon, case.goal[i], o.symmetry,
                                   case.objects[j].footprint(case.start[j]), rng, k=150)
        bound = robust_lower_bound(case)
        assert bound.actions == case.meta["robust_lower_bound_actions"]
        assert case.n < bound.actions <= action_lower_bound(case).actions


def test_the_robust_bound_never_exceeds_the_plain_one_on_normal_cases():
    for seed in range(3):
        case = generate_case(6, seed)
        assert robust_lower_bound(case).actions <= action_lower_bound(case).actions
