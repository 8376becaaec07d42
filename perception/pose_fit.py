"""SE(2) pose of a known object from its mask: centroid alignment + yaw by rotational overlap.

Given the object's polygon ``P`` (object frame, m) with area centroid ``c_o``, and the
mask's centroid ``c_w`` (base frame), a yaw ``theta`` places the polygon at
``[x, y] = c_w - R(theta) c_o``. ``theta`` maximises the soft IoU between the mask and
the polygon rasterised with anti-aliased edges on the heightmap grid: a coarse search over
one symmetry period, then a fine search around the two best coarse yaws with a parabolic
refinement. Pixels without data that another object hid are left out of the overlap
(:func:`occlusion_weights`).

The IoU landscape of a pixel mask has small ripples (staircase edges), so the pose is
finally refined, position and yaw together, by a robust least-squares fit of the
polygon's boundary to the mask's boundary pixels (signed distances, :func:`refine_pose`).
Yaw is reported modulo the object's symmetry, in ``(-pi/k, pi/k]``, with ``[x, y]``
consistent with it; :func:`yaw_ambiguities` / :func:`nearest_equivalent` resolve yaws a
camera cannot tell apart towards a reference.

**Yaw branches** (:func:`choose_branch`): an outline that nearly overlaps itself turned
(a rectangle traced with noise, declared without symmetry: its half turn overlaps it by
0.95) fits its mask about as well at both yaws, and which one wins changes from frame to
frame. Every rotation under which the outline overlaps itself by at least
``NEAR_SYMMETRY_IOU`` is fitted and scored; the branches whose fits are within
``BRANCH_MARGIN`` of the best are the ones the camera cannot tell apart, and of those the
one nearest the reference (the object's previous or expected pose) is kept, so that an
object that did not move keeps its yaw hypothesis.
"""
from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np
from scipy.optimize import least_squares
from shapely import affinity
from shapely.geometry import Polygon

from perception.heightmap import Grid
from perception.polygons import polygon_centroid

#: Sub-pixel precision of the rasterised polygon (cv2.fillPoly ``shift`` bits).
_SHIFT = 4
#: A rotation under which an outline overlaps itself (IoU) by at least this much is a yaw
#: branch worth fitting (module docstring): the outlines of the paper's quadrilaterals
#: overlap themselves by 0.85-0.99 turned half round; an L by 0.25-0.55.
NEAR_SYMMETRY_IOU = 0.85
#: Fits of two yaw branches within this IoU of each other are a tie the reference breaks:
#: the fits of a near-rectangle's two branches were measured 0.003-0.016 apart when the
#: camera could not tell them (docs/benchmarks.md, "--shapes-from-image").
BRANCH_MARGIN = 0.02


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

    def __init__(self, mask: np.ndarray, polygon: np.ndarray, grid: Grid,
                 known: np.ndarray | None = None, viewpoint: np.ndarray | None = None):
        rows, cols = np.nonzero(mask)
        self.c_pix = np.array([rows.mean(), cols.mean()])           # (row, col)
        self.c_world = grid.pixel_to_world(self.c_pix)
        self._ps = grid.pixel_size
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
        self.maskf = self.mask.astype(np.float32)
        self._inside = self._outside = None
        # Pixels without data (occluded) count neither for nor against the model.
        if known is None:
            self.weight = np.ones_like(self.maskf)
        else:
            kc = _crop(known, r0, c0, r1, c1)
            vp = None if viewpoint is None else grid.world_to_pixel(viewpoint) - [r0, c0]
            self.weight = occlusion_weights(self.mask, kc, vp)
        self.canvas = np.zeros_like(crop)

    def raster(self, theta: float) -> np.ndarray:
        """The polygon at yaw ``theta`` on the crop: float32 coverage in [0, 1]
        (anti-aliased edges, so the overlap varies smoothly with ``theta``)."""
        v = self.local @ _rotation(theta).T                          # (x, y) pixel offsets
        centre = self.c_pix - self.origin                            # (row, col)
        pts = np.stack([centre[1] + v[:, 0], centre[0] + v[:, 1]], axis=1)  # (col, row)
        self.canvas[:] = 0
        cv2.fillPoly(self.canvas, [np.round(pts * (1 << _SHIFT)).astype(np.int32)], 255,
                     lineType=cv2.LINE_AA, shift=_SHIFT)
        return self.canvas.astype(np.float32) * np.float32(1.0 / 255.0)

    def iou(self, theta: float) -> float:
        """Soft IoU: sum(min(model, mask) w) / sum(max(model, mask) w), w the pixel weights.

        With a binary mask, min = model * mask and max = mask + model * (1 - mask), so both
        sums are dot products with precomputed weight images.
        """
        if self._inside is None:
            w = self.weight.ravel()
            m = self.maskf.ravel()
            self._inside = (w * m).astype(np.float32)
            self._outside = (w * (1.0 - m)).astype(np.float32)
            self._mask_sum = float(self._inside.sum())
        model = self.raster(theta).ravel()
        inter = float(model @ self._inside)
        union = self._mask_sum + float(model @ self._outside)
        return inter / union if union else 0.0

    def iou_at(self, pose: np.ndarray) -> float:
        """Soft IoU with the polygon placed at a full pose ``[x, y, yaw]``."""
        c_w = np.asarray(pose[:2]) + _rotation(pose[2]) @ self.c_o
        shift = self.c_pix.copy()
        self.c_pix = self.c_pix + (np.asarray(
            [c_w[1] - self.c_world[1], c_w[0] - self.c_world[0]]) / self._ps)
        try:
            return self.iou(float(pose[2]))
        finally:
            self.c_pix = shift

    def pose(self, theta: float) -> np.ndarray:
        return np.array([*(self.c_world - _rotation(theta) @ self.c_o), theta])


