"""Objects as regions of the camera image: connected above-table pixels, cut at occlusions.

In the camera image an object is one connected region even where its orthographic
footprint is not (a drill's head and its base, a tall bottle's cap and its front wall):
occlusion shadows exist only in the top-down render. Two objects are told apart where the
depth jumps (one in front of the other) or where only table-level pixels join them.

1. Object pixels: valid, higher than ``min_height`` above the table, lower than
   ``max_height``, and on the table region. Depth noise grows with the square of the
   distance (``sigma = noise_k * depth^2``, about 2.5 mm at 1 m for RealSense-class
   cameras), so far away the thresholds rise to ``min_height_sigmas`` (and, for the
   cores, ``core_height_sigmas``) times ``sigma``.
2. Occlusion bands: pixels whose ``(2 r + 1)^2`` neighbourhood spans more depth than
   ``max(jump_abs, jump_rel * depth)`` (RealSense-class cameras smooth a depth step
   into a ramp a few pixels wide, so a pixel-to-pixel test misses it).
3. Seeds: 4-connected regions of object pixels outside the bands and higher than
   ``core_height`` (smoothed depth makes the table between two close objects read a
   centimetre high; requiring a core keeps such bridges from joining them), of at least
   ``min_seed_pixels`` and with a part thicker than about ``2 seed_erosion`` pixels (a
   thin strip, like a bowl's near rim cut off by the depth steps on both its sides,
   seeds nothing: it is flooded from its object).
4. Every object pixel joins a seed by a marker-based watershed on the depth gradient
   (pixels flood from the seeds across the smallest depth changes first); object
   regions that hold no seed (a marker lying flat, lower than ``core_height``) are
   objects of their own when they have at least ``min_seed_pixels``.
"""
from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from perception.segmenters.base import grow_labels


@dataclass(frozen=True)
class ImageRegionParams:
    """Settings of :func:`image_regions` (metres, pixels).

    Attributes:
        min_height: lowest object pixel above the table (m).
        core_height: seeds only grow from pixels higher than this (m).
        max_height: highest object pixel (m).
        jump_radius: half-size (pixels) of the occlusion-band window.
        jump_abs, jump_rel: a depth span over the window larger than
            ``max(jump_abs, jump_rel * depth)`` (m) marks an occlusion band.
        min_seed_pixels: smallest seed (image pixels).
        seed_erosion: a core region seeds only when something of it survives an erosion
            by this many pixels (strips narrower than about twice that seed nothing).
        noise_k: depth noise ``sigma = noise_k * depth^2`` (1/m).
        min_height_sigmas, core_height_sigmas: the height thresholds are at least this
            many ``sigma``.
    """

    min_height: float = 0.008
    core_height: float = 0.02
    max_height: float = 0.40
    jump_radius: int = 2
    jump_abs: float = 0.012
    jump_rel: float = 0.025
    min_seed_pixels: int = 80
    seed_erosion: int = 2
    noise_k: float = 0.0025
    min_height_sigmas: float = 3.0
    core_height_sigmas: float = 6.0


def occlusion_bands(depth: np.ndarray, valid: np.ndarray, radius: int, jump_abs: float,
                    jump_rel: float) -> np.ndarray:
    """``(H, W)`` bool: valid pixels near a depth step (step 2 of the module docstring)."""
    k = np.ones((2 * radius + 1, 2 * radius + 1), np.uint8)
    d = np.asarray(depth, dtype=np.float32)
    hi = cv2.dilate(np.where(valid, d, 0.0).astype(np.float32), k)
    lo = cv2.erode(np.where(valid, d, np.float32(1e6)).astype(np.float32), k)
    return valid & ((hi - lo) > np.maximum(jump_abs, jump_rel * d))


def image_regions(depth: np.ndarray, height: np.ndarray, on_table: np.ndarray,
                  params: ImageRegionParams = ImageRegionParams()) -> np.ndarray:
    """Label the objects of one frame in the image.

    Args:
        depth: ``(H, W)`` float32 depth (m).
        height: ``(H, W)`` float32 height above the table (m), NaN where invalid.
        on_table: ``(H, W)`` bool pixels whose point lies over the table region.
        params: thresholds.

    Returns:
        ``(H, W)`` int32 labels, 0 = not an object, 1..n = objects.
    """
    valid = np.isfinite(height)
    h = np.nan_to_num(height, nan=0.0)
    sigma = params.noise_k * np.square(np.asarray(depth, dtype=np.float32))
    obj = (valid & on_table & (h > np.maximum(params.min_height, params.min_height_sigmas * sigma))
           & (h < params.max_height))
    obj = cv2.morphologyEx(obj.astype(np.uint8), cv2.MORPH_OPEN,
                           np.ones((3, 3), np.uint8)).astype(bool)
    band = occlusion_bands(depth, valid, params.jump_radius, params.jump_abs, params.jump_rel)
    core = obj & ~band & (h > np.maximum(params.core_height, params.core_height_sigmas * sigma))
    n, seeds, stats, _ = cv2.connectedComponentsWithStats(core.astype(np.uint8), connectivity=4)
    # a core region seeds only if it has a thick part: a thin strip on its own (a bowl's
    # near rim between two depth steps) seeds nothing, the flood reaches it from the
    # object it belongs to; a thin part of a thick region (a drill's handle) stays in it
    k = 2 * params.seed_erosion + 1
    thick = cv2.erode(core.astype(np.uint8), np.ones((k, k), np.uint8)).astype(bool)
    thick_px = np.bincount(seeds[thick], minlength=n)
    big = np.zeros(n, dtype=bool)
    big[1:] = (stats[1:, cv2.CC_STAT_AREA] >= params.min_seed_pixels) & (thick_px[1:] > 0)
    markers = np.where(big[seeds], seeds, 0).astype(np.int32)
    # object regions without a seed: low objects of their own
    n2, regions, stats2, _ = cv2.connectedComponentsWithStats(obj.astype(np.uint8),
                                                              connectivity=8)
    seeded = np.zeros(n2, dtype=bool)
    seeded[np.unique(regions[markers > 0])] = True
    low = (~seeded) & (stats2[:, cv2.CC_STAT_AREA] >= params.min_seed_pixels)
    low[0] = False
    next_label = int(markers.max()) + 1
    for r in np.flatnonzero(low):
        markers[regions == r] = next_label
        next_label += 1
    if next_label == 1:
        return np.zeros(depth.shape, dtype=np.int32)
    # watershed: background (label next_label) everywhere off the objects
    background = next_label
    markers[~obj] = background
    d = np.where(valid, np.asarray(depth, dtype=np.float32), 0.0)
    grad = cv2.morphologyEx(d, cv2.MORPH_GRADIENT, np.ones((3, 3), np.uint8))
    g8 = np.clip(grad / 0.02 * 255.0, 0, 255).astype(np.uint8)
    flooded = cv2.watershed(cv2.merge([g8, g8, g8]), markers.copy())
    labels = np.where((flooded > 0) & (flooded != background) & obj, flooded, 0).astype(np.int32)
    # object pixels the background flooded (or watershed lines, -1) go to the object
    # they touch
    labels = grow_labels(labels, obj)
    return _compact(labels)


def _compact(labels: np.ndarray) -> np.ndarray:
    """Renumber labels 1..n in order of first appearance (0 stays 0)."""
    ids = np.unique(labels)
    ids = ids[ids > 0]
    lut = np.zeros(int(labels.max()) + 1, dtype=np.int32)
    lut[ids] = np.arange(1, len(ids) + 1, dtype=np.int32)
    return lut[labels]
