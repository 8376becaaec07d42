"""Split a region that holds several touching, look-alike objects with the case's shapes.

The height segmenter cannot cut between touching objects of the same colour and height,
and a distance-transform watershed only cuts at necks (a narrow bar against a wide box has
none). Knowing the case's footprints, a region is explained greedily instead: place the
largest footprint that fits inside the region (all translations at once with
``cv2.matchTemplate``, yaws on a grid), take it out, repeat; then hand every region pixel
to the nearest placed footprint.
"""
from __future__ import annotations

import cv2
import numpy as np

from perception.polygons import polygon_area, polygon_centroid
from perception.segmenters.base import grow_labels


def _template(polygon: np.ndarray, yaw: float, pixel_size: float) -> np.ndarray:
    """The polygon rotated by ``yaw`` about its centroid, rasterised (uint8 0/1), tight."""
    c, s = np.cos(yaw), np.sin(yaw)
    v = (np.asarray(polygon, float) - polygon_centroid(polygon)) @ np.array([[c, s], [-s, c]])
    px = v / pixel_size                                  # (x, y) -> (col, row) offsets
    px -= px.min(axis=0)
    w, h = (np.ceil(px.max(axis=0)) + 1).astype(int)
    img = np.zeros((h, w), np.uint8)
    cv2.fillPoly(img, [np.round(px * 16).astype(np.int32)], 1, shift=4)
    return img


def split_region(region: np.ndarray, polygons: list[np.ndarray], pixel_size: float,
                 max_objects: int, yaw_step_deg: float = 5.0, min_containment: float = 0.93,
                 min_area: float = 3e-4) -> list[np.ndarray]:
    """Explain ``region`` (bool mask) by up to ``max_objects`` footprints from ``polygons``.

    Args:
        region: ``(rows, cols)`` bool, one connected region of a heightmap.
        polygons: candidate footprints (object frame, m); each may be used once.
        pixel_size: metres per pixel.
        max_objects: most pieces to cut.
        yaw_step_deg: yaw grid of the placement search.
        min_containment: share of a placed footprint that must lie inside the region.
        min_area: leftover region area (m^2) below which the search stops.

    Returns:
        Disjoint bool masks covering ``region`` (one per placed footprint), or
        ``[region]`` when fewer than two footprints could be placed.
    """
    rows, cols = np.nonzero(region)
    r0, c0 = rows.min(), cols.min()
    crop = region[r0:rows.max() + 1, c0:cols.max() + 1]
    pad = 2
    left = np.pad(crop, pad).astype(np.float32)
    labels = np.zeros(left.shape, np.int32)
    pool = sorted(range(len(polygons)), key=lambda i: -polygon_area(polygons[i]))
    placed = 0
    min_px = min_area / pixel_size ** 2
    while placed < max_objects and left.sum() >= min_px:
        best = None
        for i in pool:                                 # largest footprint first
            for yaw in np.radians(np.arange(0.0, 180.0, yaw_step_deg)):
                t = _template(polygons[i], yaw, pixel_size)
                if t.shape[0] > left.shape[0] or t.shape[1] > left.shape[1]:
                    continue
                n = float(t.sum())
                score = cv2.matchTemplate(left, t.astype(np.float32), cv2.TM_CCORR)
                _, top, _, loc = cv2.minMaxLoc(score)
                if top >= min_containment * n and (best is None or top / n > best[0]):
                    best = (top / n, i, t, loc)
            if best is not None:
                break
        if best is None:
            break
        _, i, t, (x, y) = best
        window = (slice(y, y + t.shape[0]), slice(x, x + t.shape[1]))
        take = (t > 0) & (left[window] > 0)
        labels[window][take] = placed + 1
        left[window][take] = 0.0
        pool.remove(i)
        placed += 1
    if placed < 2:
        return [region]
    # Every region pixel goes to the nearest placed footprint.
    labels = grow_labels(labels, np.pad(crop, pad), max_iter=max(crop.shape))
    out = []
    for k in range(1, placed + 1):
        m = np.zeros(region.shape, bool)
        piece = labels[pad:-pad, pad:-pad] == k
        m[r0:r0 + crop.shape[0], c0:c0 + crop.shape[1]] = piece
        if m.any():
            out.append(m)
    return out
