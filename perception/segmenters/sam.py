"""Segment Anything on the orthographic colour render, prompted from the depth (extra ``sam``).

The default model is MobileSAM (``vit_t``) with its official weights, installed from the
package index and verified (:mod:`perception.segmenters.sam_weights`); ``checkpoint``
takes a user's own file instead (MobileSAM ``vit_t``, or SAM's ``vit_b``/``vit_l``/``vit_h``
through ``segment_anything``). The model runs on the GPU when torch sees one, else on the
CPU.

Prompts are chosen, not gridded (a blind 16 x 16 grid costs about 87 s on one core): one
encoder pass per frame, then batched decoder calls for every candidate region of the
height render (:func:`depth_prompts`: a box around each connected region above the table,
and point prompts at the distance-transform peaks of a region whose outline is far from
convex, where the depth suggests more than one object). SAM's masks and the depth then
decide together (:func:`filter_masks`): a mask that is mostly flat table is dropped, only
its above-table part is kept, and masks that overlap kept ones are dropped, so a depth
region SAM splits by appearance comes out split and a duplicate of a kept object does not.
``torch``, ``mobile_sam`` and ``segment_anything`` are imported on first use, never at
module import.
"""
from __future__ import annotations

import pickle
import warnings
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import cv2
import numpy as np

from perception.config import SAM_MODEL_TYPES
from perception.segmenters.base import clean_mask
from perception.segmenters.sam_weights import SAM_EXTRA, mobile_sam_weights
from planning.errors import BadInputError

#: MobileSAM's model type (``mobile_sam``); SAM's (``segment_anything``) follow it in
#: :data:`perception.config.SAM_MODEL_TYPES`.
MOBILE_SAM = "vit_t"
#: Pixels added around each region's box prompt.
BOX_PAD_PX = 2


