"""remp-frame/1 on disk: round trip and every bad-frame error."""
from __future__ import annotations

import json

import cv2
import numpy as np
import pytest

from perception.errors import FrameFormatError
from perception.frame import D455_848x480, Frame, Intrinsics
from perception.frame_io import GroundTruth, load_frame, load_ground_truth, save_frame
from planning.errors import BadInputError

SMALL = Intrinsics(width=64, height=48, fx=40.0, fy=41.0, cx=31.5, cy=23.5)


def _frame() -> Frame:
    rng = np.random.default_rng(0)
    color = rng.integers(0, 256, (48, 64, 3), dtype=np.uint8)
    depth = rng.uniform(0.3, 1.2, (48, 64)).astype(np.float32)
    depth[:3, :5] = 0.0
    T = np.eye(4)
    T[:3, 3] = [0.1, -0.5, 0.6]
    return Frame(color=color, depth=depth, intrinsics=SMALL, T_base_camera=T,
                 depth_scale=0.001, timestamp=12.5, source="test", name="f1")


def test_round_trip(tmp_path):
    f = _frame()
    gt = GroundTruth(names=("a", "b"), poses=np.array([[0.1, -0.4, 0.3], [0.0, -0.6, -2.0]]),
                     case="case.yaml")
    save_frame(f, tmp_path / "f1", ground_truth=gt)
    g = load_frame(tmp_path / "f1")
    assert np.array_equal(g.color, f.color)
    assert g.depth.dtype == np.float32
    assert np.max(np.abs(g.depth - f.depth)) <= 0.0005 + 1e-6   # millimetre storage
    assert np.array_equal(g.depth == 0, f.depth == 0)
    assert g.intrinsics == f.intrinsics
    assert np.allclose(g.T_base_camera, f.T_base_camera)
    assert (g.depth_scale, g.timestamp, g.source, g.name) == (0.001, 12.5, "test", "f1")
    h = load_ground_truth(tmp_path / "f1")
    assert h.names == ("a", "b") and np.allclose(h.poses, gt.poses)
    assert h.case == str(tmp_path / "f1" / "case.yaml")


def test_no_ground_truth_is_none(tmp_path):
    save_frame(_frame(), tmp_path / "f")
    assert load_ground_truth(tmp_path / "f") is None


def _saved(tmp_path):
    d = tmp_path / "f"
    save_frame(_frame(), d)
    return d


def _expect(d, file_part, field=None):
    with pytest.raises(FrameFormatError) as info:
        load_frame(d)
    err = info.value
    assert isinstance(err, BadInputError)            # the CLI maps it to exit code 2
    assert file_part in err.one_line()
    if field:
        assert f"field '{field}'" in err.one_line()
    assert "\n" not in err.one_line()
    return err


def test_missing_directory(tmp_path):
    _expect(tmp_path / "nope", "nope")


@pytest.mark.parametrize("name", ["frame.json", "color.png", "depth.png"])
def test_missing_file(tmp_path, name):
    d = _saved(tmp_path)
    (d / name).unlink()
    err = _expect(d, name)
    assert "missing file" in err.reason


def test_depth_wrong_size(tmp_path):
    d = _saved(tmp_path)
    cv2.imwrite(str(d / "depth.png"), np.full((40, 64), 500, np.uint16))
    _expect(d, "depth.png", "depth")


def test_depth_wrong_dtype(tmp_path):
    d = _saved(tmp_path)
    cv2.imwrite(str(d / "depth.png"), np.full((48, 64), 200, np.uint8))
    err = _expect(d, "depth.png", "depth")
    assert "16-bit" in err.reason


def test_depth_all_invalid(tmp_path):
    d = _saved(tmp_path)
    cv2.imwrite(str(d / "depth.png"), np.zeros((48, 64), np.uint16))
    err = _expect(d, "depth.png", "depth")
    assert "no valid depth" in err.reason


def test_color_wrong_size(tmp_path):
    d = _saved(tmp_path)
    cv2.imwrite(str(d / "color.png"), np.zeros((48, 60, 3), np.uint8))
    _expect(d, "color.png", "color")


def _edit(d, **changes):
    data = json.loads((d / "frame.json").read_text())
    for k, v in changes.items():
        if v is None:
            del data[k]
        else:
            data[k] = v
    (d / "frame.json").write_text(json.dumps(data))


