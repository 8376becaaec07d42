"""SamSegmenter: the mask filters (no torch needed) and one end-to-end pass of a real SAM
model with random weights on a recorded frame (skipped without the ``sam`` extra)."""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from perception.segmenters import Segmenter, create_segmenter
from perception.segmenters.sam import SamSegmenter, filter_masks, inpaint_empty
from planning.errors import BadInputError

FRAMES_DIR = Path(__file__).resolve().parents[1] / "data" / "frames"
PS = 0.002


def _box(shape, r0, r1, c0, c1):
    m = np.zeros(shape, bool)
    m[r0:r1, c0:c1] = True
    return m


def test_filter_keeps_objects_drops_table_border_duplicates_and_flat_marks():
    h = np.zeros((100, 150), np.float32)
    h[20:50, 20:60] = 0.05                         # an object
    h[60:80, 140:150] = 0.05                       # an object cut by the border
    h[0:3, 0:3] = np.nan
    obj = _box(h.shape, 18, 52, 18, 62)            # SAM mask with a rim of table
    table = np.ones(h.shape, bool)                 # the whole table
    edge = _box(h.shape, 58, 82, 135, 150)         # touches the border
    dup = _box(h.shape, 22, 48, 22, 58)            # inside the first object
    flat = _box(h.shape, 60, 90, 20, 60)           # a printed mark: no height
    kept = filter_masks([obj, table, edge, dup, flat], h, PS)
    assert len(kept) == 1
    assert kept[0].sum() == 30 * 40 and kept[0][20:50, 20:60].all()


def test_inpaint_fills_only_empty_pixels():
    c = np.full((20, 20, 3), 100, np.uint8)
    c[5:8, 5:8] = 0
    valid = np.ones((20, 20), bool)
    valid[5:8, 5:8] = False
    out = inpaint_empty(c, valid)
    assert out[6, 6].min() > 80 and np.array_equal(out[valid], c[valid])


def test_factory_and_protocol():
    seg = create_segmenter("sam", checkpoint=None, model_type="vit_b")
    assert isinstance(seg, Segmenter) and seg.name == "sam"
    with pytest.raises(BadInputError, match="--segmenter"):
        create_segmenter("magic")


def test_bad_model_type_and_missing_checkpoint(tmp_path):
    with pytest.raises(BadInputError, match="model type"):
        SamSegmenter(model_type="vit_x")._load()
    pytest.importorskip("segment_anything")
    with pytest.raises(BadInputError) as info:
        SamSegmenter(checkpoint=str(tmp_path / "none.pth"))._load()
    assert "none.pth" in info.value.one_line() and "sam_checkpoint" in info.value.one_line()
    bad = tmp_path / "bad.pth"
    bad.write_bytes(b"not a checkpoint")
    with pytest.raises(BadInputError, match="not a vit_b checkpoint"):
        SamSegmenter(checkpoint=str(bad))._load()


@pytest.mark.slow
def test_sam_end_to_end_on_a_recorded_frame_random_weights():
    """One pass (~20 s on 2 cores): real vit_b with random weights, the whole pipeline."""
    pytest.importorskip("segment_anything")
    pytest.importorskip("torch")
    from perception.frame_io import load_frame, load_ground_truth
    from perception.pipeline import perceive
    from planning.case_io import load_case

    d = FRAMES_DIR / "touching"
    frame = load_frame(d)
    case = load_case(load_ground_truth(d).case)
    seg = SamSegmenter(points_per_side=4, pred_iou_thresh=0.0, stability_score_thresh=0.0)
    res = perceive(frame, case, segmenter=seg, strict=False)
    assert res.segmenter == "sam"
    hm = res.heightmap
    above = np.nan_to_num(hm.height, nan=0.0) > seg.min_height
    masks = [o.mask for o in res.objects + res.unmatched]
    for m in masks:                       # whatever random SAM found passed the filters
        assert m.dtype == bool and m.shape == hm.height.shape
        assert not (m & ~above).any() and m.sum() * PS * PS >= seg.min_area
    for i in range(len(masks)):
        for j in range(i):
            assert not (masks[i] & masks[j]).any()
    doc = json.loads(json.dumps(res.to_dict()))
    assert doc["format"] == "remp-scene/1" and doc["segmenter"] == "sam"
    assert len(doc["objects"]) + len(doc["missing"]) == case.n


def test_config_supplies_sam_settings():
    from perception.config import PerceptionConfig
    cfg = PerceptionConfig(sam_checkpoint="/ckpt/sam_vit_b.pth", sam_points_per_side=8)
    seg = create_segmenter("sam", config=cfg)
    assert (seg.checkpoint, seg.model_type, seg.points_per_side) == ("/ckpt/sam_vit_b.pth",
                                                                      "vit_b", 8)
    assert create_segmenter("sam", config=cfg, model_type="vit_l").model_type == "vit_l"
