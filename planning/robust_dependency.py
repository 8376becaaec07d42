"""Dependency edges that survive the goal tolerance, and the lower bound they give.

:func:`planning.lower_bound.dependency_graph` draws ``i -> j`` when ``i``'s goal footprint
overlaps ``j``'s current footprint. A plan may leave ``i`` anywhere its goal test accepts:
``|dx|, |dy| <= position`` and a yaw within ``angle`` of the goal yaw plus a multiple of
``2 pi / symmetry``. A thin overlap can then be dodged, and a plan can beat that bound (the
planners do on generated cases). An edge is *robust* when ``i``'s footprint overlaps
``j``'s at **every** accepted pose; then ``j`` must leave before ``i`` is done, whatever the
plan does.

Test (sufficient, lengths in m, angles in rad). Let ``c`` be the goal position and
``F_k`` the goal footprint turned by ``2 pi k / symmetry`` about ``c``, for ``k`` in
``0..symmetry-1``. Every accepted pose is a turn of at most ``angle`` about ``c`` away from
some ``F_k``, plus a shift of at most ``sqrt(2) * position``. Under such a move, the point
of the object that covered ``x`` moves at most ``D(x) = sqrt(2) * position +
2 |x - c| sin(angle / 2)``. So ``x`` stays covered when its depth inside every ``F_k`` (its
distance to the boundary, inside) is at least ``D(x)``. The edge is robust when some point
``x`` lies at least ``inset`` inside ``j``'s footprint, and at least ``D(x) +
inset * (1 + 2 sin(angle / 2))`` inside every ``F_k``. Then a disc of radius ``inset`` is
covered by both objects at every accepted pose, and their overlap is at least
``pi inset^2`` (well above ``geometry.OVERLAP_AREA_TOL``). The erosions below are shapely
negative buffers, whose arcs at reflex corners are chords (about 0.1 mm off at these
radii); the ``inset`` absorbs that.

:class:`RobustOverlap` decides it in three steps, from the object's footprint eroded in its
own frame (computed once per object):

1. reject when the footprint eroded by the smallest ``D`` (at ``x = c``) misses ``j``'s
   footprint eroded by ``inset`` (a necessary condition);
2. accept when, for every ``k``, the footprint eroded by the largest ``D`` over the object
   (``|x - c|`` up to its radius) meets that eroded footprint of ``j`` in a common region
   of positive area;
3. otherwise test the points of a grid of step ``spacing`` over the overlap one by one.
"""
from __future__ import annotations

import math

import numpy as np
import shapely
from shapely import affinity
from shapely.geometry import Polygon

from planning.case import Case, Tolerance
from planning.geometry import footprint
from planning.lower_bound import LowerBound, dependency_graph, minimum_feedback_vertex_set_size

#: Grid step (m) of the sample points of step 3.
SAMPLE_SPACING = 0.002
#: Radius (m) of the disc both footprints must keep covering.
ROBUST_INSET = 0.002
#: Area (m^2) a region must exceed to count as non-empty in steps 1 and 2.
REGION_AREA_TOL = 1e-10


def _placed(local, pose) -> Polygon:
    """A polygon in the object frame placed at ``pose`` ``[x, y, yaw]``."""
    c, s = math.cos(pose[2]), math.sin(pose[2])
    return affinity.affine_transform(local, [c, -s, s, c, pose[0], pose[1]])


