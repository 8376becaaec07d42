"""Image-space labels of a perception result, and the segmentation measures on them."""
from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
import pytest

from app.cli import main
from perception.frame_io import load_frame, load_ground_truth
from perception.image_labels import LABEL_MIN_HEIGHT, image_labels, scene_objects
from perception.pipeline import perceive
from perception.segmentation_scores import score_labels
from planning.case_io import load_case

FRAMES_DIR = Path(__file__).resolve().parents[1] / "data" / "frames"


@pytest.fixture(scope="module")
def touching():
    d = FRAMES_DIR / "touching"
    frame = load_frame(d)
    return frame, perceive(frame, load_case(load_ground_truth(d).case), strict=False)


def test_labels_are_the_visible_pixels_of_each_object_in_scene_order(touching):
    frame, result = touching
    labels = image_labels(result)
    assert labels.dtype == np.uint16 and labels.shape == frame.depth.shape
    objects = scene_objects(result)
    assert sorted(int(k) for k in np.unique(labels) if k) == list(range(1, len(objects) + 1))
    view = result.view
    vs, us = np.nonzero(labels)
    assert (view.height[vs, us] >= LABEL_MIN_HEIGHT).all()       # no table pixel labelled
    rc = np.rint(view.grid.world_to_pixel(view.points[vs, us, :2])).astype(int)
    for k, obj in enumerate(objects, start=1):                    # each inside its own mask
        mine = labels[vs, us] == k
        assert obj.mask[rc[mine, 0], rc[mine, 1]].all()
        assert mine.sum() > 100                                   # and visible, not a speck


def test_scores_of_a_perfect_a_split_and_an_empty_prediction():
    true = np.zeros((40, 60), np.uint16)
    true[5:20, 5:25] = 1
    true[22:35, 30:55] = 2
    perfect = score_labels(true, true).prf()
    assert perfect == pytest.approx((1.0, 1.0, 1.0, 1.0, 1.0, 1.0))
    split = true.copy()
    split[5:20, 15:25] = 3                                        # object 1 cut in two
    p, r, f, *_ = score_labels(split, true).prf()
    assert p == pytest.approx((150 + 325) / (300 + 325))          # the spare half is wrong
    assert r == pytest.approx((150 + 325) / (300 + 325))
    scores = score_labels(split, true)
    assert scores.segmented == 1 and scores.objects == 2          # F(half) = 0.67 < 0.75
    assert score_labels(np.zeros_like(true), true).prf()[:3] == (0.0, 0.0, 0.0)


def test_perceive_writes_the_label_image(tmp_path, capsys):
    out = tmp_path / "labels.png"
    assert main(["perceive", str(FRAMES_DIR / "touching"), "--labels", str(out)]) == 0
    img = cv2.imread(str(out), cv2.IMREAD_UNCHANGED)
    assert img.dtype == np.uint16 and img.shape == (480, 848) and img.max() >= 5