def occlusion_weights(mask: np.ndarray, known: np.ndarray, viewpoint_rc: np.ndarray | None,
                      max_steps: int = 40) -> np.ndarray:
    """Which pixels can tell whether the object is there: ``(rows, cols)`` float32 in {0, 1}.

    Known pixels count (1). A pixel without data counts too when walking from it towards
    the camera's nadir ``viewpoint_rc`` (``[row, col]`` on this crop) reaches the object's
    own ``mask`` within ``max_steps`` pixels: it is table hidden by the object (its own
    shadow), so not the object's top. Other pixels without data were hidden by something
    else (a taller neighbour) and do not count (0). Without a viewpoint every pixel
    without data is ignored.
    """
    weight = known.astype(np.float32)
    if viewpoint_rc is None:
        return weight
    rr, cc = np.nonzero(~known)
    if rr.size == 0:
        return weight
    d = np.asarray(viewpoint_rc, dtype=float)[None] - np.stack([rr, cc], axis=1)
    d /= np.maximum(np.linalg.norm(d, axis=1, keepdims=True), 1e-9)
    hit = np.zeros(rr.size, dtype=bool)
    other = np.zeros(rr.size, dtype=bool)
    for step in range(1, max_steps + 1):
        r = np.round(rr + step * d[:, 0]).astype(int)
        c = np.round(cc + step * d[:, 1]).astype(int)
        inside = (r >= 0) & (r < mask.shape[0]) & (c >= 0) & (c < mask.shape[1])
        r, c = np.clip(r, 0, mask.shape[0] - 1), np.clip(c, 0, mask.shape[1] - 1)
        on_mask = inside & mask[r, c]
        hit |= on_mask & ~other
        # A known pixel that is not this object ends the walk (another occluder or table).
        other |= inside & known[r, c] & ~mask[r, c]
    weight[rr[hit], cc[hit]] = 1.0
    return weight


def _crop(img: np.ndarray, r0: int, c0: int, r1: int, c1: int) -> np.ndarray:
    """``img[r0:r1, c0:c1]``, padded with False outside the image."""
    out = np.zeros((r1 - r0, c1 - c0), dtype=img.dtype)
    rr0, cc0 = max(r0, 0), max(c0, 0)
    rr1, cc1 = min(r1, img.shape[0]), min(c1, img.shape[1])
    if rr1 > rr0 and cc1 > cc0:
        out[rr0 - r0:rr1 - r0, cc0 - c0:cc1 - c0] = img[rr0:rr1, cc0:cc1]
    return out


def fit_pose(mask: np.ndarray, grid: Grid, polygon: np.ndarray, symmetry: int = 1,
             coarse_step_deg: float = 5.0, fine_step_deg: float = 1.0,
             known: np.ndarray | None = None, viewpoint: np.ndarray | None = None
             ) -> PoseFit:
    """Fit the SE(2) pose of ``polygon`` (object frame, ``(m, 2)`` m) to ``mask``.

    Args:
        mask: ``(rows, cols)`` bool on ``grid``, non-empty.
        grid: the heightmap grid (see :mod:`perception.heightmap` for the convention).
        polygon: the object's footprint in its own frame.
        symmetry: rotational symmetry order k (1 = none); the search covers 2 pi / k.
        coarse_step_deg, fine_step_deg: yaw search steps (degrees).
        known: ``(rows, cols)`` bool, pixels with data (``Heightmap.valid``); pixels
            without (occlusion shadows of taller neighbours) are ignored by the overlap
            and their boundary by the refinement. ``None`` = all known.
        viewpoint: ``(2,)`` base-frame ``[x, y]`` of the camera (tells the object's own
            shadow, which does count, from other objects' shadows; see
            :func:`occlusion_weights`).
    """
    k = max(int(symmetry), 1)
    sc = _Scorer(mask, polygon, grid, known, viewpoint)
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
    pose0 = sc.pose(best_t)
    pose1 = refine_pose(mask, grid, polygon, pose0, weight=sc.weight, origin=sc.origin)
    s1 = sc.iou_at(pose1)
    if s1 >= best_s - 0.01:
        pose0, best_s = pose1, s1
    yaw = float(reduce_yaw(pose0[2], k))
    pose = equivalent_pose(pose0, polygon, k, yaw)
    return PoseFit(pose=pose, score=float(best_s))


