"""Where the suction cup seals on an object: the seal point, chosen with margin and checked.

The case format leaves the seal point to the program (``case-format.md``: the object
frame's origin is the object's reference point, not a seal point). The cup holds an
object at the same point for a pick-n-place and for a drag:

- **Region.** The cup may seal on the object's flat top (:func:`seal_region`): the
  polygon of a prism, a box or a cylinder; the inside floor of a bowl.
- **Margin.** At a point ``p`` of the region, the margin is the distance from ``p`` to
  the region's outline less the cup's reach (its radius and the seal margin, the lip
  lying that far inside the edge): how far the cup may land off ``p`` and still seal
  (:func:`seal_margin`, metres). The most margin any point has is at the centre of the
  largest circle inside the region (``shapely.maximum_inscribed_circle``).
- **Enough.** A point has enough margin when its margin is at least ``tolerance_m``:
  the error of where the cup lands on the object, perception's and execution's
  (``SEAL_TOLERANCE_M``, below, with its numbers).
- **Choice** (:func:`choose_seal_point`). Among the points with enough margin the one
  nearest the footprint's area centroid (the centre of mass: the least torque on the
  seal in a lift or a drag); the centroid itself when it has enough (and the frame's
  origin when the centroid lies within ``ORIGIN_SNAP_M`` of it). An object with no
  such point has :attr:`SealChoice.ok` false: the application refuses it before planning
  (``app.cell_check``), never attempting and retrying it.

Every length is in metres, every point ``(2,)`` in the object frame (the frame the
case's polygon is given in). An action carries the seal point the planner used
(:attr:`planning.actions.Action.seal_point`, recorded as ``seal_point`` in plans); the
robot-time model, the tool paths of the simulator and of the UR5e programs
(:func:`planning.arm.phases.plan_action`) and the validator use it.
"""
from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np
import shapely
from shapely.ops import nearest_points

from planning.arm.tool import DEFAULT_CUP_DIAMETER_M, DEFAULT_SEAL_MARGIN_M
from planning.case import BOWL, Case, ObjectSpec
from planning.object_models import bowl_geometry

#: Error (m) of where the cup lands on an object, perception's and execution's together,
#: that a seal point's margin must cover. Measured (``docs/benchmarks.md``, the paper's 40
#: cases end to end in the simulator with RGB-D perception): perceived against true poses,
#: mean 1.45 mm and worst 2.88 mm with the D455 noise model (1.25 / 2.61 mm with the ideal
#: camera); the simulated arm puts the cup within 0.1 mm of its command and a UR5e
#: repeats within 0.03 mm. 3 mm covers the worst perception error seen at the start of
#: an action. Not covered: a yaw error moves a seal point ``r`` from the frame's origin by
#: up to ``r`` times it (0.5 mm for 16 mm at the worst 1.76 degrees); the loop's goal
#: margin :data:`planning.pose_uncertainty.PERCEPTION_POSE_ERROR` (3.2 mm) also bounds the
#: goal poses of cases built from images, which a seal never meets. A real cell's
#: hand-eye error comes on top: ``suction.seal_tolerance_m`` raises it.
SEAL_TOLERANCE_M = 0.003
#: Resolution (m) of the largest inscribed circle's search.
INSCRIBED_RESOLUTION_M = 1e-5
#: Segments per quarter circle of the inward offsets and discs used here.
QUAD_SEGS = 16
#: Bisection steps that move a chosen point towards the most-margin point until its
#: exact margin is enough (the offset outline is a polygonal approximation).
REFINE_STEPS = 30
#: A chosen point this close (m) to the frame's origin, where the origin has enough margin
#: too, is the origin: a case written with its origin at the centroid keeps it there
#: against the rounding of its vertices (10 micrometres in generated cases).
ORIGIN_SNAP_M = 1e-4
#: A seal point this close (m) to one where the cup was refused counts as the same point
#: (:func:`another_seal_point`).
SAME_POINT_M = 0.002


@dataclass(frozen=True)
class SealCheck:
    """The cup whose seal points are chosen and checked, and the tolerance they need.

    Attributes:
        cup_diameter_m: the cup's seal diameter (m).
        seal_margin_m: the lip must lie this far (m) inside the top's edge.
        tolerance_m: the margin (m) a seal point needs (``SEAL_TOLERANCE_M``).
    """

    cup_diameter_m: float = DEFAULT_CUP_DIAMETER_M
    seal_margin_m: float = DEFAULT_SEAL_MARGIN_M
    tolerance_m: float = SEAL_TOLERANCE_M

    @property
    def reach_m(self) -> float:
        """How far (m) the outline must be from the cup's axis for the lip to seal."""
        return self.cup_diameter_m / 2.0 + self.seal_margin_m


#: The default cup (16 mm, 1 mm seal margin) and tolerance.
DEFAULT_SEAL_CHECK = SealCheck()


@dataclass(frozen=True)
class SealChoice:
    """Where the cup seals on one object (object frame, m).

    Attributes:
        point: ``(2,)`` the chosen seal point: the point with enough margin nearest the
            centroid, or the most-margin point when none has enough (then ``ok`` is false).
        margin_m: the margin at ``point`` (m; negative: the cup overhangs there).
        best_point: ``(2,)`` the centre of the largest circle inside the region.
        best_margin_m: the margin there (m): the most any point has.
        ok: whether ``margin_m`` is at least the tolerance.
    """

    point: np.ndarray
    margin_m: float
    best_point: np.ndarray
    best_margin_m: float
    ok: bool


