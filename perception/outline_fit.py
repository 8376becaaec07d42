"""Regular shapes for built outlines, and the symmetry they imply.

An outline traced from a footprint mask (:func:`perception.shape_model.outline`) carries
the mask's noise: corners cut by a pixel or two, straight sides bent, a rectangle
traced as 8 to 15 vertices whose half turn overlaps it by 0.94-0.98 instead of 1. Such
an outline is replaced by the simplest shape that explains it within the measured
outline noise (``OUTLINE_NOISE_RMS_M``, ``OUTLINE_NOISE_MAX_M``):

1. a **circle** (centre the outline's centroid, radius the median distance of its
   boundary from there), as a regular ``CIRCLE_VERTICES``-gon;
2. a **rectangle** (orientation of the minimum-area rectangle, each side at the median
   position of the boundary points nearest to it);
3. a **polygon with fewer vertices**: each edge shorter than ``CHAMFER_MAX_M`` (a corner
   the pixels cut off) replaced by the intersection of its neighbours' lines;

else the outline stays as it was. A candidate fits when the distances between its
boundary and the outline's (both ways, sampled every ``SAMPLE_STEP_M``; the nearest
``FIT_SHARE`` of them, so that a spike of edge noise does not count) have an RMS of at
most ``OUTLINE_NOISE_RMS_M`` and a maximum of at most ``OUTLINE_NOISE_MAX_M``.

**Symmetry with a margin** (:func:`decide_symmetry`): the traced outline's self-overlap
under a rotation by 360/k (IoU; its spikes beyond the noise band of the regular shape
taken off, :func:`despiked`) decides when it is clearly above or below the threshold
(``symmetry_iou`` +- ``SYMMETRY_MARGIN``); in the band between, the regular shape
decides (a circle: 36; a rectangle: 2, a square: 4), then a colour pattern on the
object's top where it has one (:func:`pattern_agrees`); when neither can, no symmetry is
declared (a declared symmetry that the object lacks lets the goal test accept it turned;
an undeclared one only needs the yaw kept consistent between observations, which
:func:`perception.pose_fit.choose_branch` does).

The noise figures are measured (``benchmarks/outline_noise.py``, docs/benchmarks.md,
"Outline noise"): the distance of outlines built from simulator frames (D455 noise
model, 2 mm pixels) to the true footprints.
"""
from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np
import shapely
from shapely import affinity
from shapely.geometry import LineString, Polygon

#: Largest RMS distance (m) between a regular candidate's boundary and the traced
#: outline's for the candidate to replace it. Measured (``benchmarks/outline_noise.py``,
#: simulator frames with the D455 noise model, 2 mm pixels, the nearest ``FIT_SHARE`` of
#: the boundary points): the traced outlines of true rectangles lie at RMS 1.14 mm (p90,
#: 10 generated cases of rectangles and L-shapes), 1.42 mm (p90, the paper's 15
#: real-robot cases) and 1.35 mm (p90, 6 generated cases of boxes, cylinders and bowls)
#: from their fitted rectangles; an L lies 6 mm or more from its best rectangle.
OUTLINE_NOISE_RMS_M = 0.0015
#: Largest distance (m) between the two boundaries (over the same share): the same
#: measurement's p90 3.2 mm (rectangles and L-shapes), 3.9 mm (paper) and 5.0 mm
#: (boxes, cylinders and bowls).
OUTLINE_NOISE_MAX_M = 0.0045
#: The share of boundary points a fit is judged on (the nearest ones): spikes of the
#: depth camera's edge noise (flying pixels, dropouts) on the rest do not count.
FIT_SHARE = 0.95
#: Boundaries are compared at points this far apart along them (m).
SAMPLE_STEP_M = 0.001
#: A circle is written as a regular polygon of this many vertices (symmetry 36 in
#: :data:`perception.shape_model.SYMMETRY_ORDERS`: every yaw looks the same).
CIRCLE_VERTICES = 72
#: Edges shorter than this (m) are corners the pixels cut: their two vertices may merge
#: into the intersection of the neighbouring edges' lines.
CHAMFER_MAX_M = 0.008
#: Half width of the ambiguous band of self-overlap around the symmetry threshold: a
#: rotation overlapping the outline by at least ``symmetry_iou + SYMMETRY_MARGIN`` is a
#: symmetry, one under ``symmetry_iou - SYMMETRY_MARGIN`` is not, the regular shape and
#: the colour pattern decide in between. 0.02: the traced outlines of the true rectangles
#: of the simulator measured 0.94-0.99 turned half round.
SYMMETRY_MARGIN = 0.02
#: A top whose colour varies less than this (RGB standard deviation, 0..255) has no
#: pattern: the colour cannot tell its yaws apart (the simulator's objects: one colour).
PATTERN_MIN_CONTRAST = 12.0
#: A pattern agrees with a rotation when the mean colour change under it is at most this
#: share of the pattern's own variation (mean absolute deviation), and disagrees above
#: ``PATTERN_DISAGREE``.
PATTERN_AGREE = 0.45
#: Turns (degrees) at which a traced outline fitted by a circle must overlap itself by at
#: least the band's lower edge for the circle to make it round (:func:`decide_symmetry`):
#: true cylinders fit a circle at RMS 0.97 mm (median, ``benchmarks/outline_noise.py
#: --models mixed``), and so does a 9 cm irregular octagon of the paper's real cases.
ROUND_CHECK_DEG = (15.0, 22.5, 30.0, 45.0, 60.0, 90.0)
PATTERN_DISAGREE = 0.75


