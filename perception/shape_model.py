"""An unknown object's shape from its footprint mask: polygon, frame, height, colour, symmetry.

- **Outline**: the mask's outer contour (``cv2.findContours``, ``RETR_EXTERNAL``: through
  the boundary pixels' centres) simplified by ``cv2.approxPolyDP`` with a tolerance of
  ``tolerance`` metres (concave outlines stay concave), then moved out by half a pixel
  (mitred offset) so that it follows the pixels' outer edges rather than their centres.
- **Object frame**: origin at the suction point: the polygon's area centroid when it
  lies well inside the outline (at least ``CENTROID_CLEARANCE`` of the largest clearance
  any inner point has, and at least the configured cup's clearance, by default
  ``MIN_CENTROID_CLEARANCE`` m: room for the cup's lip and a perception error of a few
  millimetres), else the inner point farthest from
  the outline (the pole of inaccessibility, ``shapely.polylabel``: the centroid of an L
  can fall outside it, and on a small object it leaves the cup the most room); x
  axis along the mask's major axis (second moments). The pose of that frame where the
  object was seen is ``[x, y, yaw]``.
- **Regular shape**: the traced outline is replaced by a circle, a rectangle or a
  polygon with fewer vertices where one explains it within the measured outline noise
  (:func:`perception.outline_fit.regularize`).
- **Symmetry**: the largest order k in ``SYMMETRY_ORDERS`` whose rotation by 360/k
  about the centroid maps the traced outline onto itself with an IoU of at least
  ``symmetry_iou``, decided with a margin: in the band around the threshold the regular
  shape and the top's colour pattern decide (:func:`perception.outline_fit.decide_symmetry`;
  ``case-format.md``: the goal test reduces yaw modulo 360/k; a round object gets 36,
  i.e. every yaw passes a 10-degree tolerance).
- **Height**: the ``top_percentile`` of the heights seen in the mask; **colour**: the
  median RGB of the pixels near that top.
"""
from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np
from shapely import affinity
from shapely.geometry import Polygon
from shapely.ops import polylabel

from perception.heightmap import Heightmap
from perception.outline_fit import decide_symmetry, regularize
from perception.pose_fit import principal_yaw
from planning.arm.tool import PERCEPTION_SPARE_M, suction_clearance

#: The centroid is the suction point when its distance to the outline is at least this
#: share of the largest distance any inner point has.
CENTROID_CLEARANCE = 0.7
#: ... and at least this far (m) from it: the cup's reach (its radius and seal margin,
#: :func:`planning.arm.tool.suction_clearance`) plus ``PERCEPTION_SPARE_M`` (4 mm) for
#: where perception puts the outline. This is the default cup's (9 + 4 = 13 mm for the
#: 16 mm cup); the application passes the configured cup's (``suction.cup_diameter_m``,
#: ``suction.seal_margin_m``: ``SuctionModel.clearance(PERCEPTION_SPARE_M)``) as
#: ``min_clearance``.
MIN_CENTROID_CLEARANCE = suction_clearance(spare_m=PERCEPTION_SPARE_M)
#: Rotational symmetry orders tried, largest first (36: round).
SYMMETRY_ORDERS = (36, 12, 8, 6, 5, 4, 3, 2)


@dataclass(frozen=True, eq=False)
class ShapeEstimate:
    """What one footprint says about its object.

    Attributes:
        polygon: ``(m, 2)`` float64 outline in the object frame (m), counter-clockwise,
            origin at the suction point (module docstring).
        pose: ``(3,)`` ``[x, y, yaw]`` of the object frame where it was seen (m, rad).
        height: top height above the table (m).
        color: ``(3,)`` RGB in 0..1 of the top, or ``None`` when no pixel was seen.
        symmetry: rotational symmetry order (1 = none).
        area: polygon area (m^2).
        kind: what the outline is (:class:`perception.outline_fit.RegularOutline`:
            ``circle``, ``rectangle``, ``polygon`` or ``traced``).
        symmetry_reason: what decided ``symmetry`` (``overlap``, ``shape``, ``pattern``,
            ``undecided``; :func:`perception.outline_fit.decide_symmetry`).
    """

    polygon: np.ndarray
    pose: np.ndarray
    height: float
    color: np.ndarray | None
    symmetry: int
    area: float
    kind: str = "traced"
    symmetry_reason: str = "overlap"

    def placed(self, pose: np.ndarray | None = None) -> np.ndarray:
        """``(m, 2)`` outline at ``pose`` (default: where it was seen), in that frame (m)."""
        p = self.pose if pose is None else np.asarray(pose, dtype=float)
        c, s = np.cos(p[2]), np.sin(p[2])
        return self.polygon @ np.array([[c, s], [-s, c]]) + p[:2]


