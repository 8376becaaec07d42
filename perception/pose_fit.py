"""SE(2) pose of a known object from its mask: centroid alignment + yaw by rotational overlap.

Given the object's polygon ``P`` (object frame, m) with area centroid ``c_o``, and the
mask's centroid ``c_w`` (base frame), a yaw ``theta`` places the polygon at
``[x, y] = c_w - R(theta) c_o``. ``theta`` maximises the IoU between the mask and the
polygon rasterised on the heightmap grid (coarse search over one symmetry period, then a
fine search around the best and a parabolic refinement). Yaw is reported modulo the
object's symmetry, in ``(-pi/k, pi/k]``, with ``[x, y]`` consistent with it.
"""
from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from perception.heightmap import Grid
from perception.polygons import polygon_centroid

#: Sub-pixel precision of the rasterised polygon (cv2.fillPoly ``shift`` bits).
_SHIFT = 4


@dataclass(frozen=True)
class PoseFit:
    """Result of :func:`fit_pose`.

    Attributes:
        pose: ``(3,)`` float64 ``[x, y, yaw]`` (m, rad), base frame; yaw in ``(-pi/k, pi/k]``.
        score: IoU in [0, 1] between the mask and the placed polygon.
    """

    pose: np.ndarray
    score: float


def _rotation(theta: float) -> np.ndarray:
    c, s = np.cos(theta), np.sin(theta)
    return np.array([[c, -s], [s, c]])


def reduce_yaw(yaw, symmetry: int):
    """``yaw`` (rad) reduced modulo ``2 pi / symmetry`` into ``(-pi/k, pi/k]``."""
    period = 2.0 * np.pi / max(int(symmetry), 1)
    return period / 2.0 - np.mod(period / 2.0 - np.asarray(yaw, dtype=float), period)


def equivalent_pose(pose: np.ndarray, polygon: np.ndarray, symmetry: int,
                    reference_yaw: float) -> np.ndarray:
    """The pose that places ``polygon`` like ``pose`` does up to its symmetry, with the yaw
    closest to ``reference_yaw``; the symmetry rotation is about the area centroid."""
    pose = np.asarray(pose, dtype=float)
    period = 2.0 * np.pi / max(int(symmetry), 1)
    c_o = polygon_centroid(np.asarray(polygon, dtype=float))
    c_w = pose[:2] + _rotation(pose[2]) @ c_o
    k = np.round((reference_yaw - pose[2]) / period)
    yaw = pose[2] + k * period
    return np.array([*(c_w - _rotation(yaw) @ c_o), yaw])


class _Scorer:
    """IoU of a mask against the polygon rasterised at a yaw, on a crop of the grid."""

    def __init__(self, mask: np.ndarray, polygon: np.ndarray, grid: Grid):
        rows, cols = np.nonzero(mask)
        self.c_pix = np.array([rows.mean(), cols.mean()])           # (row, col)
        self.c_world = grid.pixel_to_world(self.c_pix)
        poly = np.asarray(polygon, dtype=float)
        self.c_o = polygon_centroid(poly)
        self.local = (poly - self.c_o) / grid.pixel_size            # pixels, x/y axes
        r = np.max(np.linalg.norm(self.local, axis=1)) + 3
        r0 = int(np.floor(min(rows.min(), self.c_pix[0] - r)))
        c0 = int(np.floor(min(cols.min(), self.c_pix[1] - r)))
        r1 = int(np.ceil(max(rows.max(), self.c_pix[0] + r))) + 1
        c1 = int(np.ceil(max(cols.max(), self.c_pix[1] + r))) + 1
        self.origin = np.array([r0, c0], dtype=float)
        crop = np.zeros((r1 - r0, c1 - c0), np.uint8)
        rr, cc = rows - r0, cols - c0
        crop[rr, cc] = 1
        self.mask = crop.astype(bool)
        self.mask_area = int(rows.size)
        self.canvas = np.zeros_like(crop)

    def raster(self, theta: float) -> np.ndarray:
        v = self.local @ _rotation(theta).T                          # (x, y) pixel offsets
        centre = self.c_pix - self.origin                            # (row, col)
        pts = np.stack([centre[1] + v[:, 0], centre[0] + v[:, 1]], axis=1)  # (col, row)
        self.canvas[:] = 0
        cv2.fillPoly(self.canvas, [np.round(pts * (1 << _SHIFT)).astype(np.int32)], 1,
                     lineType=cv2.LINE_8, shift=_SHIFT)
        return self.canvas.astype(bool)

    def iou(self, theta: float) -> float:
        model = self.raster(theta)
        inter = np.count_nonzero(model & self.mask)
        union = self.mask_area + np.count_nonzero(model) - inter
        return inter / union if union else 0.0

    def pose(self, theta: float) -> np.ndarray:
        return np.array([*(self.c_world - _rotation(theta) @ self.c_o), theta])


def fit_pose(mask: np.ndarray, grid: Grid, polygon: np.ndarray, symmetry: int = 1,
             coarse_step_deg: float = 3.0, fine_step_deg: float = 0.25) -> PoseFit:
    """Fit the SE(2) pose of ``polygon`` (object frame, ``(m, 2)`` m) to ``mask``.

    Args:
        mask: ``(rows, cols)`` bool on ``grid``, non-empty.
        grid: the heightmap grid (see :mod:`perception.heightmap` for the convention).
        polygon: the object's footprint in its own frame.
        symmetry: rotational symmetry order k (1 = none); the search covers 2 pi / k.
        coarse_step_deg, fine_step_deg: yaw search steps (degrees).
    """
    k = max(int(symmetry), 1)
    sc = _Scorer(mask, polygon, grid)
    period = 2.0 * np.pi / k
    coarse = np.arange(0.0, period, np.radians(coarse_step_deg))
    scores = np.array([sc.iou(t) for t in coarse])
    # Fine search around the two best coarse peaks (near-symmetric shapes).
    best_t, best_s = 0.0, -1.0
    for i in np.argsort(scores)[::-1][:2]:
        fine = coarse[i] + np.arange(-coarse_step_deg, coarse_step_deg + 1e-9,
                                     fine_step_deg) * np.pi / 180.0
        fs = np.array([sc.iou(t) for t in fine])
        j = int(np.argmax(fs))
        t = fine[j]
        if 0 < j < len(fs) - 1:                      # parabolic refinement
            a, b, c = fs[j - 1], fs[j], fs[j + 1]
            den = a - 2 * b + c
            if den < 0:
                t += 0.5 * (a - c) / den * np.radians(fine_step_deg)
        if fs[j] > best_s:
            best_t, best_s = t, fs[j]
    yaw = float(reduce_yaw(best_t, k))
    pose = equivalent_pose(sc.pose(best_t), polygon, k, yaw)
    return PoseFit(pose=pose, score=float(best_s))


def principal_yaw(mask: np.ndarray) -> float:
    """Major-axis direction (rad, modulo pi, in (-pi/2, pi/2]) of ``mask`` from its second
    moments, in the base frame (grid rows are +y, cols +x)."""
    m = cv2.moments(mask.astype(np.uint8), binaryImage=True)
    return float(0.5 * np.arctan2(2.0 * m["mu11"], m["mu20"] - m["mu02"]))