@dataclass(frozen=True)
class RegularOutline:
    """What :func:`regularize` made of an outline.

    Attributes:
        kind: ``"circle"``, ``"rectangle"``, ``"polygon"`` (fewer vertices) or
            ``"traced"`` (the outline as it was).
        polygon: the outline to use, in the input's frame (m).
        symmetry: the order the shape has by construction (circle 36, square 4,
            rectangle 2), or ``None`` for a polygon.
        rms, max: boundary distances (m) between ``polygon`` and the traced outline
            (over the nearest ``FIT_SHARE`` of them).
    """

    kind: str
    polygon: Polygon
    symmetry: int | None
    rms: float
    max: float


def _samples(poly: Polygon, step: float = SAMPLE_STEP_M) -> np.ndarray:
    """``(N, 2)`` points along ``poly``'s exterior, ``step`` (m) apart."""
    ring = LineString(poly.exterior.coords)
    n = max(int(np.ceil(ring.length / step)), 8)
    pts = shapely.line_interpolate_point(ring, np.linspace(0.0, 1.0, n, endpoint=False),
                                         normalized=True)
    return shapely.get_coordinates(pts)


def boundary_distances(a: Polygon, b: Polygon, share: float = 1.0) -> tuple[float, float]:
    """RMS and maximum (m) of the distances between the boundaries of ``a`` and ``b``,
    both ways (points of each boundary to the other boundary), over the ``share`` of
    those distances that are smallest (``FIT_SHARE``: a depth spike at one edge does not
    make a rectangle's outline a polygon)."""
    pa, pb = _samples(a), _samples(b)
    da = shapely.distance(shapely.points(pa), b.exterior)
    db = shapely.distance(shapely.points(pb), a.exterior)
    d = np.sort(np.concatenate([da, db]))
    d = d[:max(int(np.ceil(share * d.size)), 1)]
    return float(np.sqrt(np.mean(d * d))), float(d.max())


def fit_circle(poly: Polygon, vertices: int = CIRCLE_VERTICES) -> Polygon:
    """The circle about ``poly``'s centroid at the median distance of its boundary, as a
    regular ``vertices``-gon (counter-clockwise)."""
    c = np.array(poly.centroid.coords[0])
    r = float(np.median(np.linalg.norm(_samples(poly) - c, axis=1)))
    t = np.linspace(0.0, 2.0 * np.pi, vertices, endpoint=False)
    return Polygon(c + r * np.stack([np.cos(t), np.sin(t)], axis=1))


def fit_rectangle(poly: Polygon) -> Polygon:
    """The rectangle explaining ``poly``: the minimum-area rectangle's orientation, each
    side moved to the median position of the boundary points nearest to it (robust to a
    bump or a cut corner). Only the rectangle's corners are read from shapely, never an
    angle convention."""
    box = np.asarray(shapely.minimum_rotated_rectangle(poly).exterior.coords)[:4]
    u = box[1] - box[0]
    u = u / max(np.linalg.norm(u), 1e-12)
    v = np.array([-u[1], u[0]])
    c = np.array(poly.centroid.coords[0])
    pts = _samples(poly) - c
    a, b = pts @ u, pts @ v
    box_a, box_b = (box - c) @ u, (box - c) @ v
    sides = ((a, box_a.max()), (a, box_a.min()), (b, box_b.max()), (b, box_b.min()))
    # each point votes for the side it lies nearest to
    dist = np.stack([np.abs(vals - at) for vals, at in sides])
    side = np.argmin(dist, axis=0)
    lim = []
    for k, (vals, default) in enumerate(sides):
        sel = vals[side == k]
        lim.append(float(np.median(sel)) if sel.size else default)
    a1, a0, b1, b0 = lim
    corners = np.array([[a0, b0], [a1, b0], [a1, b1], [a0, b1]])
    xy = c + corners[:, :1] * u + corners[:, 1:] * v
    out = Polygon(xy)
    return out if out.exterior.is_ccw else Polygon(xy[::-1])


