"""Random object footprints for the case generator: five shape families.

Every sampler takes a ``numpy.random.Generator`` and a target *diameter* ``D``
(metres: the largest distance between two vertices, the object's "largest
dimension") and returns an ``(m, 2)`` float array of vertices, counter-clockwise,
in the object frame (metres), already scaled so that its diameter is ``D``. The
frame's origin is *not* yet the suction point: :func:`centre_on_suction_point`
moves it there.

Families (``FAMILIES``):

- ``rect``: rectangle, side ratio uniform in [0.3, 1].
- ``ellipse``: ellipse polygonised with 16-24 vertices, axis ratio in [0.4, 1].
- ``convex``: convex hull of 6-12 points drawn in an ellipse of axis ratio [0.4, 1]
  (hulls with fewer than 4 vertices are redrawn).
- ``L`` / ``T``: L- and T-shapes; arm thickness 30-55 % of the bounding box side.
- ``star``: star-shaped polygon around its centre, 7-12 vertices at jittered
  angles, radii uniform in [0.5, 1] of the largest; only non-convex draws are kept.
"""
from __future__ import annotations

import math

import numpy as np
import shapely
from shapely.geometry import Polygon
from shapely.ops import polylabel

from planning.arm.tool import GENERATOR_SPARE_M, suction_clearance
from planning.case import PUSH, ObjectSpec
from planning.geometry import is_simple_polygon, signed_area
from planning.seal import choose_seal_point

FAMILIES = ("rect", "ellipse", "convex", "L", "T", "star")
#: Families whose footprint is convex.
CONVEX_FAMILIES = ("rect", "ellipse", "convex")
#: Rotational symmetry order (for the goal test) of each family.
SYMMETRY = {"rect": 2, "ellipse": 2, "convex": 1, "L": 1, "T": 1, "star": 1}
#: Vertex coordinates are rounded to this many decimals (10 micrometres).
VERTEX_DECIMALS = 5
#: Draws allowed before a sampler gives up (only ``convex`` and ``star`` redraw).
MAX_REDRAWS = 100


def diameter(vertices: np.ndarray) -> float:
    """Largest distance (m) between two vertices of ``(m, 2)`` vertices."""
    d = vertices[:, None, :] - vertices[None, :, :]
    return float(np.sqrt(np.max(np.sum(d * d, axis=-1))))


def min_width(vertices: np.ndarray) -> float:
    """Short side (m) of the minimum-area bounding rectangle of the vertices."""
    rect = shapely.minimum_rotated_rectangle(Polygon(vertices))
    xy = np.asarray(rect.exterior.coords)[:4]
    sides = np.linalg.norm(np.diff(np.vstack([xy, xy[:1]]), axis=0), axis=1)
    return float(np.min(sides))


def _ccw_scaled(vertices: np.ndarray, target_diameter: float) -> np.ndarray:
    v = np.asarray(vertices, dtype=float)
    v = v - v.mean(axis=0)
    v = v * (target_diameter / diameter(v))
    if signed_area(v) < 0.0:
        v = v[::-1].copy()
    return v


def rectangle(rng: np.random.Generator, target_diameter: float) -> np.ndarray:
    """A rectangle of diagonal ``target_diameter`` (m), side ratio in [0.3, 1]."""
    ratio = rng.uniform(0.3, 1.0)
    a = 1.0
    b = ratio
    v = np.array([[-a, -b], [a, -b], [a, b], [-a, b]]) / 2.0
    return _ccw_scaled(v, target_diameter)


def ellipse(rng: np.random.Generator, target_diameter: float) -> np.ndarray:
    """An ellipse of major axis ``target_diameter`` (m) as a 16-24-gon."""
    ratio = rng.uniform(0.4, 1.0)
    m = int(rng.integers(16, 25))
    t = np.linspace(0.0, 2.0 * np.pi, m, endpoint=False)
    v = np.column_stack([np.cos(t), ratio * np.sin(t)])
    return _ccw_scaled(v, target_diameter)


def convex_polygon(rng: np.random.Generator, target_diameter: float) -> np.ndarray:
    """Convex hull of 6-12 random points in an ellipse, at least 4 vertices."""
    for _ in range(MAX_REDRAWS):
        k = int(rng.integers(6, 13))
        ratio = rng.uniform(0.4, 1.0)
        r = np.sqrt(rng.uniform(0.0, 1.0, k))
        t = rng.uniform(0.0, 2.0 * np.pi, k)
        pts = np.column_stack([r * np.cos(t), ratio * r * np.sin(t)])
        hull = shapely.convex_hull(shapely.multipoints(pts))
        if hull.geom_type != "Polygon":
            continue
        v = np.asarray(hull.exterior.coords)[:-1]
        if len(v) >= 4:
            return _ccw_scaled(v, target_diameter)
    raise RuntimeError("convex_polygon: no hull with 4 vertices")  # pragma: no cover