def _signed_distance(points: np.ndarray, polygon: np.ndarray) -> np.ndarray:
    """Signed distance (m) of ``points`` ``(N, 2)`` to the boundary of ``polygon``
    ``(m, 2)``: negative inside, positive outside."""
    a = polygon
    b = np.roll(polygon, -1, axis=0)
    ab = b - a                                                  # (m, 2)
    ap = points[:, None, :] - a[None]                           # (N, m, 2)
    t = np.clip((ap * ab).sum(-1) / np.maximum((ab * ab).sum(-1), 1e-18), 0.0, 1.0)
    d = np.linalg.norm(ap - t[..., None] * ab, axis=-1).min(axis=1)
    # Even-odd rule for inside.
    y = points[:, 1:2]
    cond = (a[None, :, 1] > y) != (b[None, :, 1] > y)
    xint = a[None, :, 0] + (y - a[None, :, 1]) * ab[None, :, 0] / np.where(
        ab[None, :, 1] == 0, 1e-18, ab[None, :, 1])
    inside = (cond & (points[:, 0:1] < xint)).sum(axis=1) % 2 == 1
    return np.where(inside, -d, d)


def refine_pose(mask: np.ndarray, grid: Grid, polygon: np.ndarray, pose: np.ndarray,
                max_points: int = 400, weight: np.ndarray | None = None,
                origin: np.ndarray | None = None) -> np.ndarray:
    """Refine ``pose`` ``[x, y, yaw]`` so that the placed polygon's boundary runs through
    the mask's boundary.

    The mask's outer boundary pixels (their centres lie on average half a pixel inside the
    true outline) should sit at signed distance ``-pixel_size / 2`` from the placed polygon;
    robust (soft-L1, 1 pixel scale) least squares over ``(x, y, yaw)``.
    Boundary pixels within 2 pixels of a pixel that does not count (``weight`` 0 on the
    crop whose pixel (0, 0) is ``origin`` of the grid; see :func:`occlusion_weights`) are
    not used: there the mask ends because the view is blocked, not because the object does.
    Returns the refined ``(3,)`` pose (yaw not reduced).
    """
    contours, _ = cv2.findContours(mask.astype(np.uint8), cv2.RETR_EXTERNAL,
                                   cv2.CHAIN_APPROX_NONE)
    if not contours:
        return np.asarray(pose, dtype=float)
    c = max(contours, key=len).reshape(-1, 2)[:, ::-1]                # (row, col)
    if weight is not None:
        blocked = cv2.dilate((weight == 0).astype(np.uint8), np.ones((5, 5), np.uint8)) > 0
        lc = c - np.asarray(origin, dtype=int)
        free = ~blocked[lc[:, 0], lc[:, 1]]
        if free.sum() >= max(12, 0.3 * len(c)):
            c = c[free]
    c = c.astype(float)
    if len(c) > max_points:
        c = c[np.linspace(0, len(c) - 1, max_points).astype(int)]
    pts = grid.pixel_to_world(c)
    poly = np.asarray(polygon, dtype=float)
    ps = grid.pixel_size

    def residual(p):
        placed = poly @ _rotation(p[2]).T + p[:2]
        return (_signed_distance(pts, placed) + 0.5 * ps) / ps

    sol = least_squares(residual, np.asarray(pose, dtype=float), loss="soft_l1", f_scale=1.0,
                        x_scale=[ps, ps, ps / max(np.max(np.linalg.norm(poly, axis=1)), ps)],
                        max_nfev=60)
    return sol.x


