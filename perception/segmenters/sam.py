"""Segment-anything on the orthographic colour render (optional extra ``sam``).

No package ships SAM weights: give a local checkpoint (``checkpoint``, e.g.
``sam_vit_b_01ec64.pth``), loaded on the CPU (``torch.load(..., map_location="cpu")``).
Without a checkpoint the model has random weights, which only exercises the plumbing.
``torch``/``segment_anything`` are imported on first use, never at module import.
"""
from __future__ import annotations

import pickle
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import cv2
import numpy as np

from perception.segmenters.base import clean_mask
from planning.errors import BadInputError

MODEL_TYPES = ("vit_b", "vit_l", "vit_h")


@dataclass
class SamSegmenter:
    """SAM's automatic mask generator, its masks restricted to pixels above the table.

    Attributes:
        checkpoint: path of a segment-anything checkpoint, or ``None`` (random weights).
        model_type: registry key of ``segment_anything.sam_model_registry``.
        points_per_side: prompt grid of ``SamAutomaticMaskGenerator``.
        pred_iou_thresh, stability_score_thresh: SAM's own mask filters.
        min_height: metres above the table for a pixel to count as object.
        min_area: smallest kept mask (m^2, its above-table part).
        max_area_fraction: masks covering more of the render than this are dropped (table).
        min_above_fraction: share of a mask's pixels that must be above the table.
        max_overlap: a mask overlapping already kept masks by more than this share of its
            own area is dropped (duplicates, parts of kept objects).
        border_px: masks within this many pixels of the render's border are dropped.
    """

    checkpoint: str | None = None
    model_type: str = "vit_b"
    points_per_side: int = 16
    pred_iou_thresh: float = 0.80
    stability_score_thresh: float = 0.90
    min_height: float = 0.008
    min_area: float = 3e-4
    max_area_fraction: float = 0.3
    min_above_fraction: float = 0.6
    max_overlap: float = 0.3
    border_px: int = 1
    name: str = "sam"
    _generator: Any = field(default=None, init=False, repr=False)

    def _load(self):
        if self._generator is not None:
            return self._generator
        if self.model_type not in MODEL_TYPES:
            raise BadInputError(f"unknown SAM model type {self.model_type!r}; choose one of "
                                f"{', '.join(MODEL_TYPES)}", field="sam_model_type")
        try:
            import torch
            from segment_anything import SamAutomaticMaskGenerator, sam_model_registry
        except ImportError as exc:
            raise BadInputError(f"segment-anything is not installed ({exc.name}); install "
                                "the extra: pip install 'remp-app[sam]'",
                                field="--segmenter") from exc
        model = sam_model_registry[self.model_type](checkpoint=None)
        if self.checkpoint is not None:
            path = Path(self.checkpoint)
            if not path.is_file():
                raise BadInputError("no such checkpoint file", source=str(path),
                                    field="sam_checkpoint")
            try:
                state = torch.load(str(path), map_location="cpu", weights_only=True)
                model.load_state_dict(state)
            except (RuntimeError, OSError, ValueError, EOFError, pickle.UnpicklingError) as exc:
                raise BadInputError(f"not a {self.model_type} checkpoint ({exc})".splitlines()[0],
                                    source=str(path), field="sam_checkpoint") from exc
        model.eval()
        self._generator = SamAutomaticMaskGenerator(
            model, points_per_side=self.points_per_side, pred_iou_thresh=self.pred_iou_thresh,
            stability_score_thresh=self.stability_score_thresh, output_mode="binary_mask")
        return self._generator

    def segment(self, height: np.ndarray, color: np.ndarray, pixel_size: float
                ) -> list[np.ndarray]:
        """See :class:`perception.segmenters.base.Segmenter`."""
        import torch

        image = inpaint_empty(color, np.isfinite(height))
        with torch.no_grad():
            records = self._load().generate(image)
        records.sort(key=lambda r: -float(r["predicted_iou"]) * float(r["stability_score"]))
        return filter_masks([r["segmentation"] for r in records], height, pixel_size,
                            min_height=self.min_height, min_area=self.min_area,
                            max_area_fraction=self.max_area_fraction,
                            min_above_fraction=self.min_above_fraction,
                            max_overlap=self.max_overlap, border_px=self.border_px)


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
    of its pixels higher than ``min_height`` above the table, or whose above-table part
    (largest component, holes filled) is smaller than ``min_area`` m^2 or overlaps masks
    kept before it by more than ``max_overlap`` of its area. Returns disjoint bool masks.
    """
    above = np.nan_to_num(np.asarray(height, dtype=np.float32), nan=0.0) > min_height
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
        if (m & above).sum() < min_above_fraction * n:
            continue
        part = clean_mask(m & above) & above
        a = int(part.sum())
        if a * px_area < min_area or (part & taken).sum() > max_overlap * a:
            continue
        part &= ~taken
        kept.append(part)
        taken |= part
    return kept
