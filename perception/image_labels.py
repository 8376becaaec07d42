"""A perception result carried back to the camera image: one label per image pixel.

``labels[v, u] = k`` (``uint16``) when the point of image pixel ``(v, u)`` (row, column) is
a visible part of the ``k``-th object of the scene document (``objects`` first, then
``unmatched``, in that order; k from 1), and 0 for the table, the background and pixels
without depth. A pixel belongs to object ``k`` when its point falls in a heightmap cell of
``k``'s mask and stands at least ``min_height`` above the table plane (the table seen
through a mask's outline is not the object). The image is aligned with the frame's colour
image, so that it compares with a dataset's label image pixel for pixel, for every
segmenter alike.
"""
from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np

from perception.pipeline import SceneResult

#: Points lower than this above the table plane (m) are table, not object.
LABEL_MIN_HEIGHT = 0.004


def scene_objects(result: SceneResult) -> list:
    """The objects in label order: ``objects``, then ``unmatched`` (the scene JSON's order)."""
    return list(result.objects) + list(result.unmatched)


def image_labels(result: SceneResult, min_height: float = LABEL_MIN_HEIGHT) -> np.ndarray:
    """``(H, W)`` ``uint16`` labels of the frame's image (module docstring). The result must
    carry its view (:func:`perception.pipeline.perceive` sets it)."""
    view = result.view
    if view is None:
        raise ValueError("the scene result carries no view (perceive() sets it)")
    rows, cols = view.grid.shape
    owner = np.zeros((rows, cols), np.uint16)
    for k, obj in enumerate(scene_objects(result), start=1):
        owner[obj.mask & (owner == 0)] = k
    labels = np.zeros(view.valid.shape, np.uint16)
    candidates = view.valid & (np.nan_to_num(view.height, nan=-1.0) >= min_height)
    vs, us = np.nonzero(candidates)
    rc = np.rint(view.grid.world_to_pixel(view.points[vs, us, :2])).astype(int)
    inside = (rc[:, 0] >= 0) & (rc[:, 0] < rows) & (rc[:, 1] >= 0) & (rc[:, 1] < cols)
    vs, us, rc = vs[inside], us[inside], rc[inside]
    labels[vs, us] = owner[rc[:, 0], rc[:, 1]]
    return labels


def save_labels(labels: np.ndarray, path: str | Path) -> Path:
    """Write ``labels`` as a 16-bit single-channel PNG; the path."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    if not cv2.imwrite(str(path), labels.astype(np.uint16)):
        raise OSError(f"{path}: cannot write a PNG there")
    return path
