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
