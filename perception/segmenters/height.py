"""The default, non-learned segmenter: height above the table, split at height steps and
colour edges (optionally by distance-transform watershed)."""
from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from perception.segmenters.base import clean_mask, disjoint, grow_labels


@dataclass
class HeightSegmenter:
    """Objects = connected regions higher than ``min_height`` above the table.

    Touching objects form one region; it is split where the height jumps by more than
    ``height_step`` or the colour changes by more than ``color_edge`` (CIE Lab units,
    morphological gradient over 3x3) between neighbouring pixels: the region minus those
    edge pixels gives seeds, which grow back over the edges (geodesic dilation inside the
    region). ``watershed=True`` additionally splits each remaining region at necks of its
    distance transform (same-colour, same-height objects; it may split non-convex ones).

    Attributes:
        min_height: metres above the table for a pixel to belong to an object.
        min_area: smallest object area (m^2); smaller regions are dropped.
        height_step: height jump (m) between neighbours that separates two objects.
        color_edge: Lab colour difference that separates two objects (None = off).
        min_seed_area: smallest seed (m^2) after removing edges.
        watershed: also split at distance-transform necks.
        watershed_ratio: seeds are the pixels farther than this fraction of the
            region's largest inner distance from its border.
    """

    min_height: float = 0.008
    min_area: float = 3e-4
    height_step: float = 0.008
    color_edge: float | None = 14.0
    min_seed_area: float = 1.2e-4
    watershed: bool = False
    watershed_ratio: float = 0.6
    name: str = "height"

    def segment(self, height: np.ndarray, color: np.ndarray, pixel_size: float
                ) -> list[np.ndarray]:
        """See :class:`perception.segmenters.base.Segmenter`."""
        h = np.nan_to_num(np.asarray(height, dtype=np.float32), nan=0.0)
        fg = (h > self.min_height).astype(np.uint8)
        k3 = np.ones((3, 3), np.uint8)
        fg = cv2.morphologyEx(fg, cv2.MORPH_OPEN, k3)
        px_area = pixel_size * pixel_size
        edges = cv2.morphologyEx(h, cv2.MORPH_GRADIENT, k3) > self.height_step
        if self.color_edge is not None:
            lab = cv2.cvtColor(cv2.GaussianBlur(color, (3, 3), 0).astype(np.float32) / 255.0,
                               cv2.COLOR_RGB2Lab)
            grad = np.max(np.stack([cv2.morphologyEx(lab[..., i], cv2.MORPH_GRADIENT, k3)
                                    for i in range(3)]), axis=0)
            edges |= grad > self.color_edge
        core = (fg.astype(bool) & ~edges).astype(np.uint8)
        n, seeds, stats, _ = cv2.connectedComponentsWithStats(core, connectivity=4)
        labels = np.zeros(h.shape, np.int32)
        next_label = 1
        for i in range(1, n):
            if stats[i, cv2.CC_STAT_AREA] * px_area >= self.min_seed_area:
                labels[seeds == i] = next_label
                next_label += 1
        labels = grow_labels(labels, fg.astype(bool))
        # Regions that had no seed (thin, all edge) keep their own label.
        rest = (fg.astype(bool) & (labels == 0)).astype(np.uint8)
        n2, rl, st2, _ = cv2.connectedComponentsWithStats(rest, connectivity=8)
        for i in range(1, n2):
            if st2[i, cv2.CC_STAT_AREA] * px_area >= self.min_area:
                labels[rl == i] = next_label
                next_label += 1
        masks = []
        for lab_id in range(1, next_label):
            m = labels == lab_id
            if not m.any():
                continue
            parts = _watershed_split(m, self.watershed_ratio, self.min_seed_area / px_area) \
                if self.watershed else [m]
            for part in parts:
                part = clean_mask(part)
                if part.sum() * px_area >= self.min_area:
                    masks.append(part)
        return disjoint(masks)


def _watershed_split(mask: np.ndarray, ratio: float, min_seed_px: float) -> list[np.ndarray]:
    """Split ``mask`` at necks: seeds = distance transform above ``ratio`` of its maximum."""
    m = mask.astype(np.uint8)
    dist = cv2.distanceTransform(m, cv2.DIST_L2, 5)
    if dist.max() <= 0:
        return [mask]
    seeds = (dist > ratio * dist.max()).astype(np.uint8)
    n, sl, st, _ = cv2.connectedComponentsWithStats(seeds, connectivity=8)
    keep = [i for i in range(1, n) if st[i, cv2.CC_STAT_AREA] >= min_seed_px * 0.25]
    if len(keep) <= 1:
        return [mask]
    labels = np.zeros(mask.shape, np.int32)
    for j, i in enumerate(keep, 1):
        labels[sl == i] = j
    # Flood the seeds level by level, from the inside out (a watershed on -distance).
    for level in np.linspace(ratio, 0.0, 8)[1:]:
        labels = grow_labels(labels, mask & (dist >= level * dist.max()))
    return [labels == j for j in range(1, len(keep) + 1)]
