"""Eye-in-hand calibration: the camera pose in the flange frame from arm poses and target
views, ``A X = X B``.

Inputs, per view ``i``: the flange pose ``G_i = T_base_flange`` the controller reports,
and the target's pose ``C_i = T_camera_target`` in that view's image
(:func:`calibration.charuco.detect_target`). The board is fixed in the base frame, so
``G_i X C_i`` is the same for every view, and ``X = T_flange_camera`` solves
``(G_j^-1 G_i) X = X (C_j C_i^-1)`` for every pair.

Solvers: OpenCV's ``calibrateHandEye`` (``method`` passed by keyword: positionally the
fifth argument is an output array and the call silently runs Tsai), when this OpenCV has
it (5.0.0.93 does not), else our Park-Martin least squares (:func:`park_martin`).

Views are filtered before solving: missing detections, too few corners and a high
reprojection RMS are rejected with their reason (one flipped PnP view ruins every
method). When the views carry their corners (:func:`calibration.charuco.detect_target`'s
do), the linear solution is refined by :func:`refine_by_reprojection`: the mount and the
board's one pose in the base frame that reproject every corner of every view best (the
board does not move between views, which no single view's PnP pose knows). The result
carries a check that needs no ground truth: the spread of the target's pose in the base
frame across the views used (``spread_mm``, ``spread_deg``).
"""
from __future__ import annotations

from dataclasses import dataclass, field

import cv2
import numpy as np
from scipy.spatial.transform import Rotation

from calibration.charuco import TargetView
from planning.arm.kinematics import pose_error as kinematic_pose_error
from planning.errors import RempError

#: Views with fewer corners or a larger reprojection RMS (pixels) are rejected.
MIN_VIEW_CORNERS = 8
MAX_VIEW_RMS_PX = 1.0
#: Views needed after filtering (rotation axes must not all be parallel).
MIN_VIEWS = 3
#: Pixel residual beyond which :func:`refine_by_reprojection`'s robust (Huber) loss
#: grows linearly, not quadratically.
REFINE_HUBER_PX = 1.0

_CV_METHODS = {"tsai": "CALIB_HAND_EYE_TSAI", "park": "CALIB_HAND_EYE_PARK",
               "horaud": "CALIB_HAND_EYE_HORAUD", "andreff": "CALIB_HAND_EYE_ANDREFF",
               "daniilidis": "CALIB_HAND_EYE_DANIILIDIS"}


class CalibrationError(RempError, ValueError):
    """Too few usable views, or degenerate motions (the CLI exits 1 on it)."""


@dataclass(frozen=True)
class HandEyeResult:
    """A solved calibration.

    Attributes:
        T_flange_camera: ``(4, 4)`` the camera pose in the flange frame (m).
        solver: ``"opencv-<method>"`` or ``"park-martin"``.
        used: indices of the views that entered the solve.
        rejected: ``[(index, reason)]`` of the views filtered out.
        T_base_target: ``(4, 4)`` the target pose in the base frame (mean over the views).
        spread_mm, spread_deg: largest deviation of one view's target-in-base pose from
            the mean (position mm, rotation degrees).
    """

    T_flange_camera: np.ndarray
    solver: str
    used: list[int]
    rejected: list[tuple[int, str]] = field(default_factory=list)
    T_base_target: np.ndarray = field(default_factory=lambda: np.eye(4))
    spread_mm: float = 0.0
    spread_deg: float = 0.0
    #: RMS (pixels) of every used corner reprojected through the refined mount and board
    #: pose; ``None`` when not refined
    reprojection_rms_px: float | None = None


def filter_views(views: list[TargetView | None]) -> tuple[list[int], list[tuple[int, str]]]:
    """Indices of usable views, and ``(index, reason)`` of the others."""
    used, rejected = [], []
    for i, v in enumerate(views):
        if v is None:
            rejected.append((i, "target not found"))
        elif v.corners < MIN_VIEW_CORNERS:
            rejected.append((i, f"{v.corners} corners < {MIN_VIEW_CORNERS}"))
        elif v.rms_px > MAX_VIEW_RMS_PX:
            rejected.append((i, f"reprojection RMS {v.rms_px:.2f} px > {MAX_VIEW_RMS_PX}"))
        else:
            used.append(i)
    return used, rejected


