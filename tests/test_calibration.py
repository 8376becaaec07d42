"""Eye-in-hand calibration: the solvers on exact and noisy poses, and the whole chain on
images of the ChArUco board (exact pinhole renders, OpenCV detection, PnP, filtering)."""
from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from calibration.charuco import CharucoTarget, TargetView, detect_target, render_view
from calibration.hand_eye import CalibrationError, park_martin, perturb, pose_error, solve_hand_eye
from calibration.poses import board_on_table
from calibration.poses import camera_poses as calibration_poses
from calibration.poses import synthetic_views
from perception.frame import D455_848x480
from planning.arm.mounts import T_flange_camera

#: Noise-free poses are recovered to this (mm, degrees).
EXACT_TOL = (1e-6, 1e-6)
#: With 1 mm / 0.3 degree noise per axis on every target pose, 15 views: over 20 seeds the
#: error was 1.9 mm median, 3.5 mm worst, 0.21 / 0.46 degrees (both solvers); allowed:
NOISY_TOL = (4.5, 0.6)
#: From rendered images (sub-pixel corners, no noise): allowed error.
IMAGE_TOL = (2.0, 0.3)

BOARD = CharucoTarget()


#: Where the board lies (base frame, m).
BOARD_CENTRE = (0.0, -0.45)


def board_in_base() -> np.ndarray:
    return board_on_table(BOARD.size_m, BOARD_CENTRE)


def camera_poses(rng: np.random.Generator, n: int) -> list[np.ndarray]:
    return calibration_poses(np.array([*BOARD_CENTRE, 0.0]), rng, n)


def views_for(cams: list[np.ndarray]) -> tuple[list[np.ndarray], list[np.ndarray]]:
    """Flange poses and exact target poses of camera poses (true X: the sim's mount)."""
    return synthetic_views(cams, T_flange_camera(), board_in_base())


@pytest.mark.parametrize("use_opencv", [True, False])
def test_exact_poses_recover_the_mount(use_opencv):
    G, C = views_for(camera_poses(np.random.default_rng(0), 8))
    views = [TargetView(c, 24, 0.1) for c in C]
    result = solve_hand_eye(G, views, use_opencv=use_opencv)
    mm, deg = pose_error(result.T_flange_camera, T_flange_camera())
    assert mm < EXACT_TOL[0] and deg < EXACT_TOL[1]
    assert result.spread_mm < EXACT_TOL[0] and result.used == list(range(8))
    assert result.solver.startswith("opencv") == use_opencv


def test_noisy_target_poses_stay_within_a_millimetre_or_so():
    rng = np.random.default_rng(1)
    G, C = views_for(camera_poses(rng, 15))
    views = [TargetView(perturb(c, rng, 1.0, 0.3), 24, 0.3) for c in C]
    for use_opencv in (True, False):
        result = solve_hand_eye(G, views, use_opencv=use_opencv)
        mm, deg = pose_error(result.T_flange_camera, T_flange_camera())
        assert mm < NOISY_TOL[0] and deg < NOISY_TOL[1], (use_opencv, mm, deg)
        assert result.spread_mm > 0.5  # the noise shows in the ground-truth-free check


def test_views_are_filtered_with_reasons():
    G, C = views_for(camera_poses(np.random.default_rng(2), 6))
    views = [TargetView(c, 24, 0.2) for c in C]
    views[1] = None
    views[2] = TargetView(C[2], 5, 0.2)
    views[3] = TargetView(np.eye(4), 24, 3.5)  # a wrong pose with a high RMS
    result = solve_hand_eye(G, views)
    assert result.used == [0, 4, 5]
    assert [i for i, _ in result.rejected] == [1, 2, 3]
    assert "not found" in result.rejected[0][1] and "RMS" in result.rejected[2][1]
    with pytest.raises(CalibrationError, match="usable views"):
        solve_hand_eye(G[:4], views[:4])


def test_parallel_rotation_axes_are_refused():
    """Motions that all turn about the same axis cannot fix the mount's rotation."""
    base = camera_poses(np.random.default_rng(3), 1)[0]
    cams = []
    for angle in (0.0, 0.3, 0.6, 0.9):
        T = base.copy()
        T[:3, :3] = base[:3, :3] @ Rotation.from_rotvec([0.0, 0.0, angle]).as_matrix()
        cams.append(T)
    G, C = views_for(cams)
    with pytest.raises(CalibrationError, match="parallel"):
        park_martin(G, C)


def test_detected_board_pose_matches_the_rendered_one():
    T = camera_poses(np.random.default_rng(4), 1)[0]
    C = np.linalg.inv(T) @ board_in_base()
    view = detect_target(render_view(BOARD, C, D455_848x480), D455_848x480, BOARD)
    assert view is not None and view.corners == 24 and view.rms_px < 0.5
    mm, deg = pose_error(view.T_camera_target, C)
    assert mm < IMAGE_TOL[0] and deg < IMAGE_TOL[1]
    blank = np.full((D455_848x480.height, D455_848x480.width), 128, np.uint8)
    assert detect_target(blank, D455_848x480, BOARD) is None


def test_calibration_from_images_end_to_end():
    rng = np.random.default_rng(5)
    cams = camera_poses(rng, 12)
    G, C = views_for(cams)
    images = [render_view(BOARD, c, D455_848x480) for c in C]
    images[7] = np.full_like(images[7], 128)  # the board out of view in one of them
    views = [detect_target(im, D455_848x480, BOARD) for im in images]
    result = solve_hand_eye(G, views)
    assert result.rejected == [(7, "target not found")]
    mm, deg = pose_error(result.T_flange_camera, T_flange_camera())
    assert mm < IMAGE_TOL[0] and deg < IMAGE_TOL[1], (mm, deg)
    assert result.spread_mm < IMAGE_TOL[0]
    mm_b, _ = pose_error(result.T_base_target, board_in_base())
    assert mm_b < IMAGE_TOL[0]


@pytest.mark.parametrize("doc, field", [
    ({"format": "remp-plan/1"}, "format"),
    ({"format": "remp-calibration/1", "T_flange_camera": [[1, 0, 0], [0, 1, 0]]},
     "T_flange_camera"),
    ({"format": "remp-calibration/1",
      "T_flange_camera": [[2, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]]},
     "T_flange_camera"),
    ({"format": "remp-calibration/1", "T_flange_camera": "identity"}, "T_flange_camera"),
])
def test_bad_calibration_files_name_the_field(tmp_path, doc, field):
    import yaml

    from calibration.procedure import load_mount
    from planning.errors import BadInputError

    path = tmp_path / "bad.yaml"
    path.write_text(yaml.safe_dump(doc))
    with pytest.raises(BadInputError) as info:
        load_mount(path)
    assert "bad.yaml" in info.value.one_line() and f"field '{field}'" in info.value.one_line()