@dataclass
class SamSegmenter:
    """SAM's masks for depth prompts, restricted to pixels above the table.

    Attributes:
        checkpoint: path of a checkpoint of ``model_type``, or ``None``: the installed
            MobileSAM weights (``vit_t`` only).
        model_type: ``vit_t`` (MobileSAM, the default), ``vit_b``, ``vit_l`` or ``vit_h``.
        device: torch device; ``None``: ``cuda`` when available, else ``cpu``.
        max_points_per_region: point prompts of a non-convex region (its distance peaks).
        split_solidity: a region whose area is less than this share of its convex hull's
            gets point prompts besides its box.
        min_peak_radius: metres; a distance peak nearer the region's edge than this is no
            object centre (and peaks closer together than twice this are one).
        min_height: metres above the table for a pixel to count as object.
        min_area: smallest kept mask (m^2, its above-table part); smaller regions get no
            prompt.
        max_area_fraction: masks covering more of the render than this are dropped (table).
        min_above_fraction: share of a mask's pixels that must be above the table.
        max_overlap: a mask overlapping already kept masks by more than this share of its
            own area is dropped (duplicates, parts of kept objects).
        border_px: masks within this many pixels of the render's border are dropped.
    """

    checkpoint: str | None = None
    model_type: str = MOBILE_SAM
    device: str | None = None
    max_points_per_region: int = 4
    split_solidity: float = 0.95
    min_peak_radius: float = 0.012
    min_height: float = 0.008
    min_area: float = 3e-4
    max_area_fraction: float = 0.3
    min_above_fraction: float = 0.6
    max_overlap: float = 0.3
    border_px: int = 1
    name: str = "sam"
    _predictor: Any = field(default=None, init=False, repr=False)

    def _load(self):
        """The predictor (model loaded once, on ``device``); one-line BadInputErrors for an
        unknown model type, a missing extra, a missing or foreign checkpoint."""
        if self._predictor is not None:
            return self._predictor
        if self.model_type not in SAM_MODEL_TYPES:
            raise BadInputError(f"unknown SAM model type {self.model_type!r}; choose one of "
                                f"{', '.join(SAM_MODEL_TYPES)}", field="sam_model_type")
        if self.checkpoint is None and self.model_type != MOBILE_SAM:
            raise BadInputError(f"SAM {self.model_type} needs a checkpoint file (only "
                                f"MobileSAM's {MOBILE_SAM} weights are installed)",
                                field="sam_checkpoint")
        try:
            import torch
            with warnings.catch_warnings():
                # mobile_sam imports timm's deprecated paths and re-registers TinyViT names:
                # warnings about the model code, not about the user's run
                warnings.simplefilter("ignore", FutureWarning)
                warnings.simplefilter("ignore", UserWarning)
                if self.model_type == MOBILE_SAM:
                    from mobile_sam import SamPredictor, sam_model_registry
                else:
                    from segment_anything import SamPredictor, sam_model_registry
        except ImportError as exc:
            raise BadInputError(f"the SAM model code is not installed ({exc.name}); install "
                                f"the sam extra: {SAM_EXTRA}", field="--segmenter") from exc
        path = mobile_sam_weights() if self.checkpoint is None else Path(self.checkpoint)
        if not path.is_file():
            raise BadInputError("no such checkpoint file", source=str(path),
                                field="sam_checkpoint")
        model = sam_model_registry[self.model_type](checkpoint=None)
        try:
            state = torch.load(str(path), map_location="cpu", weights_only=True)
            model.load_state_dict(state)
        except (RuntimeError, OSError, ValueError, EOFError, pickle.UnpicklingError) as exc:
            raise BadInputError(f"not a {self.model_type} checkpoint ({exc})".splitlines()[0],
                                source=str(path), field="sam_checkpoint") from exc
        device = self.device or ("cuda" if torch.cuda.is_available() else "cpu")
        model.to(device).eval()
        self._predictor = SamPredictor(model)
        return self._predictor

    def segment(self, height: np.ndarray, color: np.ndarray, pixel_size: float
                ) -> list[np.ndarray]:
        """See :class:`perception.segmenters.base.Segmenter`."""
        boxes, points = depth_prompts(height, pixel_size, self.min_height, self.min_area,
                                      self.split_solidity, self.max_points_per_region,
                                      self.min_peak_radius)
        if not len(boxes):
            return []
        masks, scores = self._decode(inpaint_empty(color, np.isfinite(height)), boxes, points)
        order = np.argsort(-scores, kind="stable")
        return filter_masks([masks[i] for i in order], height, pixel_size,
                            min_height=self.min_height, min_area=self.min_area,
                            max_area_fraction=self.max_area_fraction,
                            min_above_fraction=self.min_above_fraction,
                            max_overlap=self.max_overlap, border_px=self.border_px)

    def _decode(self, image: np.ndarray, boxes: np.ndarray, points: np.ndarray
                ) -> tuple[list[np.ndarray], np.ndarray]:
        """One encoder pass of ``image`` ``(rows, cols, 3)`` RGB, then one batched decoder
        call for the ``boxes`` ``(B, 4)`` (x0, y0, x1, y1 pixels; one mask each) and one
        for the ``points`` ``(P, 2)`` (x, y; SAM's best of three masks each). Returns the
        bool masks ``(rows, cols)`` and their predicted IoU scores ``(B + P,)``."""
        predictor = self._load()            # a missing extra is a one-line error here
        import torch

        predictor.set_image(image)
        shape = image.shape[:2]
        device = predictor.device
        masks: list[np.ndarray] = []
        scores: list[float] = []
        with torch.no_grad():
            tb = predictor.transform.apply_boxes_torch(
                torch.as_tensor(boxes, dtype=torch.float, device=device), shape)
            m, s, _ = predictor.predict_torch(None, None, boxes=tb, multimask_output=False)
            masks += list(m[:, 0].cpu().numpy())
            scores += s[:, 0].cpu().tolist()
            if len(points):
                tp = predictor.transform.apply_coords_torch(
                    torch.as_tensor(points[:, None, :], dtype=torch.float, device=device),
                    shape)
                labels = torch.ones(tp.shape[:2], dtype=torch.int, device=device)
                m, s, _ = predictor.predict_torch(tp, labels, multimask_output=True)
                best = s.argmax(dim=1)
                rows = torch.arange(len(best), device=device)
                masks += list(m[rows, best].cpu().numpy())
                scores += s[rows, best].cpu().tolist()
        return masks, np.asarray(scores, dtype=float)