def _line_intersection(p0, p1, q0, q1) -> np.ndarray | None:
    d1, d2 = p1 - p0, q1 - q0
    den = d1[0] * d2[1] - d1[1] * d2[0]
    if abs(den) < 1e-12:
        return None
    t = ((q0[0] - p0[0]) * d2[1] - (q0[1] - p0[1]) * d2[0]) / den
    return p0 + t * d1


def merge_chamfers(poly: Polygon, reference: Polygon, rms: float = OUTLINE_NOISE_RMS_M,
                   max_d: float = OUTLINE_NOISE_MAX_M) -> Polygon:
    """``poly`` with its cut corners restored: repeatedly, the shortest edge under
    ``CHAMFER_MAX_M`` whose neighbours' lines meet near it is replaced by that meeting
    point, while the result stays a valid polygon within ``rms`` / ``max_d`` (m) of
    ``reference``'s boundary."""
    v = np.asarray(poly.exterior.coords, dtype=float)[:-1]
    tried: set[tuple[float, float]] = set()
    while len(v) > 3:
        n = len(v)
        lengths = np.linalg.norm(np.roll(v, -1, axis=0) - v, axis=1)
        order = [i for i in np.argsort(lengths) if lengths[i] < CHAMFER_MAX_M
                 and (round(v[i][0], 6), round(v[i][1], 6)) not in tried]
        if not order:
            break
        i = int(order[0])
        tried.add((round(v[i][0], 6), round(v[i][1], 6)))
        a, b = v[i], v[(i + 1) % n]
        p = _line_intersection(v[i - 1], a, v[(i + 2) % n], b)
        if p is None or np.linalg.norm(p - (a + b) / 2) > CHAMFER_MAX_M:
            continue
        cand = np.delete(v, [(i + 1) % n], axis=0)
        cand[i if (i + 1) % n != 0 else i - 1] = p
        cp = Polygon(cand)
        if not cp.is_valid:
            continue
        r, m = boundary_distances(cp, reference, FIT_SHARE)
        if r <= rms and m <= max_d:
            v = cand
            tried.clear()
    return Polygon(v)


def regularize(poly: Polygon, rms: float = OUTLINE_NOISE_RMS_M,
               max_d: float = OUTLINE_NOISE_MAX_M) -> RegularOutline:
    """The simplest shape that explains the traced outline ``poly`` (m, any frame) within
    ``rms`` / ``max_d`` (m): circle, rectangle, fewer-vertex polygon, else ``poly``
    itself (module docstring)."""
    for kind, fit in (("circle", fit_circle), ("rectangle", fit_rectangle)):
        cand = fit(poly)
        if not cand.is_valid or cand.area <= 0:
            continue
        r, m = boundary_distances(cand, poly, FIT_SHARE)
        if r <= rms and m <= max_d:
            sym = 36 if kind == "circle" else _rectangle_order(cand)
            return RegularOutline(kind, cand, sym, r, m)
    fewer = merge_chamfers(poly, poly, rms, max_d)
    if len(fewer.exterior.coords) < len(poly.exterior.coords):
        r, m = boundary_distances(fewer, poly, FIT_SHARE)
        return RegularOutline("polygon", fewer, None, r, m)
    return RegularOutline("traced", poly, None, 0.0, 0.0)


def _rectangle_order(rect: Polygon, tol: float = OUTLINE_NOISE_RMS_M) -> int:
    """4 for a square (sides equal within ``tol``, m), else 2."""
    xy = np.asarray(rect.exterior.coords)[:4]
    s = np.linalg.norm(np.roll(xy, -1, axis=0) - xy, axis=1)
    return 4 if abs(s[0] - s[1]) <= tol else 2


def despiked(traced: Polygon, regular: Polygon, band: float = OUTLINE_NOISE_MAX_M) -> Polygon:
    """``traced`` with what lies farther than ``band`` (m) outside or inside the boundary
    of the ``regular`` shape that explains it taken off or filled in: the spikes and
    dents of edge noise on the few boundary points a fit does not judge (``FIT_SHARE``),
    which would otherwise decide the outline's self-overlap. Deviations within the band,
    where a real asymmetry of a near-symmetric object lies, are kept."""
    out = traced.intersection(regular.buffer(band, join_style="mitre"))
    inner = regular.buffer(-band, join_style="mitre")
    if not inner.is_empty:
        out = out.union(inner)
    if out.geom_type != "Polygon":
        parts = [g for g in getattr(out, "geoms", []) if g.geom_type == "Polygon"]
        if not parts:
            return traced
        out = max(parts, key=lambda g: g.area)
    return Polygon(out.exterior.coords) if out.area > 0 else traced