class RobustOverlap:
    """The robust-overlap test of one object (module docstring).

    Args:
        polygon: ``(m, 2)`` footprint vertices, object frame, m.
        symmetry: the goal test's order of rotational symmetry.
        tolerance: the case's goal tolerance.
        spacing: grid step (m) of step 3.
        inset: radius (m) of the disc that stays covered.
    """

    def __init__(self, polygon: np.ndarray, symmetry: int, tolerance: Tolerance = Tolerance(),
                 spacing: float = SAMPLE_SPACING, inset: float = ROBUST_INSET):
        self.polygon = np.asarray(polygon, dtype=float)
        self.symmetry = max(1, int(symmetry))
        self.spacing, self.inset = float(spacing), float(inset)
        self.sin_half = math.sin(tolerance.angle / 2)
        self.shift = math.sqrt(2.0) * tolerance.position
        self.pad = self.inset * (1 + 2 * self.sin_half)
        local = Polygon(self.polygon)
        radius = float(np.max(np.hypot(self.polygon[:, 0], self.polygon[:, 1])))
        self.core = local.buffer(-(self.shift + self.pad))
        self.kernel = local.buffer(-(self.shift + 2 * radius * self.sin_half + self.pad))

    def need(self, x: np.ndarray, y: np.ndarray, goal: np.ndarray) -> np.ndarray:
        """Depth (m) that points ``(x, y)`` need inside every ``F_k`` for goal ``goal``."""
        return (self.shift + 2.0 * np.hypot(x - goal[0], y - goal[1]) * self.sin_half
                + self.pad)

    def __call__(self, goal: np.ndarray, other) -> bool:
        """Whether the object overlaps the footprint ``other`` (shapely, case frame) at every
        pose the goal test accepts around ``goal`` ``[x, y, yaw]``."""
        goal = np.asarray(goal, dtype=float)
        target = other.buffer(-self.inset)
        if self.core.is_empty or target.is_empty:
            return False
        if shapely.intersection(_placed(self.core, goal), target).area <= REGION_AREA_TOL:
            return False
        turns = [[goal[0], goal[1], goal[2] + 2 * math.pi * k / self.symmetry]
                 for k in range(self.symmetry)]
        if not self.kernel.is_empty:
            region = target
            for pose in turns:
                region = shapely.intersection(region, _placed(self.kernel, pose))
            if region.area > REGION_AREA_TOL:
                return True
        return self._sampled(goal, target, turns)

    def _sampled(self, goal: np.ndarray, target, turns: list) -> bool:
        region = shapely.intersection(_placed(self.core, goal), target)
        x0, y0, x1, y1 = region.bounds
        h = self.spacing
        gx, gy = (a.ravel() for a in np.meshgrid(np.arange(x0 + h / 2, x1, h),
                                                 np.arange(y0 + h / 2, y1, h)))
        keep = shapely.contains_xy(region, gx, gy)
        gx, gy = gx[keep], gy[keep]
        need = self.need(gx, gy, goal)
        points = shapely.points(gx, gy)
        ok = np.ones(len(gx), dtype=bool)
        for pose in turns:
            turned = footprint(self.polygon, pose)
            ok &= shapely.contains_xy(turned, gx, gy)
            idx = np.flatnonzero(ok)
            if not len(idx):
                return False
            ok[idx] = shapely.distance(points[idx], turned.boundary) >= need[idx]
        return bool(ok.any())


def robust_overlap(polygon: np.ndarray, goal: np.ndarray, symmetry: int, other,
                   tolerance: Tolerance = Tolerance()) -> bool:
    """One-off :class:`RobustOverlap` test (build the class to test one object many times)."""
    return RobustOverlap(polygon, symmetry, tolerance)(goal, other)


def robust_dependency_graph(case: Case, state: np.ndarray | None = None) -> np.ndarray:
    """``(n, n)`` bool: the edges of :func:`~planning.lower_bound.dependency_graph` (on
    ``state``, default the start) that :class:`RobustOverlap` keeps under the case's
    tolerance."""
    state = case.start if state is None else state
    adj = dependency_graph(case, state)
    tests: dict[int, RobustOverlap] = {}
    for i, j in zip(*np.nonzero(adj)):
        obj = case.objects[i]
        test = tests.setdefault(int(i), RobustOverlap(obj.polygon, obj.symmetry, case.tolerance))
        adj[i, j] = test(case.goal[i], case.objects[j].footprint(state[j]))
    return adj


def robust_lower_bound(case: Case, state: np.ndarray | None = None) -> LowerBound:
    """Objects off goal plus the minimum feedback vertex set of the robust graph: a bound
    on the number of actions that no placement within the goal tolerance can beat."""
    state = case.start if state is None else state
    off = int(np.count_nonzero(~case.at_goal(state)))
    mfvs, exact = minimum_feedback_vertex_set_size(robust_dependency_graph(case, state))
    return LowerBound(actions=off + mfvs, off_goal=off, mfvs=mfvs, exact=exact)
