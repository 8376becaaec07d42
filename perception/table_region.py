"""Where the table is: the region of the table plane the camera sees, from the plane fit.

Table pixels are the valid pixels within ``band`` of the fitted plane. The table is their
largest 4-connected region in the image, plus any other region at least
``MIN_PART_FRACTION`` of its size (a table seen on both sides of a tall box); the region
on the table is the convex hull of those pixels' points (objects standing on the table,
and the occlusion shadows behind them, lie inside it). Anything whose footprint lies
outside the hull (the floor, a wall, people beyond the table's edge) is not on the table.
"""
from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np
import shapely
from shapely.geometry import Polygon

from perception.errors import NoTablePlaneError

#: Other table regions kept beside the largest one, as a fraction of its pixel count.
MIN_PART_FRACTION = 0.1


@dataclass(frozen=True, eq=False)
class TableRegion:
    """The visible table top.

    Attributes:
        hull: ``(m, 2)`` float64 convex polygon (counter-clockwise) in the output frame's
            xy plane (m).
        pixels: ``(H, W)`` bool image mask of the table pixels used.
    """

    hull: np.ndarray
    pixels: np.ndarray

    @property
    def polygon(self) -> Polygon:
        return Polygon(self.hull)

    @property
    def bounds(self) -> tuple[float, float, float, float]:
        """``(x_min, x_max, y_min, y_max)`` of the hull (m)."""
        return (float(self.hull[:, 0].min()), float(self.hull[:, 0].max()),
                float(self.hull[:, 1].min()), float(self.hull[:, 1].max()))

    def inside_fraction(self, xy: np.ndarray) -> float:
        """Share of the points ``(k, 2)`` (m) that lie inside the hull (0 for none)."""
        xy = np.asarray(xy, dtype=float).reshape(-1, 2)
        if xy.size == 0:
            return 0.0
        return float(np.mean(shapely.contains_xy(self.polygon, xy[:, 0], xy[:, 1])))


def find_table_region(points: np.ndarray, height: np.ndarray, band: float,
                      min_pixels: int = 500, source: str | None = None) -> TableRegion:
    """The visible table of one frame.

    Args:
        points: ``(H, W, 3)`` float32 points in the output frame (m), NaN where invalid.
        height: ``(H, W)`` float32 heights above the table plane (m), NaN where invalid.
        band: pixels within this distance (m) of the plane are table.
        min_pixels: fewer table pixels than this is no table.
        source: the frame's name, for errors.

    Raises:
        NoTablePlaneError: (field ``table``) fewer than ``min_pixels`` table pixels.
    """
    on_plane = np.isfinite(height) & (np.abs(np.nan_to_num(height, nan=1.0)) < band)
    on_plane = cv2.morphologyEx(on_plane.astype(np.uint8), cv2.MORPH_OPEN,
                                np.ones((3, 3), np.uint8))
    n, labels, stats, _ = cv2.connectedComponentsWithStats(on_plane, connectivity=4)
    if n <= 1 or stats[1:, cv2.CC_STAT_AREA].max() < min_pixels:
        raise NoTablePlaneError(f"fewer than {min_pixels} pixels on the table plane",
                                source=source, field="table")
    areas = stats[1:, cv2.CC_STAT_AREA]
    keep = np.flatnonzero(areas >= max(MIN_PART_FRACTION * areas.max(), min_pixels)) + 1
    pixels = np.isin(labels, keep)
    xy = points[pixels][:, :2].astype(np.float32)
    hull = cv2.convexHull(xy.reshape(-1, 1, 2)).reshape(-1, 2).astype(float)
    if Polygon(hull).exterior.is_ccw is False:
        hull = hull[::-1].copy()
    return TableRegion(hull=hull, pixels=pixels)