def l_shape(rng: np.random.Generator, target_diameter: float) -> np.ndarray:
    """An L: bounding box 1 x [0.6, 1], arms 30-55 % thick, scaled to the diameter."""
    w, h = 1.0, rng.uniform(0.6, 1.0)
    t1 = rng.uniform(0.3, 0.55) * h      # thickness of the horizontal arm
    t2 = rng.uniform(0.3, 0.55) * w      # thickness of the vertical arm
    v = np.array([[0, 0], [w, 0], [w, t1], [t2, t1], [t2, h], [0, h]], dtype=float)
    return _ccw_scaled(v, target_diameter)


def t_shape(rng: np.random.Generator, target_diameter: float) -> np.ndarray:
    """A T: bar 1 wide, total height [0.6, 1], bar and stem 30-55 % thick."""
    w, h = 1.0, rng.uniform(0.6, 1.0)
    t1 = rng.uniform(0.3, 0.55) * h      # bar thickness
    t2 = rng.uniform(0.3, 0.55) * w      # stem width
    v = np.array([[-w / 2, h], [-w / 2, h - t1], [-t2 / 2, h - t1], [-t2 / 2, 0],
                  [t2 / 2, 0], [t2 / 2, h - t1], [w / 2, h - t1], [w / 2, h]], dtype=float)
    return _ccw_scaled(v, target_diameter)


def star_polygon(rng: np.random.Generator, target_diameter: float) -> np.ndarray:
    """A non-convex star-shaped polygon: 7-12 vertices, radii in [0.5, 1]."""
    for _ in range(MAX_REDRAWS):
        m = int(rng.integers(7, 13))
        step = 2.0 * np.pi / m
        t = np.arange(m) * step + rng.uniform(-0.3, 0.3, m) * step
        r = rng.uniform(0.5, 1.0, m)
        v = np.column_stack([r * np.cos(t), r * np.sin(t)])
        poly = Polygon(v)
        if is_simple_polygon(v) and poly.convex_hull.area > 1.05 * poly.area:
            return _ccw_scaled(v, target_diameter)
    raise RuntimeError("star_polygon: no non-convex draw")  # pragma: no cover


#: Distance (m) the suction point keeps from the outline: the default cup's radius, its
#: seal margin (:func:`planning.arm.tool.suction_clearance`) and ``GENERATOR_SPARE_M``
#: (2 mm) to spare: 11 mm for the 16 mm cup.
SUCTION_CLEARANCE = suction_clearance(spare_m=GENERATOR_SPARE_M)

SAMPLERS = {"rect": rectangle, "ellipse": ellipse, "convex": convex_polygon,
            "L": l_shape, "T": t_shape, "star": star_polygon}


def centre_on_suction_point(vertices: np.ndarray, min_inset: float = 0.012) -> np.ndarray:
    """Shift vertices so the object-frame origin is the suction point.

    The suction point is the area centroid when it lies at least ``min_inset``
    metres inside the polygon, otherwise the pole of inaccessibility (the
    interior point farthest from the boundary). Vertices are rounded to
    ``VERTEX_DECIMALS`` decimals. Returns a new ``(m, 2)`` array.
    """
    poly = Polygon(vertices)
    c = poly.centroid
    if not (poly.contains(c) and poly.exterior.distance(c) >= min_inset):
        c = polylabel(poly, tolerance=1e-4)
    out = np.round(np.asarray(vertices, dtype=float) - (c.x, c.y), VERTEX_DECIMALS)
    return out + 0.0  # no negative zeros


def sample_footprint(rng: np.random.Generator, family: str, target_diameter: float,
                     min_side: float = 0.03) -> np.ndarray:
    """A footprint of ``family`` with diameter ``target_diameter`` (m), centred on its suction point.

    Draws are repeated until the minimum-area bounding rectangle is at least
    ``min_side`` metres wide, the suction point lies at least ``SUCTION_CLEARANCE`` m
    inside the outline, some seal point leaves the default cup the seal tolerance of
    margin (:func:`planning.seal.choose_seal_point`: what ``plan`` and ``run`` require of
    every object, else they refuse it) and the polygon is simple.
    """
    sampler = SAMPLERS[family]
    for _ in range(MAX_REDRAWS):
        v = centre_on_suction_point(sampler(rng, target_diameter))
        if min_width(v) >= min_side and is_simple_polygon(v) \
                and Polygon(v).exterior.distance(shapely.Point(0.0, 0.0)) >= SUCTION_CLEARANCE \
                and choose_seal_point(ObjectSpec(family, (PUSH,), v)).ok:
            return v
    raise RuntimeError(f"sample_footprint: no {family} wider than {min_side} m")


def area(vertices: np.ndarray) -> float:
    """Footprint area (m^2) of ``(m, 2)`` vertices."""
    return abs(signed_area(np.asarray(vertices, dtype=float)))


def is_convex(vertices: np.ndarray, tol: float = 1e-9) -> bool:
    """Whether the polygon equals its convex hull (area within ``tol`` m^2)."""
    poly = Polygon(vertices)
    return math.isclose(poly.convex_hull.area, poly.area, abs_tol=tol)