def seal_region(spec: ObjectSpec) -> shapely.Polygon:
    """The flat top the cup may seal on, object frame (m): the polygon, or a bowl's inside
    floor (a disc about the bowl's axis)."""
    if spec.model is not None and spec.model.type == BOWL:
        geometry = bowl_geometry(spec)
        return shapely.Point(*geometry.centre).buffer(geometry.floor, quad_segs=2 * QUAD_SEGS)
    return shapely.Polygon(spec.polygon)


def seal_margin(spec: ObjectSpec, point, check: SealCheck = DEFAULT_SEAL_CHECK) -> float:
    """The margin (m) of the cup at ``point`` ``(2,)`` (object frame) on ``spec``'s region:
    the distance to its outline less the cup's reach; negative when the cup overhangs."""
    return _margin(seal_region(spec), np.asarray(point, dtype=float), check.reach_m)


def _margin(region: shapely.Polygon, p: np.ndarray, reach: float) -> float:
    pt = shapely.Point(float(p[0]), float(p[1]))
    d = float(region.exterior.distance(pt))
    return (d if region.contains(pt) else -d) - reach


def choose_seal_point(spec: ObjectSpec, check: SealCheck = DEFAULT_SEAL_CHECK) -> SealChoice:
    """The seal point of ``spec`` for ``check``'s cup (module docstring)."""
    region = seal_region(spec)
    circle = shapely.maximum_inscribed_circle(region, INSCRIBED_RESOLUTION_M)
    best = np.asarray(circle.coords[0], dtype=float)
    best_margin = _margin(region, best, check.reach_m)
    if best_margin < check.tolerance_m:
        return SealChoice(best, best_margin, best, best_margin, False)
    feasible = region.buffer(-(check.reach_m + check.tolerance_m), quad_segs=QUAD_SEGS)
    centroid = region.centroid
    if feasible.is_empty:       # only the centre itself has enough, to the offset's accuracy
        point = best.copy()
    elif feasible.contains(centroid):
        point = np.array([centroid.x, centroid.y])
    else:
        near = nearest_points(feasible, centroid)[0]
        point = np.array([near.x, near.y])
    margin = _margin(region, point, check.reach_m)
    if margin < check.tolerance_m:
        # the offset outline's chords lie a hair inside the exact offset: move towards
        # the most-margin point until the margin is enough (it is there)
        lo, hi = 0.0, 1.0
        for _ in range(REFINE_STEPS):
            mid = 0.5 * (lo + hi)
            if _margin(region, point + mid * (best - point), check.reach_m) >= check.tolerance_m:
                hi = mid
            else:
                lo = mid
        point = point + hi * (best - point)
        margin = _margin(region, point, check.reach_m)
    if float(np.hypot(*point)) <= ORIGIN_SNAP_M:
        at_origin = _margin(region, np.zeros(2), check.reach_m)
        if at_origin >= check.tolerance_m:
            point, margin = np.zeros(2), at_origin
    return SealChoice(point + 0.0, margin, best, best_margin, True)


def another_seal_point(spec: ObjectSpec, refused, check: SealCheck = DEFAULT_SEAL_CHECK
                       ) -> np.ndarray | None:
    """After the cup was refused at the points ``refused`` (each ``(2,)``, object frame):
    the point to try next, ``(2,)``, or ``None`` when there is none. A refusal at a point
    with enough margin means the cup landed farther off than the tolerance: the next try
    goes to the point with the most margin, unless it lies within ``SAME_POINT_M`` of a
    refused one (or has too little margin itself)."""
    choice = choose_seal_point(spec, check)
    if choice.best_margin_m < check.tolerance_m:
        return None
    if any(float(np.hypot(*(choice.best_point - np.asarray(r, dtype=float)))) < SAME_POINT_M
           for r in refused):
        return None
    return choice.best_point.copy()


@lru_cache(maxsize=4096)
def default_seal_point(spec: ObjectSpec) -> tuple[float, float]:
    """The seal point ``(x, y)`` (m, object frame) of ``spec`` for the default cup: its own
    :attr:`~planning.case.ObjectSpec.seal_point` when one was chosen (the application
    chooses it for the configured cup, ``app.cell_check``), else
    :func:`choose_seal_point`'s. Memoised per object (specs are immutable)."""
    if spec.seal_point is not None:
        return (float(spec.seal_point[0]), float(spec.seal_point[1]))
    p = choose_seal_point(spec).point
    return (float(p[0]), float(p[1]))


def action_seal_point(action, case: Case) -> tuple[float, float]:
    """The seal point ``(x, y)`` (m, object frame) of ``action`` on ``case``: the one it
    carries, else its object's (:func:`default_seal_point`)."""
    if action.seal_point is not None:
        return (float(action.seal_point[0]), float(action.seal_point[1]))
    return default_seal_point(case.objects[action.obj])


def cup_path(path: np.ndarray, seal_point) -> np.ndarray:
    """``(k, 3)`` where the cup's axis is along an object's pose path ``(k, 3)`` (m, rad,
    case frame) when it holds the object at ``seal_point`` ``(2,)`` (object frame):
    ``[x, y] + R(yaw) seal_point``, the yaw kept."""
    path = np.asarray(path, dtype=float)
    sx, sy = float(seal_point[0]), float(seal_point[1])
    if sx == 0.0 and sy == 0.0:
        return path
    c, s = np.cos(path[:, 2]), np.sin(path[:, 2])
    out = path.copy()
    out[:, 0] += c * sx - s * sy
    out[:, 1] += s * sx + c * sy
    return out