def self_overlap(poly: Polygon, angle_deg: float) -> float:
    """IoU of ``poly`` with itself rotated by ``angle_deg`` about its area centroid."""
    rot = affinity.rotate(poly, angle_deg, origin=poly.centroid)
    union = poly.union(rot).area
    return float(poly.intersection(rot).area / union) if union > 0 else 0.0


def pattern_agrees(mask: np.ndarray, color: np.ndarray, order: int) -> bool | None:
    """Whether the colour pattern of an object's top agrees with a rotation by
    ``360 / order`` degrees about the mask's centroid: ``True`` (it looks the same),
    ``False`` (it does not), ``None`` (no pattern, or too little seen to say).

    Args:
        mask: ``(rows, cols)`` bool footprint on the heightmap grid.
        color: ``(rows, cols, 3)`` uint8 RGB render of the same grid (0 where unseen).
        order: the rotation's order k >= 2.
    """
    m = mask.astype(np.uint8)
    seen = cv2.erode(m, np.ones((5, 5), np.uint8)) > 0
    seen &= np.asarray(color).reshape(mask.shape + (3,)).any(axis=2)
    if seen.sum() < 50:
        return None
    col = cv2.GaussianBlur(np.asarray(color, dtype=np.float32), (5, 5), 0)
    vals = col[seen]
    spread = float(np.mean(np.abs(vals - vals.mean(axis=0))))
    if float(np.sqrt(np.mean(vals.var(axis=0)))) < PATTERN_MIN_CONTRAST:
        return None
    rows, cols = np.nonzero(mask)
    centre = (float(cols.mean()), float(rows.mean()))                # (x, y) = (col, row)
    R = cv2.getRotationMatrix2D(centre, 360.0 / order, 1.0)
    h, w = mask.shape
    rot_col = cv2.warpAffine(col, R, (w, h), flags=cv2.INTER_LINEAR)
    rot_seen = cv2.warpAffine(seen.astype(np.uint8), R, (w, h), flags=cv2.INTER_NEAREST) > 0
    both = seen & rot_seen
    if both.sum() < 0.5 * seen.sum():
        return None
    change = float(np.mean(np.abs(col[both] - rot_col[both])))
    ratio = change / max(spread, 1e-6)
    if ratio <= PATTERN_AGREE:
        return True
    if ratio >= PATTERN_DISAGREE:
        return False
    return None


def decide_symmetry(traced: Polygon, regular: RegularOutline, threshold: float,
                    orders: tuple[int, ...], mask: np.ndarray | None = None,
                    color: np.ndarray | None = None) -> tuple[int, str]:
    """The symmetry order of an object and why (module docstring, "Symmetry with a
    margin"): ``(k, reason)`` with ``reason`` one of ``"overlap"`` (the traced outline is
    clearly symmetric or not), ``"shape"`` (the regular shape decided in the band; a
    circle only when the outline overlaps itself at every turn of ``ROUND_CHECK_DEG`` by
    at least the band's lower edge),
    ``"pattern"`` (the top's colour did) or ``"undecided"`` (none could: no symmetry).

    Args:
        traced: the outline as traced (m, any frame); its overlaps are measured
            :func:`despiked` against ``regular``'s shape.
        regular: :func:`regularize`'s result for it.
        threshold: the self-overlap (IoU) that makes a rotation a symmetry.
        orders: the orders tried, largest first.
        mask, color: the footprint and the colour render (:func:`pattern_agrees`), or
            ``None`` for no colour evidence.
    """
    lo, hi = threshold - SYMMETRY_MARGIN, threshold + SYMMETRY_MARGIN
    undecided = False
    seen = despiked(traced, regular.polygon) if regular.kind != "traced" else traced
    claim = regular.symmetry
    if regular.kind == "circle" and min(self_overlap(seen, a) for a in ROUND_CHECK_DEG) < lo:
        # round only where every turn overlaps: an irregular octagon fits a circle within
        # the noise too, but its yaw matters
        claim = None
    for k in orders:
        iou = self_overlap(seen, 360.0 / k)
        if iou >= hi:
            return k, "overlap"
        if iou < lo:
            continue
        # the ambiguous band: the regular shape, then the colour pattern
        if claim is not None:
            if claim % k == 0:
                return k, "shape"
            continue
        if regular.kind in ("polygon",) and self_overlap(regular.polygon, 360.0 / k) >= hi:
            return k, "shape"
        if mask is not None and color is not None:
            agrees = pattern_agrees(mask, color, k)
            if agrees is True:
                return k, "pattern"
            if agrees is False:
                continue
        undecided = True
    return 1, "undecided" if undecided else "overlap"
