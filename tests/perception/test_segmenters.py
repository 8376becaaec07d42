"""HeightSegmenter on synthetic renders: touching objects split, specks dropped."""
from __future__ import annotations

import cv2
import numpy as np

from perception.segmenters import HeightSegmenter, Segmenter, create_segmenter

PS = 0.002


def _canvas(rows=150, cols=200):
    h = np.zeros((rows, cols), np.float32)
    c = np.full((rows, cols, 3), 150, np.uint8)
    return h, c


def _iou(a, b):
    return (a & b).sum() / (a | b).sum()


def test_protocol_and_factory():
    assert isinstance(HeightSegmenter(), Segmenter)
    assert create_segmenter("height").name == "height"


def test_touching_objects_split_by_colour():
    h, c = _canvas()
    a = np.zeros(h.shape, bool)
    b = np.zeros(h.shape, bool)
    a[40:100, 30:90] = True                  # 12 x 12 cm box ...
    b[50:90, 90:160] = True                  # ... touching a 8 x 14 cm box, same height
    h[a | b] = 0.05
    c[a] = (200, 40, 40)
    c[b] = (40, 60, 200)
    masks = HeightSegmenter().segment(h, c, PS)
    assert len(masks) == 2
    best = sorted(masks, key=lambda m: -(m & a).sum())
    assert _iou(best[0], a) > 0.97 and _iou(best[1], b) > 0.97


def test_touching_objects_split_by_height_step():
    h, c = _canvas()
    a = np.zeros(h.shape, bool)
    b = np.zeros(h.shape, bool)
    a[40:100, 30:90] = True
    b[50:90, 90:160] = True
    h[a] = 0.05
    h[b] = 0.03                              # same colour, 2 cm lower
    c[a | b] = (90, 160, 90)
    masks = HeightSegmenter().segment(h, c, PS)
    assert len(masks) == 2
    assert max(_iou(m, a) for m in masks) > 0.95 and max(_iou(m, b) for m in masks) > 0.95


def test_watershed_splits_same_looking_square_and_disc():
    h, c = _canvas()
    a = np.zeros(h.shape, np.uint8)
    a[45:105, 30:90] = 1
    b = np.zeros(h.shape, np.uint8)
    cv2.circle(b, (119, 75), 30, 1, -1)
    union = (a | b).astype(bool)
    h[union] = 0.04
    c[union] = (200, 200, 60)
    assert len(HeightSegmenter().segment(h, c, PS)) == 1        # no edge to cut at
    masks = HeightSegmenter(watershed=True).segment(h, c, PS)
    assert len(masks) == 2
    assert max(_iou(m, a.astype(bool)) for m in masks) > 0.9


def test_specks_and_noise_are_dropped_masks_disjoint():
    rng = np.random.default_rng(0)
    h, c = _canvas()
    h += rng.normal(0, 0.002, h.shape).astype(np.float32)     # table noise below threshold
    h[10:13, 10:13] = 0.05                                     # a 6 mm speck
    h[60:100, 60:120] = 0.045 + rng.normal(0, 0.001, (40, 60)).astype(np.float32)
    c[60:100, 60:120] = (220, 120, 30)
    h[20:30, 150:160] = np.nan                                 # unknown pixels
    masks = HeightSegmenter().segment(h, c, PS)
    assert len(masks) == 1
    assert abs(masks[0].sum() - 2400) < 120
    assert masks[0].dtype == bool and masks[0].shape == h.shape