def outline(mask: np.ndarray, heightmap: Heightmap, tolerance: float) -> Polygon | None:
    """The mask's simplified outer outline in the heightmap's frame (module docstring), or
    ``None`` for an empty or degenerate mask."""
    grid = heightmap.grid
    contours, _ = cv2.findContours(mask.astype(np.uint8), cv2.RETR_EXTERNAL,
                                   cv2.CHAIN_APPROX_NONE)
    if not contours:
        return None
    c = max(contours, key=cv2.contourArea)
    approx = cv2.approxPolyDP(c, max(tolerance / grid.pixel_size, 0.5), True).reshape(-1, 2)
    if len(approx) < 3:
        return None
    xy = grid.pixel_to_world(approx[:, ::-1].astype(float))
    poly = Polygon(xy)
    if not poly.is_valid:
        poly = poly.buffer(0)
    poly = poly.buffer(grid.pixel_size / 2.0, join_style="mitre", mitre_limit=2.0)
    if poly.geom_type == "MultiPolygon":
        poly = max(poly.geoms, key=lambda g: g.area)
    if poly.is_empty or poly.area <= 0:
        return None
    poly = poly.simplify(tolerance / 4.0, preserve_topology=True)
    return Polygon(poly.exterior.coords)


def suction_point(poly: Polygon, min_clearance: float = MIN_CENTROID_CLEARANCE) -> np.ndarray:
    """``(2,)`` the object frame's origin for outline ``poly`` (module docstring), in the
    outline's frame (m); the centroid needs ``min_clearance`` (m) from the outline (the
    cup's reach and ``PERCEPTION_SPARE_M``) or the largest any point has."""

    centroid = poly.centroid
    pole = polylabel(poly, tolerance=1e-4)
    best = poly.exterior.distance(pole)
    clearance = poly.exterior.distance(centroid)
    if poly.contains(centroid) and clearance >= CENTROID_CLEARANCE * best \
            and clearance >= min(min_clearance, best):
        return np.array([centroid.x, centroid.y])
    return np.array([pole.x, pole.y])


def symmetry_order(polygon: np.ndarray, min_iou: float) -> int:
    """The largest k of ``SYMMETRY_ORDERS`` with IoU(P, rot(P, 360/k)) >= ``min_iou``
    (rotation about the area centroid), else 1."""
    poly = Polygon(np.asarray(polygon, dtype=float))
    c = poly.centroid
    for k in SYMMETRY_ORDERS:
        rot = affinity.rotate(poly, 360.0 / k, origin=c)
        union = poly.union(rot).area
        if union > 0 and poly.intersection(rot).area / union >= min_iou:
            return k
    return 1


def estimate_shape(mask: np.ndarray, heightmap: Heightmap, tolerance: float = 0.002,
                   symmetry_iou: float = 0.95, top_percentile: float = 95.0,
                   regular_shapes: bool = True,
                   min_clearance: float = MIN_CENTROID_CLEARANCE) -> ShapeEstimate | None:
    """The :class:`ShapeEstimate` of one footprint ``mask`` ``(rows, cols)`` bool on
    ``heightmap``'s grid; ``None`` when it yields no polygon.

    Args:
        tolerance: approxPolyDP tolerance (m): the largest distance of the simplified
            outline from the contour.
        symmetry_iou: self-overlap that counts as symmetric (see :func:`symmetry_order`).
        top_percentile: the height is this percentile of the mask's heights.
        regular_shapes: regularize the outline and decide the symmetry with a margin
            (module docstring); ``False``: the traced outline and the plain threshold.
        min_clearance: the suction point's least distance (m) from the outline
            (:func:`suction_point`; default: the default cup's, ``MIN_CENTROID_CLEARANCE``).
    """
    traced = outline(mask, heightmap, tolerance)
    if traced is None:
        return None
    regular = regularize(traced) if regular_shapes else None
    if regular is None:
        symmetry, reason, poly, kind = symmetry_order(
            np.asarray(traced.exterior.coords)[:-1], symmetry_iou), "overlap", traced, "traced"
    else:
        symmetry, reason = decide_symmetry(traced, regular, symmetry_iou, SYMMETRY_ORDERS,
                                           mask, heightmap.color)
        # a regular shape whose symmetry the traced outline denies is not used
        usable = regular.symmetry is None or (symmetry > 1 and regular.symmetry % symmetry == 0)
        poly, kind = (regular.polygon, regular.kind) if usable else (traced, "traced")
    verts = np.asarray(poly.exterior.coords, dtype=float)[:-1]
    if not poly.exterior.is_ccw:
        verts = verts[::-1]
    centre = suction_point(Polygon(verts), min_clearance)
    yaw = principal_yaw(mask)
    c, s = np.cos(yaw), np.sin(yaw)
    local = (verts - centre) @ np.array([[c, -s], [s, c]])      # R(yaw)^T (v - centre)
    heights = heightmap.height[mask]
    heights = heights[np.isfinite(heights)]
    top = float(np.percentile(heights, top_percentile)) if heights.size else 0.0
    top_px = mask & (np.nan_to_num(heightmap.height, nan=0.0) > 0.8 * top)
    color = np.median(heightmap.color[top_px], axis=0) / 255.0 if top_px.any() else None
    return ShapeEstimate(polygon=local, pose=np.array([centre[0], centre[1], yaw]),
                         height=top, color=color, symmetry=symmetry, area=float(poly.area),
                         kind=kind, symmetry_reason=reason)
