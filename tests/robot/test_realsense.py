"""The RealSense camera source: framesets from a ``pyrealsense2.software_device`` through
the real align block, and (marked ``hardware``) a real device."""
from __future__ import annotations

import numpy as np
import pytest

rs = pytest.importorskip("pyrealsense2")

from planning.errors import BadInputError  # noqa: E402
from robot.interface import CameraSource  # noqa: E402
from robot.realsense import (CameraError, CameraSettings, RealSenseCamera,  # noqa: E402
                             check_distortion, frame_from_frameset, intrinsics_from_rs)

W, H = 64, 48
DEPTH_UNITS = 0.001


def _intrinsics(fx: float, model=None, coeffs=(0.0,) * 5) -> "rs.intrinsics":
    intr = rs.intrinsics()
    intr.width, intr.height, intr.fx, intr.fy, intr.ppx, intr.ppy = W, H, fx, fx, W / 2, H / 2
    intr.model = rs.distortion.none if model is None else model
    intr.coeffs = list(coeffs)
    return intr


def software_frameset(depth_raw: np.ndarray, color: np.ndarray, color_format, fx_color=40.0):
    """A depth + colour frameset from a software device (identity extrinsics)."""
    dev = rs.software_device()
    depth_sensor, color_sensor = dev.add_sensor("Depth"), dev.add_sensor("Color")
    profiles = []
    for sensor, kind, uid, bpp, fmt, fx in ((depth_sensor, rs.stream.depth, 0, 2, rs.format.z16, 40.0),
                                           (color_sensor, rs.stream.color, 1, 3, color_format,
                                            fx_color)):
        vs = rs.video_stream()
        vs.type, vs.index, vs.uid, vs.width, vs.height = kind, 0, uid, W, H
        vs.fps, vs.bpp, vs.fmt, vs.intrinsics = 30, bpp, fmt, _intrinsics(fx)
        profiles.append(sensor.add_video_stream(vs))
    depth_sensor.add_read_only_option(rs.option.depth_units, DEPTH_UNITS)
    ext = rs.extrinsics()
    ext.rotation, ext.translation = [1, 0, 0, 0, 1, 0, 0, 0, 1], [0, 0, 0]
    profiles[0].register_extrinsics_to(profiles[1], ext)
    dev.create_matcher(rs.matchers.default)
    sync = rs.syncer()
    for sensor, profile in zip((depth_sensor, color_sensor), profiles):
        sensor.open(profile)
        sensor.start(sync)
    # a few frame pairs: the syncer matches pairs by timestamp once both streams run
    for k in range(3):
        for sensor, profile, pixels, bpp in ((depth_sensor, profiles[0], depth_raw, 2),
                                             (color_sensor, profiles[1], color, 3)):
            f = rs.software_video_frame()
            f.pixels, f.bpp, f.stride = pixels, bpp, bpp * W
            f.timestamp, f.domain, f.frame_number = k * 33.0, rs.timestamp_domain.hardware_clock, k
            f.profile = profile.as_video_stream_profile()
            if sensor is depth_sensor:
                f.depth_units = DEPTH_UNITS
            sensor.on_video_frame(f)
    frames = sync.wait_for_frames(2000)
    while frames.size() < 2:
        frames = sync.wait_for_frames(2000)
    return frames, (dev, depth_sensor, color_sensor, sync)  # keep the device alive


def test_frameset_becomes_a_metric_rgb_frame():
    depth = np.full((H, W), 523, np.uint16)
    depth[:5] = 0  # no return
    color = np.zeros((H, W, 3), np.uint8)
    color[..., 0], color[..., 2] = 200, 30
    frames, keep = software_frameset(depth, color, rs.format.rgb8)
    T = np.eye(4)
    T[:3, 3] = (0.1, -0.5, 0.6)
    frame = frame_from_frameset(frames, rs.align(rs.stream.color), DEPTH_UNITS, T,
                                timestamp=12.0, name="frame_0003")
    assert frame.depth.dtype == np.float32 and frame.color.dtype == np.uint8
    assert frame.depth[10, 10] == pytest.approx(0.523) and np.all(frame.depth[:5] == 0)
    assert tuple(frame.color[20, 20]) == (200, 0, 30)
    assert (frame.intrinsics.width, frame.intrinsics.fx, frame.intrinsics.cx) == (W, 40.0, W / 2)
    np.testing.assert_array_equal(frame.T_base_camera, T)
    assert (frame.name, frame.timestamp, frame.source) == ("frame_0003", 12.0, "realsense")
    del keep


def test_bgr_colour_is_swapped_and_depth_is_aligned_to_colour():
    """Colour intrinsics differ from depth's: align resamples depth into the colour image,
    and the frame carries the colour intrinsics."""
    depth = np.full((H, W), 800, np.uint16)
    color = np.zeros((H, W, 3), np.uint8)
    color[..., 0] = 90  # blue in BGR
    frames, keep = software_frameset(depth, color, rs.format.bgr8, fx_color=30.0)
    frame = frame_from_frameset(frames, rs.align(rs.stream.color), DEPTH_UNITS, np.eye(4))
    assert tuple(frame.color[24, 32]) == (0, 0, 90)
    assert frame.intrinsics.fx == 30.0
    centre = frame.depth[H // 2 - 3:H // 2 + 3, W // 2 - 3:W // 2 + 3]
    assert np.allclose(centre, 0.8)
    del keep


def test_source_protocol_and_missing_device_error():
    cam = RealSenseCamera(serial="000000000000", timeout_ms=100)
    assert isinstance(cam, CameraSource)
    if len(rs.context().query_devices()) == 0:
        with pytest.raises(CameraError, match="cannot start the RealSense 000000000000"):
            cam.start()
    assert intrinsics_from_rs(_intrinsics(41.0)).fy == 41.0


@pytest.mark.hardware
def test_real_device_delivers_aligned_frames():
    cam = RealSenseCamera().start()
    try:
        frame = cam.capture(np.eye(4))
    finally:
        cam.close()
    assert frame.color.shape == (480, 848, 3) and frame.depth.shape == (480, 848)
    assert np.count_nonzero(frame.depth) > 0.5 * frame.depth.size


def test_a_non_zero_distortion_model_is_refused_unless_ignored_explicitly():
    distorted = _intrinsics(40.0, rs.distortion.inverse_brown_conrady, (-0.05, 0.06, 0.0, 0.0,
                                                                        -0.02))
    with pytest.raises(BadInputError, match="camera.distortion") as info:
        check_distortion(distorted)
    assert "inverse_brown_conrady" in info.value.one_line()
    check_distortion(distorted, "ignore")
    check_distortion(_intrinsics(40.0, rs.distortion.inverse_brown_conrady))  # all zero
    check_distortion(_intrinsics(40.0))


def test_camera_settings_reach_the_camera(tmp_path):
    from app.config import load_config

    p = tmp_path / "cell.yaml"
    p.write_text("camera: {serial: '0123', width: 640, height: 480, fps: 15, preset: "
                 "high_accuracy, warmup_frames: 10, settle_frames: 2, distortion: ignore}\n")
    cam = RealSenseCamera.from_settings(load_config(p).camera)
    assert (cam.serial, cam.width, cam.fps, cam.preset) == ("0123", 640, 15, "high_accuracy")
    assert (cam.warmup_frames, cam.settle_frames, cam.distortion) == (10, 2, "ignore")
    p.write_text("camera: {distortion: undistort}\n")
    with pytest.raises(BadInputError, match="camera.distortion"):
        load_config(p)
    assert CameraSettings().distortion == "refuse"
