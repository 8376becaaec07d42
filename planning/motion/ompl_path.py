"""SE(2) paths with OMPL RRT-Connect (ompl 2.0.1, PyPI nanobind bindings).

One function, :func:`plan_rrt_connect`: an ``SE2StateSpace`` bounded by the
workspace (reference-point positions, metres), a Python validity callable
``is_valid(x, y, yaw) -> bool``, RRT-Connect with a time limit, then
``PathSimplifier.simplifyMax``. The yaw sub-space is weighted by the object's
``radius`` so that the state distance approximates vertex travel (m) and the
motion-validity resolution is about ``check_step`` metres of vertex travel.
Returned paths are *not* trusted by the caller: the push planner re-validates
them with the swept check.

Seeding: OMPL has one process-wide RNG seed. Every call reseeds it with its
``seed`` (OMPL logs "Random number generation already started" on reseeding but
does reset its sampler seeds; the message is silenced here), so a call with the
same inputs and seed returns the same path within one process.
"""
from __future__ import annotations

import math
import time
from contextlib import contextmanager
from dataclasses import dataclass
from typing import Callable, Sequence

import numpy as np
from ompl import base as ob
from ompl import geometric as og
from ompl import util as ou

#: Default motion-validity step (m of vertex travel) between checked states.
CHECK_STEP = 0.005


@dataclass(frozen=True)
class OmplResult:
    """Outcome of one RRT-Connect query.

    Attributes:
        path: ``(k, 3)`` waypoints ``[x, y, yaw]`` from start to goal (simplified), or ``None``.
        status: ``"exact"``, ``"timeout"`` (no exact solution within the limit),
            ``"invalid_start"`` or ``"invalid_goal"``.
        solve_s: wall-clock seconds in ``solve`` (planning only).
        simplify_s: seconds in the path simplifier.
        checks: number of validity-checker calls.
    """

    path: np.ndarray | None
    status: str
    solve_s: float
    simplify_s: float
    checks: int


@contextmanager
def _ompl_log_level(level):
    """Temporarily set OMPL's (process-wide) log level, restoring it afterwards."""
    previous = ou.getLogLevel()
    ou.setLogLevel(level)
    try:
        yield
    finally:
        ou.setLogLevel(previous)


def _ompl_yaw(yaw: float) -> float:
    """Yaw wrapped to OMPL's SO(2) range [-pi, pi) (pi itself fails its bounds check)."""
    y = math.remainder(float(yaw), 2.0 * math.pi)
    return -math.pi if y >= math.pi else y


def seed_ompl(seed: int) -> None:
    """Seed OMPL's process-wide RNG (silencing its re-seeding message)."""
    with _ompl_log_level(ou.LogLevel.LOG_NONE):
        try:
            ou.RNG.setSeed(int(seed) & 0x7FFFFFFF)
        except (RuntimeError, ValueError):  # some builds refuse to reseed; keep going
            pass


def plan_rrt_connect(is_valid: Callable[[float, float, float], bool], start: Sequence[float],
                     goal: Sequence[float], bounds: Sequence[float], radius: float,
                     timeout_s: float = 0.5, seed: int = 0, check_step: float = CHECK_STEP,
                     simplify: bool = True, planner_range: float | None = None,
                     max_checks: int | None = None) -> OmplResult:
    """Plan an SE(2) path from ``start`` to ``goal`` with RRT-Connect.

    Args:
        is_valid: ``(x, y, yaw) -> bool`` state validity (m, m, rad); must not raise.
        start, goal: poses ``[x, y, yaw]``.
        bounds: ``(x_min, x_max, y_min, y_max)`` of the reference point (m).
        radius: moved polygon's largest vertex distance from its origin (m), the
            weight of the yaw sub-space.
        timeout_s: planning time limit (s); with ``max_checks``, only a safety cap.
        max_checks: stop after this many state-validity checks instead of on the clock,
            so the answer depends on the seed only, not on the machine's load.
        seed: OMPL RNG seed for this call.
        check_step: motion-validity resolution (m of weighted state distance).
        simplify: run ``PathSimplifier.simplifyMax`` on the solution.
        planner_range: RRT-Connect step (weighted state distance); OMPL's default if None.

    Returns:
        An :class:`OmplResult`; ``path[0]``/``path[-1]`` equal ``start``/``goal``.
    """
    seed_ompl(seed)
    count = [0]

    def checker(state) -> bool:
        count[0] += 1
        return bool(is_valid(state.getX(), state.getY(), state.getYaw()))

    space = ob.SE2StateSpace()
    b = ob.RealVectorBounds(2)
    b.setLow(0, float(bounds[0]))
    b.setHigh(0, float(bounds[1]))
    b.setLow(1, float(bounds[2]))
    b.setHigh(1, float(bounds[3]))
    space.setBounds(b)
    space.setSubspaceWeight(1, max(float(radius), 1e-3))
    ss = og.SimpleSetup(space)
    ss.setStateValidityChecker(checker)
    si = ss.getSpaceInformation()
    si.setStateValidityCheckingResolution(check_step / space.getMaximumExtent())
    s = space.allocState()
    s.setX(float(start[0]))
    s.setY(float(start[1]))
    s.setYaw(_ompl_yaw(start[2]))
    g = space.allocState()
    g.setX(float(goal[0]))
    g.setY(float(goal[1]))
    g.setYaw(_ompl_yaw(goal[2]))
    if not checker(s):
        return OmplResult(None, "invalid_start", 0.0, 0.0, count[0])
    if not checker(g):
        return OmplResult(None, "invalid_goal", 0.0, 0.0, count[0])
    ss.setStartAndGoalStates(s, g)
    planner = og.RRTConnect(si)
    if planner_range is not None:
        planner.setRange(float(planner_range))
    ss.setPlanner(planner)
    with _ompl_log_level(ou.LogLevel.LOG_WARN):
        t0 = time.perf_counter()
        if max_checks is None:
            ss.solve(float(timeout_s))
        else:
            cap = t0 + float(timeout_s)
            ss.solve(ob.PlannerTerminationCondition(
                lambda: count[0] >= max_checks or time.perf_counter() > cap))
        solve_s = time.perf_counter() - t0
        if not ss.haveExactSolutionPath():
            return OmplResult(None, "timeout", solve_s, 0.0, count[0])
        path = ss.getSolutionPath()
        t1 = time.perf_counter()
        if simplify and path.getStateCount() > 2:
            og.PathSimplifier(si).simplifyMax(path)
        simplify_s = time.perf_counter() - t1
    out = np.array([[path.getState(i).getX(), path.getState(i).getY(), path.getState(i).getYaw()]
                    for i in range(path.getStateCount())], dtype=float)
    out[0] = np.asarray(start, dtype=float)
    out[-1] = np.asarray(goal, dtype=float)
    return OmplResult(out, "exact", solve_s, simplify_s, count[0])