def solve_hand_eye(T_base_flange: list[np.ndarray], views: list[TargetView | None],
                   method: str = "park", use_opencv: bool = True,
                   refine: bool = True) -> HandEyeResult:
    """Calibrate from per-view flange poses ``(4, 4)`` and target views (module docstring).

    Args:
        T_base_flange: the flange pose of each view (base frame, m).
        views: the target's pose in each view's image, ``None`` where not found.
        method: one of ``tsai, park, horaud, andreff, daniilidis`` (OpenCV); the numpy
            fallback is Park-Martin whatever the method.
        use_opencv: False forces the numpy solver.
        refine: refine by reprojection (:func:`refine_by_reprojection`) when every used
            view carries its corners.

    Raises:
        CalibrationError: fewer than ``MIN_VIEWS`` usable views.
    """
    if len(T_base_flange) != len(views):
        raise CalibrationError(f"{len(T_base_flange)} arm poses for {len(views)} views")
    if method not in _CV_METHODS:
        raise CalibrationError(f"unknown method {method!r} (known: {', '.join(_CV_METHODS)})")
    used, rejected = filter_views(views)
    if len(used) < MIN_VIEWS:
        raise CalibrationError(f"{len(used)} usable views, at least {MIN_VIEWS} needed "
                               f"(rejected: {rejected})")
    G = [np.asarray(T_base_flange[i], dtype=float) for i in used]
    C = [views[i].T_camera_target for i in used]
    if use_opencv and hasattr(cv2, "calibrateHandEye"):
        R, t = cv2.calibrateHandEye([g[:3, :3] for g in G], [g[:3, 3] for g in G],
                                    [c[:3, :3] for c in C], [c[:3, 3] for c in C],
                                    method=getattr(cv2, _CV_METHODS[method]))
        X = np.eye(4)
        X[:3, :3], X[:3, 3] = R, np.asarray(t).ravel()
        solver = f"opencv-{method}"
    else:
        X = park_martin(G, C)
        solver = "park-martin"
    T_bt, mm, deg = target_spread(G, C, X)
    rms = None
    if refine and all(views[i].image_points is not None for i in used):
        X, T_bt, rms = refine_by_reprojection(G, [views[i] for i in used], X, T_bt)
        solver += "+reprojection"
        _, mm, deg = target_spread(G, C, X)
    return HandEyeResult(X, solver, used, rejected, T_bt, mm, deg, rms)


def _pose(params: np.ndarray) -> np.ndarray:
    T = np.eye(4)
    T[:3, :3] = Rotation.from_rotvec(params[:3]).as_matrix()
    T[:3, 3] = params[3:6]
    return T


def _params(T: np.ndarray) -> np.ndarray:
    return np.concatenate([Rotation.from_matrix(T[:3, :3]).as_rotvec(), T[:3, 3]])


def refine_by_reprojection(T_base_flange: list[np.ndarray], views: list[TargetView],
                           X0: np.ndarray, T_base_target0: np.ndarray
                           ) -> tuple[np.ndarray, np.ndarray, float]:
    """Refine ``X = T_flange_camera`` and the board pose ``T_base_target`` (both
    ``(4, 4)``, m) from a starting guess: least squares (Huber loss, ``REFINE_HUBER_PX``)
    of the pixel residuals of every view's corners projected through
    ``inv(X) @ inv(G_i) @ T_base_target`` with that view's intrinsics. Returns the
    refined ``X``, ``T_base_target`` and the RMS residual (pixels)."""
    from scipy.optimize import least_squares

    G_inv = [np.linalg.inv(g) for g in T_base_flange]

    def residuals(p: np.ndarray) -> np.ndarray:
        X_inv = np.linalg.inv(_pose(p[:6]))
        B = _pose(p[6:])
        out = []
        for g_inv, v in zip(G_inv, views):
            T = X_inv @ g_inv @ B
            rvec = cv2.Rodrigues(T[:3, :3])[0]
            projected, _ = cv2.projectPoints(v.object_points, rvec, T[:3, 3], v.camera_matrix,
                                             v.distortion)
            out.append((projected.reshape(-1, 2) - v.image_points).ravel())
        return np.concatenate(out)

    fit = least_squares(residuals, np.concatenate([_params(X0), _params(T_base_target0)]),
                        loss="huber", f_scale=REFINE_HUBER_PX, x_scale="jac")
    r = residuals(fit.x)
    return _pose(fit.x[:6]), _pose(fit.x[6:]), float(np.sqrt(np.mean(r.reshape(-1, 2) ** 2) * 2))


