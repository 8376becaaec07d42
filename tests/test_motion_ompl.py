"""The OMPL RRT-Connect wrapper on its own (a point-like box around a wall)."""
from __future__ import annotations

import numpy as np

from planning.motion.ompl_path import plan_rrt_connect

#: Reference-point bounds (m).
BOUNDS = (0.0, 1.0, 0.0, 1.0)


def wall_checker(x: float, y: float, yaw: float) -> bool:
    """Free unless in the wall x in [0.45, 0.55], y < 0.8 (yaw ignored)."""
    return not (0.45 <= x <= 0.55 and y < 0.8)


def test_rrt_connect_goes_around_the_wall():
    r = plan_rrt_connect(wall_checker, [0.2, 0.2, 0.0], [0.8, 0.2, np.pi], BOUNDS, radius=0.05,
                         timeout_s=2.0, seed=1)
    assert r.status == "exact"
    assert np.array_equal(r.path[0], [0.2, 0.2, 0.0])
    assert np.array_equal(r.path[-1], [0.8, 0.2, np.pi])
    assert (r.path[:, 1] > 0.8).any()  # it went over the wall
    assert r.checks > 0


def test_rrt_connect_reports_invalid_ends_and_timeout():
    assert plan_rrt_connect(wall_checker, [0.5, 0.2, 0.0], [0.8, 0.2, 0.0], BOUNDS, 0.05,
                            timeout_s=0.1).status == "invalid_start"
    assert plan_rrt_connect(wall_checker, [0.2, 0.2, 0.0], [0.5, 0.5, 0.0], BOUNDS, 0.05,
                            timeout_s=0.1).status == "invalid_goal"

    def walled(x, y, yaw):  # a full-height wall: no solution
        return not (0.45 <= x <= 0.55)

    r = plan_rrt_connect(walled, [0.2, 0.2, 0.0], [0.8, 0.2, 0.0], BOUNDS, 0.05, timeout_s=0.05)
    assert r.status == "timeout" and r.path is None


def test_rrt_connect_is_deterministic_per_seed():
    a = plan_rrt_connect(wall_checker, [0.2, 0.2, 0.0], [0.8, 0.2, 0.0], BOUNDS, 0.05, seed=5)
    b = plan_rrt_connect(wall_checker, [0.2, 0.2, 0.0], [0.8, 0.2, 0.0], BOUNDS, 0.05, seed=5)
    np.testing.assert_array_equal(a.path, b.path)


#: Validity checks RRT-Connect may make past ``max_checks`` before its termination
#: condition is polled again (one extension's motion check).
CHECK_OVERSHOOT = 200


def test_a_check_budget_ends_the_search_independently_of_the_clock():
    def walled(x, y, yaw):  # a full-height wall: no solution
        return not (0.45 <= x <= 0.55)

    runs = [plan_rrt_connect(walled, [0.2, 0.2, 0.0], [0.8, 0.2, 0.0], BOUNDS, 0.05,
                             timeout_s=30.0, seed=3, max_checks=3000) for _ in range(2)]
    for r in runs:
        assert r.status == "timeout" and r.path is None
        assert 3000 <= r.checks <= 3000 + CHECK_OVERSHOOT
    assert runs[0].checks == runs[1].checks  # the same work for the same seed


def test_a_check_budget_still_finds_the_way_around_the_wall():
    r = plan_rrt_connect(wall_checker, [0.2, 0.2, 0.0], [0.8, 0.2, np.pi], BOUNDS, radius=0.05,
                         timeout_s=30.0, seed=1, max_checks=50000)
    assert r.status == "exact" and (r.path[:, 1] > 0.8).any()