def yaw_ambiguities(polygon: np.ndarray, min_iou: float = 0.96, step_deg: float = 2.0
                    ) -> np.ndarray:
    """Rotations (rad, about the area centroid, in [0, 2 pi)) that a camera cannot tell
    from no rotation: 0 and every local maximum of the polygon's self-overlap profile
    IoU(P, rot(P, a)) that reaches ``min_iou``. A rectangle gives {0, pi}; a nearly round
    decagon gives ten; an L gives {0}. ``min_iou`` = 0.96: on 2 mm pixels with depth noise,
    masks of a 9 cm decagon 36 degrees apart (self-IoU 0.968) were measured to be confused
    (paper case_8_4, o1)."""

    poly = Polygon(np.asarray(polygon, dtype=float))
    c = poly.centroid
    angles = np.arange(0.0, 360.0, step_deg)

    def self_iou(a: float) -> float:
        rot = affinity.rotate(poly, a, origin=c)
        return poly.intersection(rot).area / max(poly.union(rot).area, 1e-18)

    prof = np.array([1.0] + [self_iou(a) for a in angles[1:]])
    out = [0.0]
    n = len(angles)
    for i in range(1, n):
        if prof[i] >= min_iou and prof[i] >= prof[i - 1] and prof[i] >= prof[(i + 1) % n]:
            fine = angles[i] + np.arange(-step_deg, step_deg + 1e-9, 0.25)
            best = fine[int(np.argmax([self_iou(a) for a in fine]))]
            out.append(np.radians(best))
    return np.array(out)


def nearest_equivalent(pose: np.ndarray, polygon: np.ndarray, symmetry: int,
                       offsets: np.ndarray, reference_yaw: float) -> np.ndarray:
    """Among the poses whose footprints look the same as ``pose``'s (rotations by
    ``offsets`` about the centroid, see :func:`yaw_ambiguities`), the one whose yaw is
    closest to ``reference_yaw`` modulo the declared ``symmetry``; yaw then reduced into
    ``(-pi/k, pi/k]`` (``k = symmetry``)."""
    period = 2.0 * np.pi / max(int(symmetry), 1)
    best, best_err = None, np.inf
    for a in np.atleast_1d(offsets):
        cand = _rotate_about_centroid(np.asarray(pose, dtype=float), polygon, float(a))
        d = np.mod(cand[2] - reference_yaw + period / 2.0, period) - period / 2.0
        if abs(d) < best_err - 1e-9:
            best, best_err = cand, abs(d)
    return equivalent_pose(best, polygon, symmetry, float(reduce_yaw(best[2], symmetry)))


def choose_branch(mask: np.ndarray, grid: Grid, polygon: np.ndarray, pose: np.ndarray,
                  symmetry: int, offsets: np.ndarray, reference_yaw: float,
                  known: np.ndarray | None = None, viewpoint: np.ndarray | None = None,
                  margin: float = BRANCH_MARGIN) -> PoseFit:
    """The yaw branch of a fitted ``pose`` that the mask supports and that is nearest the
    reference (module docstring, "Yaw branches").

    Args:
        mask, grid, polygon, known, viewpoint: as for :func:`fit_pose`.
        pose: ``(3,)`` the fit's pose ``[x, y, yaw]`` (m, rad).
        symmetry: the declared symmetry order k.
        offsets: rotations (rad, about the centroid) to try besides 0, e.g.
            :func:`yaw_ambiguities` at ``NEAR_SYMMETRY_IOU``.
        reference_yaw: where the object is believed to point (rad).
        margin: IoU within which two branches' fits are a tie.

    Returns:
        The chosen branch's refined pose (yaw reduced into ``(-pi/k, pi/k]``) and its IoU.
    """
    sc = _Scorer(mask, polygon, grid, known, viewpoint)
    period = 2.0 * np.pi / max(int(symmetry), 1)
    cands = []
    for a in np.unique(np.concatenate([[0.0], np.atleast_1d(offsets)])):
        cand = _rotate_about_centroid(np.asarray(pose, dtype=float), polygon, float(a))
        if a != 0.0:
            cand = refine_pose(mask, grid, polygon, cand, weight=sc.weight, origin=sc.origin)
        cands.append((cand, sc.iou_at(cand)))
    best = max(score for _, score in cands)

    def turn(c):
        return abs(np.mod(c[2] - reference_yaw + period / 2.0, period) - period / 2.0)

    chosen, score = min((c for c in cands if c[1] >= best - margin), key=lambda c: turn(c[0]))
    yaw = float(reduce_yaw(chosen[2], symmetry))
    return PoseFit(pose=equivalent_pose(chosen, polygon, symmetry, yaw), score=float(score))


def _rotate_about_centroid(pose: np.ndarray, polygon: np.ndarray, angle: float) -> np.ndarray:
    c_o = polygon_centroid(np.asarray(polygon, dtype=float))
    c_w = pose[:2] + _rotation(pose[2]) @ c_o
    yaw = pose[2] + angle
    return np.array([*(c_w - _rotation(yaw) @ c_o), yaw])


def principal_yaw(mask: np.ndarray) -> float:
    """Major-axis direction (rad, modulo pi, in (-pi/2, pi/2]) of ``mask`` from its second
    moments, in the base frame (grid rows are +y, cols +x)."""
    m = cv2.moments(mask.astype(np.uint8), binaryImage=True)
    return float(0.5 * np.arctan2(2.0 * m["mu11"], m["mu20"] - m["mu02"]))