def depth_prompts(height: np.ndarray, pixel_size: float, min_height: float = 0.008,
                  min_area: float = 3e-4, split_solidity: float = 0.95,
                  max_points_per_region: int = 4, min_peak_radius: float = 0.012
                  ) -> tuple[np.ndarray, np.ndarray]:
    """SAM's prompts from the height render ``(rows, cols)`` (m above the table, NaN: no
    point), ``pixel_size`` m per pixel.

    Every 8-connected region above ``min_height`` of at least ``min_area`` m^2 gets a box
    (its bounding box, ``BOX_PAD_PX`` wider, clipped); a region whose solidity (area over
    its convex hull's) is under ``split_solidity`` also gets point prompts at up to
    ``max_points_per_region`` distance-transform peaks at least ``min_peak_radius`` inside
    it. Returns ``(boxes (B, 4), points (P, 2))`` as float pixel coordinates ``(x = col,
    y = row)``, boxes ``(x0, y0, x1, y1)``.
    """
    above = (np.nan_to_num(np.asarray(height, dtype=np.float32), nan=0.0) > min_height)
    n, labels, stats, _ = cv2.connectedComponentsWithStats(above.astype(np.uint8), 8)
    rows, cols = above.shape
    min_px = min_area / (pixel_size * pixel_size)
    radius_px = max(1.0, min_peak_radius / pixel_size)
    boxes, points = [], []
    for k in range(1, n):
        x, y, w, h, area = stats[k]
        if area < min_px:
            continue
        boxes.append([max(0, x - BOX_PAD_PX), max(0, y - BOX_PAD_PX),
                      min(cols - 1, x + w - 1 + BOX_PAD_PX), min(rows - 1, y + h - 1 + BOX_PAD_PX)])
        region = (labels[y:y + h, x:x + w] == k).astype(np.uint8)
        contours, _ = cv2.findContours(region, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_SIMPLE)
        hull = cv2.contourArea(cv2.convexHull(np.vstack(contours)))
        if hull <= 0 or area / hull >= split_solidity:
            continue
        for px, py in distance_peaks(region, radius_px, max_points_per_region):
            points.append([x + px, y + py])
    return (np.asarray(boxes, dtype=float).reshape(-1, 4),
            np.asarray(points, dtype=float).reshape(-1, 2))


def distance_peaks(region: np.ndarray, radius_px: float, most: int) -> list[tuple[int, int]]:
    """Up to ``most`` local maxima ``(x, y)`` of ``region``'s ``(h, w)`` distance transform
    that lie at least ``radius_px`` inside it, deepest first, each at least ``2 radius_px``
    from the deeper ones kept."""
    dist = cv2.distanceTransform(region, cv2.DIST_L2, 5)
    size = int(2 * radius_px) | 1
    local_max = (dist >= cv2.dilate(dist, np.ones((size, size), np.uint8))) & (dist >= radius_px)
    ys, xs = np.nonzero(local_max)
    order = np.argsort(-dist[ys, xs], kind="stable")
    kept: list[tuple[int, int]] = []
    for i in order:
        p = (int(xs[i]), int(ys[i]))
        if all((p[0] - q[0]) ** 2 + (p[1] - q[1]) ** 2 >= (2 * radius_px) ** 2 for q in kept):
            kept.append(p)
        if len(kept) == most:
            break
    return kept


def inpaint_empty(color: np.ndarray, valid: np.ndarray) -> np.ndarray:
    """``color`` ``(rows, cols, 3)`` uint8 with pixels that received no point
    (``valid`` False) filled by ``cv2.inpaint`` (Telea, 3 px), so shadows do not look like
    objects to SAM."""
    if valid.all():
        return np.ascontiguousarray(color)
    return cv2.inpaint(np.ascontiguousarray(color), (~valid).astype(np.uint8), 3,
                       cv2.INPAINT_TELEA)


def filter_masks(candidates: list[np.ndarray], height: np.ndarray, pixel_size: float,
                 min_height: float = 0.008, min_area: float = 3e-4,
                 max_area_fraction: float = 0.3, min_above_fraction: float = 0.6,
                 max_overlap: float = 0.3, border_px: int = 1) -> list[np.ndarray]:
    """Keep the candidate masks (best first) that look like objects on the table.

    A candidate is dropped when it covers more than ``max_area_fraction`` of the render,
    touches the border band of ``border_px`` pixels, has less than ``min_above_fraction``
    of its pixels with a height (NaN pixels, shadows and occlusions, are unknown, not
    table) higher than ``min_height`` above the table, or whose above-table part
    (largest component, holes filled) is smaller than ``min_area`` m^2 or overlaps masks
    kept before it by more than ``max_overlap`` of its area. Returns disjoint bool masks.
    """
    height = np.asarray(height, dtype=np.float32)
    above = np.nan_to_num(height, nan=0.0) > min_height
    known = np.isfinite(height)
    total = above.size
    border = np.zeros(above.shape, bool)
    if border_px > 0:
        border[:border_px] = border[-border_px:] = True
        border[:, :border_px] = border[:, -border_px:] = True
    px_area = pixel_size * pixel_size
    kept: list[np.ndarray] = []
    taken = np.zeros(above.shape, bool)
    for m in candidates:
        m = np.asarray(m, dtype=bool)
        n = int(m.sum())
        if n == 0 or n > max_area_fraction * total or (m & border).any():
            continue
        if (m & above).sum() < min_above_fraction * (m & known).sum():
            continue
        part = clean_mask(m & above) & above
        a = int(part.sum())
        if a * px_area < min_area or (part & taken).sum() > max_overlap * a:
            continue
        part &= ~taken
        kept.append(part)
        taken |= part
    return kept