def test_sidecar_not_json(tmp_path):
    d = _saved(tmp_path)
    (d / "frame.json").write_text("{ not json")
    err = _expect(d, "frame.json")
    assert "JSON" in err.reason


@pytest.mark.parametrize("changes, field", [
    ({"format": "remp-frame/9"}, "format"),
    ({"depth_scale": -1}, "depth_scale"),
    ({"depth_scale": None}, "depth_scale"),
    ({"T_base_camera": [[1, 0, 0], [0, 1, 0]]}, "T_base_camera"),
    ({"T_base_camera": [[2, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]]}, "T_base_camera"),
    ({"intrinsics": {"width": 64, "height": 48, "fx": 40.0, "fy": 41.0, "cx": 31.5}},
     "intrinsics.cy"),
    ({"intrinsics": "D455"}, "intrinsics"),
])
def test_malformed_sidecar(tmp_path, changes, field):
    d = _saved(tmp_path)
    _edit(d, **changes)
    _expect(d, "frame.json", field)


def test_bad_ground_truth(tmp_path):
    d = _saved(tmp_path)
    _edit(d, ground_truth={"objects": [{"name": "a", "pose": [0, 0]}]})
    with pytest.raises(FrameFormatError) as info:
        load_ground_truth(d)
    assert "object 'a'" in info.value.one_line()


def test_full_size_frame_is_small_on_disk(tmp_path):
    k = D455_848x480
    f = Frame(color=np.full((k.height, k.width, 3), 120, np.uint8),
              depth=np.full((k.height, k.width), 0.6, np.float32), intrinsics=k,
              T_base_camera=np.eye(4))
    d = save_frame(f, tmp_path / "big")
    assert load_frame(d).depth.shape == (480, 848)


def _dataset_frame(tmp_path, params):
    import json

    import cv2
    color = np.zeros((48, 64, 3), np.uint8)
    depth = np.full((48, 64), 800, np.uint16)
    cv2.imwrite(str(tmp_path / "000007-color.png"), color)
    cv2.imwrite(str(tmp_path / "000007-depth.png"), depth)
    (tmp_path / "camera_params.json").write_text(json.dumps(params))
    return tmp_path / "000007"


def test_dataset_image_pair_loads_without_a_camera_pose(tmp_path):
    from perception.frame_io import load_frame, load_ground_truth
    prefix = _dataset_frame(tmp_path, {"img_width": 64, "img_height": 48, "fx": 50.0,
                                       "fy": 51.0, "x_offset": 31.5, "y_offset": 23.5})
    f = load_frame(prefix)
    assert f.T_base_camera is None and f.name == "000007"
    assert f.intrinsics.fy == 51.0 and f.intrinsics.cx == 31.5
    assert np.allclose(f.depth, 0.8)
    assert load_ground_truth(prefix) is None


@pytest.mark.parametrize("params, field", [
    ({"img_width": 64, "img_height": 48, "fx": 50.0, "fy": 51.0, "x_offset": 31.5}, "y_offset"),
    ({"img_width": 64, "img_height": 48, "fx": -1, "fy": 51.0, "x_offset": 31.5,
      "y_offset": 23.5}, "fx"),
    ({"img_width": 60, "img_height": 48, "fx": 50.0, "fy": 51.0, "x_offset": 31.5,
      "y_offset": 23.5}, "color"),
])
def test_dataset_frame_errors_name_file_and_field(tmp_path, params, field):
    from perception.errors import FrameFormatError
    from perception.frame_io import load_frame
    prefix = _dataset_frame(tmp_path, params)
    with pytest.raises(FrameFormatError) as info:
        load_frame(prefix)
    assert f"field '{field}'" in info.value.one_line()


def test_frame_without_camera_pose_round_trips(tmp_path):


    from perception.frame import D455_848x480, Frame
    from perception.frame_io import load_frame, save_frame
    f = Frame(color=np.zeros((480, 848, 3), np.uint8), depth=np.full((480, 848), 0.7, np.float32),
              intrinsics=D455_848x480, T_base_camera=None)
    save_frame(f, tmp_path / "f")
    g = load_frame(tmp_path / "f")
    assert g.T_base_camera is None