def park_martin(T_base_flange: list[np.ndarray], T_camera_target: list[np.ndarray]) -> np.ndarray:
    """``X = T_flange_camera`` by Park and Martin (1994): rotation from the log-maps of the
    motions between every pair of views, ``R = (M^T M)^(-1/2) M^T`` with ``M = sum beta alpha^T``, then
    the translation by linear least squares of ``(R_A - I) t = R t_B - t_A``.

    Raises:
        CalibrationError: the motions' rotation axes are (nearly) parallel.
    """
    A, B = [], []
    n = len(T_base_flange)
    for i in range(n):
        for j in range(i + 1, n):
            A.append(np.linalg.inv(T_base_flange[i]) @ T_base_flange[j])
            B.append(T_camera_target[i] @ np.linalg.inv(T_camera_target[j]))
    M = np.zeros((3, 3))
    for a, b in zip(A, B):
        M += np.outer(Rotation.from_matrix(b[:3, :3]).as_rotvec(), Rotation.from_matrix(a[:3, :3]).as_rotvec())
    w, V = np.linalg.eigh(M.T @ M)
    if w.min() < 1e-10 * max(w.max(), 1e-300):
        raise CalibrationError("the arm's rotations between views are (nearly) about "
                               "parallel axes; vary the wrist orientation")
    R = V @ np.diag(w ** -0.5) @ V.T @ M.T
    lhs = np.concatenate([a[:3, :3] - np.eye(3) for a in A])
    rhs = np.concatenate([R @ b[:3, 3] - a[:3, 3] for a, b in zip(A, B)])
    t = np.linalg.lstsq(lhs, rhs, rcond=None)[0]
    X = np.eye(4)
    X[:3, :3], X[:3, 3] = R, t
    return X


def target_spread(T_base_flange: list[np.ndarray], T_camera_target: list[np.ndarray],
                  X: np.ndarray) -> tuple[np.ndarray, float, float]:
    """The target's mean pose in the base frame over the views, and the largest deviation
    of one view from it (mm, degrees): small for a good calibration, no ground truth
    needed."""
    poses = [g @ X @ c for g, c in zip(T_base_flange, T_camera_target)]
    t = np.mean([p[:3, 3] for p in poses], axis=0)
    # mean rotation: the projection of the mean matrix onto SO(3)
    U, _, Vt = np.linalg.svd(np.mean([p[:3, :3] for p in poses], axis=0))
    R = U @ np.diag([1.0, 1.0, np.linalg.det(U @ Vt)]) @ Vt
    mean = np.eye(4)
    mean[:3, :3], mean[:3, 3] = R, t
    mm = max(float(np.linalg.norm(p[:3, 3] - t)) for p in poses) * 1000.0
    deg = max(float(np.degrees(Rotation.from_matrix(R.T @ p[:3, :3]).magnitude()))
              for p in poses)
    return mean, mm, deg


def pose_error(T_a: np.ndarray, T_b: np.ndarray) -> tuple[float, float]:
    """``(mm, degrees)`` between two poses (:func:`planning.arm.kinematics.pose_error` in
    calibration units)."""
    metres, radians = kinematic_pose_error(T_a, T_b)
    return metres * 1000.0, float(np.degrees(radians))


def perturb(T: np.ndarray, rng: np.random.Generator, sigma_mm: float,
            sigma_deg: float) -> np.ndarray:
    """``T`` with Gaussian noise of ``sigma_mm`` per axis and a random rotation of
    ``sigma_deg`` per axis (for simulated measurement noise)."""
    out = np.array(T, dtype=float)
    out[:3, :3] = out[:3, :3] @ Rotation.from_rotvec(np.radians(rng.normal(0.0, sigma_deg, 3))).as_matrix()
    out[:3, 3] += rng.normal(0.0, sigma_mm / 1000.0, 3)
    return out
