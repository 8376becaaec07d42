"""The standard measures of unseen-object segmentation, on label images.

Predicted and true masks (``(H, W)`` integer label images, 0 = nothing) are matched one to
one by the Hungarian assignment on their F-measure. Then, summed over a frame (or over many
frames, :meth:`Scores.add`): overlap precision ``P = sum |p & g| / sum |p|`` over every
predicted mask, recall ``R = sum |p & g| / sum |g|`` over every true mask, ``F = 2PR / (P +
R)``; the same on the masks' boundaries, where a boundary pixel counts when the other
boundary passes within ``BOUNDARY_TOL_PX``; and the true objects matched with an F-measure
of at least ``SEGMENTED_F``.
"""
from __future__ import annotations

from dataclasses import dataclass, fields

import cv2
import numpy as np
from scipy.optimize import linear_sum_assignment

#: A boundary pixel of one mask counts as found when the other's boundary is this close.
BOUNDARY_TOL_PX = 2
#: A true object counts as segmented when its matched mask's F-measure reaches this.
SEGMENTED_F = 0.75


@dataclass
class Scores:
    """Pixel sums of one frame or many (P, R and F come from the sums, so a total weighs
    frames by their pixels).

    Attributes:
        inter: pixels of matched predicted masks inside their true masks.
        pred, true: pixels of every predicted / true mask.
        b_pred_hit, b_pred: boundary pixels of matched predicted masks near their true
            boundary; boundary pixels of every predicted mask.
        b_true_hit, b_true: the same the other way round.
        segmented: true objects matched with an F-measure of at least ``SEGMENTED_F``.
        objects: true objects.
    """

    inter: float = 0.0
    pred: float = 0.0
    true: float = 0.0
    b_pred_hit: float = 0.0
    b_pred: float = 0.0
    b_true_hit: float = 0.0
    b_true: float = 0.0
    segmented: int = 0
    objects: int = 0

    def add(self, other: "Scores") -> None:
        """Add ``other``'s sums to these."""
        for item in fields(self):
            setattr(self, item.name, getattr(self, item.name) + getattr(other, item.name))

    def prf(self) -> tuple[float, float, float, float, float, float]:
        """``(P, R, F, boundary P, boundary R, boundary F)``; 0 where a sum is empty."""
        def f(p, r):
            return 2 * p * r / (p + r) if p + r > 0 else 0.0
        p = self.inter / self.pred if self.pred else 0.0
        r = self.inter / self.true if self.true else 0.0
        bp = self.b_pred_hit / self.b_pred if self.b_pred else 0.0
        br = self.b_true_hit / self.b_true if self.b_true else 0.0
        return p, r, f(p, r), bp, br, f(bp, br)


def _boundary(mask: np.ndarray) -> np.ndarray:
    """The mask's pixels with a 4- or 8-neighbour outside it."""
    m = mask.astype(np.uint8)
    return (m - cv2.erode(m, np.ones((3, 3), np.uint8))).astype(bool)


def score_labels(pred: np.ndarray, true: np.ndarray) -> Scores:
    """Overlap and boundary sums of the predicted label image against the true one
    (both ``(H, W)`` integer ids, 0 = nothing; the module docstring)."""
    p_ids = [int(k) for k in np.unique(pred) if k]
    t_ids = [int(k) for k in np.unique(true) if k]
    out = Scores(objects=len(t_ids))
    out.pred = float(sum((pred == k).sum() for k in p_ids))
    out.true = float(sum((true == k).sum() for k in t_ids))
    p_masks = {k: pred == k for k in p_ids}
    t_masks = {k: true == k for k in t_ids}
    for m in p_masks.values():
        out.b_pred += float(_boundary(m).sum())
    for m in t_masks.values():
        out.b_true += float(_boundary(m).sum())
    if not p_ids or not t_ids:
        return out
    F = np.zeros((len(p_ids), len(t_ids)))
    for i, k in enumerate(p_ids):
        for j, g in enumerate(t_ids):
            inter = float((p_masks[k] & t_masks[g]).sum())
            F[i, j] = 2 * inter / (p_masks[k].sum() + t_masks[g].sum())
    rows, cols = linear_sum_assignment(-F)
    kernel = np.ones((2 * BOUNDARY_TOL_PX + 1,) * 2, np.uint8)
    for i, j in zip(rows, cols):
        if F[i, j] <= 0:
            continue
        pm, tm = p_masks[p_ids[i]], t_masks[t_ids[j]]
        out.inter += float((pm & tm).sum())
        pb, tb = _boundary(pm), _boundary(tm)
        out.b_pred_hit += float((pb & cv2.dilate(tb.astype(np.uint8), kernel).astype(bool)).sum())
        out.b_true_hit += float((tb & cv2.dilate(pb.astype(np.uint8), kernel).astype(bool)).sum())
        out.segmented += int(F[i, j] >= SEGMENTED_F)
    return out
