"""Mask -> outer contour -> simplified polygon in base-frame coordinates."""
from __future__ import annotations

import cv2
import numpy as np

from perception.heightmap import Grid


def mask_polygon(mask: np.ndarray, grid: Grid, epsilon_px: float = 1.0) -> np.ndarray:
    """The outer boundary of ``mask`` as a polygon in the base frame.

    The largest external contour (``cv2.findContours``, ``RETR_EXTERNAL``) through the
    boundary pixels' centres, simplified with ``cv2.approxPolyDP`` at ``epsilon_px``
    pixels, converted with :meth:`Grid.pixel_to_world`.

    Args:
        mask: ``(rows, cols)`` bool on ``grid``.
        grid: the heightmap grid.
        epsilon_px: approxPolyDP tolerance (pixels).

    Returns:
        ``(m, 2)`` float64 ``[x, y]`` vertices (m), counter-clockwise in the base frame;
        ``(0, 2)`` for an empty mask.
    """
    contours, _ = cv2.findContours(mask.astype(np.uint8), cv2.RETR_EXTERNAL,
                                   cv2.CHAIN_APPROX_NONE)
    if not contours:
        return np.zeros((0, 2))
    c = max(contours, key=cv2.contourArea)
    approx = cv2.approxPolyDP(c, epsilon_px, True).reshape(-1, 2).astype(float)  # (col, row)
    xy = grid.pixel_to_world(approx[:, ::-1])
    if len(xy) >= 3 and _signed_area(xy) < 0:
        xy = xy[::-1]
    return xy


def _signed_area(v: np.ndarray) -> float:
    x, y = v[:, 0], v[:, 1]
    return 0.5 * float(np.dot(x, np.roll(y, -1)) - np.dot(np.roll(x, -1), y))


def polygon_centroid(v: np.ndarray) -> np.ndarray:
    """Area centroid ``(2,)`` of a simple polygon ``(m, 2)`` (any orientation)."""
    x, y = v[:, 0], v[:, 1]
    xn, yn = np.roll(x, -1), np.roll(y, -1)
    cross = x * yn - xn * y
    a = cross.sum() / 2.0
    if abs(a) < 1e-15:
        return v.mean(axis=0)
    return np.array([((x + xn) * cross).sum(), ((y + yn) * cross).sum()]) / (6.0 * a)


def polygon_area(v: np.ndarray) -> float:
    """Unsigned area (m^2) of a simple polygon ``(m, 2)``."""
    return abs(_signed_area(np.asarray(v, dtype=float)))


def polygon_extents(v: np.ndarray) -> np.ndarray:
    """Side lengths ``(2,)`` (m, ascending) of the minimum-area bounding rectangle.

    Only the rectangle's size is used from ``cv2.minAreaRect``, never its angle.
    """
    (_, _), (w, h), _ = cv2.minAreaRect(np.asarray(v, dtype=np.float32).reshape(-1, 1, 2))
    return np.sort(np.array([w, h], dtype=float))
