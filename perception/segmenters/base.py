"""The segmenter interface and the mask clean-up every segmenter shares."""
from __future__ import annotations

from typing import Protocol, runtime_checkable

import cv2
import numpy as np


@runtime_checkable
class Segmenter(Protocol):
    """Turns an orthographic render into object masks.

    ``segment(height, color, pixel_size)``:
        height: ``(rows, cols)`` float32 metres above the table, NaN = no data
            (a :class:`perception.heightmap.Heightmap`'s ``height``).
        color: ``(rows, cols, 3)`` uint8 RGB of the same render.
        pixel_size: metres per pixel.
    Returns a list of ``(rows, cols)`` bool masks, one per object, pairwise disjoint.
    """

    name: str

    def segment(self, height: np.ndarray, color: np.ndarray, pixel_size: float
                ) -> list[np.ndarray]:
        ...


def clean_mask(mask: np.ndarray) -> np.ndarray:
    """The largest 8-connected component of ``mask`` with its holes filled (bool, same shape)."""
    m = mask.astype(np.uint8)
    n, labels, stats, _ = cv2.connectedComponentsWithStats(m, connectivity=8)
    if n <= 1:
        return np.zeros(mask.shape, dtype=bool)
    k = 1 + int(np.argmax(stats[1:, cv2.CC_STAT_AREA]))
    comp = (labels == k).astype(np.uint8)
    contours, _ = cv2.findContours(comp, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE)
    filled = np.zeros_like(comp)
    cv2.drawContours(filled, contours, -1, 1, thickness=cv2.FILLED)
    return filled.astype(bool)


def grow_labels(labels: np.ndarray, region: np.ndarray, max_iter: int = 50) -> np.ndarray:
    """Geodesic dilation of ``labels`` (int32, 0 = none) inside ``region`` until stable."""
    k3 = np.ones((3, 3), np.uint8)
    labels = labels.copy()
    for _ in range(max_iter):
        todo = region & (labels == 0)
        if not todo.any():
            break
        grown = cv2.dilate(labels.astype(np.float32), k3).astype(np.int32)
        add = todo & (grown > 0)
        if not add.any():
            break
        labels[add] = grown[add]
    return labels


def disjoint(masks: list[np.ndarray]) -> list[np.ndarray]:
    """The masks in order, each without the pixels an earlier one claimed (empty ones
    dropped)."""
    taken = None
    out = []
    for m in masks:
        if taken is not None:
            m = m & ~taken
        taken = m.copy() if taken is None else (taken | m)
        if m.any():
            out.append(m)
    return out
