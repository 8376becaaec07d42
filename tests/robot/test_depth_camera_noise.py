"""The simulated D455's noise model: depth noise against distance, stereo shadows,
dropouts, the mount error, seeding, and its configuration."""
from __future__ import annotations

import numpy as np
import pytest

from app.config import load_config
from perception.frame import D455_848x480, Frame
from planning.errors import BadInputError
from robot.sim.depth_camera_noise import DepthCameraNoise, stereo_shadow

#: Relative tolerance on a measured noise level (about 100k pixels: sampling error < 1 %,
#: the correlation blur's normalisation is exact only away from the borders).
SIGMA_RTOL = 0.1


def flat_frame(depth_m: float, color=(120, 120, 120)) -> Frame:
    depth = np.full((D455_848x480.height, D455_848x480.width), depth_m, np.float32)
    colour = np.empty((*depth.shape, 3), np.uint8)
    colour[:] = color
    return Frame(color=colour, depth=depth, intrinsics=D455_848x480, T_base_camera=np.eye(4),
                 depth_scale=0.001, timestamp=0.0, source="sim", name="flat")


def test_depth_noise_grows_with_distance_squared():
    model = DepthCameraNoise(shadow=False, flying_share=0.0)
    measured = {}
    for z in (0.4, 0.8):
        noisy = model.apply(flat_frame(z), np.random.default_rng(1))
        inner = noisy.depth[40:-40, 40:-40]
        measured[z] = float((inner - z).std())
        assert measured[z] == pytest.approx(float(model.depth_sigma(np.float64(z), 426.0)),
                                            rel=SIGMA_RTOL)
    assert measured[0.8] / measured[0.4] == pytest.approx(4.0, rel=SIGMA_RTOL)


def test_the_stereo_shadow_lies_left_of_a_nearer_edge_and_is_as_wide_as_the_disparity_step():
    depth = np.full((60, 200), 0.5, np.float32)
    depth[20:40, 100:150] = 0.45  # a box top 5 cm above the table
    fb = 426.0 * 0.095
    shadow = stereo_shadow(depth, fb)
    row = np.flatnonzero(shadow[30])
    expected_width = fb * (1 / 0.45 - 1 / 0.5)  # 9.0 px
    assert abs(len(row) - expected_width) <= 1.0
    assert row.max() < 100 and row.min() >= 100 - int(np.ceil(expected_width)) - 1
    assert not shadow[:20].any() and not shadow[40:].any()  # rows without the box
    assert not shadow[30, 100:].any()  # the box top and the table right of it


def test_dark_and_shiny_pixels_lose_depth_at_their_rates():
    model = DepthCameraNoise(shadow=False, flying_share=0.0, color_sigma=0.0)
    rng = np.random.default_rng(2)
    dark = model.apply(flat_frame(0.5, color=(5, 5, 5)), rng)
    grey = model.apply(flat_frame(0.5), rng)
    shiny = model.apply(flat_frame(0.5, color=(255, 255, 255)), rng)
    assert (dark.depth == 0).mean() == pytest.approx(model.dark_dropout, abs=0.01)
    assert (shiny.depth == 0).mean() == pytest.approx(model.shiny_dropout, abs=0.01)
    assert (grey.depth == 0).mean() == 0.0


def test_the_ideal_camera_is_untouched_and_the_noise_is_seeded():
    frame = flat_frame(0.5)
    assert DepthCameraNoise(model="ideal").apply(frame, np.random.default_rng(0)) is frame
    model = DepthCameraNoise()
    a = model.apply(frame, np.random.default_rng(7))
    b = model.apply(frame, np.random.default_rng(7))
    c = model.apply(frame, np.random.default_rng(8))
    assert np.array_equal(a.depth, b.depth) and np.array_equal(a.color, b.color)
    assert not np.array_equal(a.depth, c.depth)
    assert np.array_equal(DepthCameraNoise(model="ideal").mount_error(np.random.default_rng(0)),
                          np.eye(4))


def test_the_simulated_camera_renders_from_the_mount_error_and_reports_the_nominal_pose():
    from planning.case_io import resolve_case
    from robot.sim.backend import SimRobot

    case = resolve_case("demo")
    model = DepthCameraNoise(extrinsic_rotation_deg=0.5, extrinsic_translation_m=0.005)
    with SimRobot(case, camera_noise=model, seed=3) as noisy, SimRobot(case, seed=3) as ideal:
        f_noisy, f_ideal = noisy.capture(), ideal.capture()
        assert np.allclose(f_noisy.T_base_camera, noisy.camera_pose())
        assert np.allclose(f_noisy.T_base_camera, f_ideal.T_base_camera)
        error = noisy.camera_mount_error
        assert 0.0 < np.linalg.norm(error[:3, 3]) < 0.05
        both = (f_noisy.depth > 0) & (f_ideal.depth > 0)
        assert both.mean() > 0.8
        # the table seen from a slightly different pose: depths differ by millimetres
        assert 0.0005 < float(np.median(np.abs(f_noisy.depth - f_ideal.depth)[both])) < 0.02
        assert np.array_equal(ideal.camera_mount_error, np.eye(4))


@pytest.mark.parametrize("text, field", [
    ("sim_camera:\n  model: kinect\n", "sim_camera.model"),
    ("sim_camera:\n  dark_dropout: 1.5\n", "sim_camera.dark_dropout"),
    ("sim_camera:\n  baseline_m: 0\n", "sim_camera.baseline_m"),
])
def test_bad_camera_settings_name_the_file_and_field(tmp_path, text, field):
    path = tmp_path / "cell.yaml"
    path.write_text(text)
    with pytest.raises(BadInputError) as err:
        load_config(path)
    assert field in str(err.value) and str(path) in str(err.value)


def test_camera_settings_load(tmp_path):
    path = tmp_path / "cell.yaml"
    path.write_text("sim_camera:\n  model: ideal\n  subpixel_px: 0.1\n")
    camera = load_config(path).sim_camera
    assert camera.ideal and camera.subpixel_px == 0.1
    assert load_config(None).sim_camera.model == "d455"
