"""Camera poses for a calibration run: directions on a cap above the target, aimed at its
centre, yawed all round, so that the motions between views turn about axes far from
parallel (which the hand-eye solve needs; views that differ only by yaw leave the
translation unobservable).

The arm reaches a camera pose ``T_base_camera`` with the flange at
``T_base_camera @ inv(T_flange_camera)`` (nominal mount until calibrated).
"""
from __future__ import annotations

import numpy as np

#: Default cap: polar angle from the vertical (degrees) and distance to the target (m).
POLAR_DEG = (10.0, 30.0)
DISTANCE_M = (0.40, 0.55)


def camera_poses(target_centre: np.ndarray, rng: np.random.Generator, n: int,
                 polar_deg: tuple[float, float] = POLAR_DEG,
                 distance_m: tuple[float, float] = DISTANCE_M) -> list[np.ndarray]:
    """``n`` camera poses ``(4, 4)`` (OpenCV camera frame, base frame, m) looking at
    ``target_centre`` ``(3,)`` from above: polar angle and distance uniform in the given
    ranges, azimuth and the yaw about the optical axis uniform all round."""
    centre = np.asarray(target_centre, dtype=float)
    poses = []
    for _ in range(n):
        polar = np.radians(rng.uniform(*polar_deg))
        azimuth = rng.uniform(-np.pi, np.pi)
        direction = np.array([np.sin(polar) * np.cos(azimuth),
                              np.sin(polar) * np.sin(azimuth), np.cos(polar)])
        T = np.eye(4)
        T[:3, 3] = centre + rng.uniform(*distance_m) * direction
        z = -direction  # the optical axis looks at the centre
        yaw = rng.uniform(-np.pi, np.pi)
        x = np.array([np.cos(yaw), np.sin(yaw), 0.0])
        x -= z * (x @ z)
        x /= np.linalg.norm(x)
        T[:3, :3] = np.column_stack([x, np.cross(z, x), z])
        poses.append(T)
    return poses


def board_on_table(size_m: tuple[float, float], centre_xy: tuple[float, float],
                   table_z: float = 0.0) -> np.ndarray:
    """``(4, 4)`` pose of a board of ``size_m`` (width, height) lying face up on the table,
    centred at ``centre_xy`` (base frame): its x along base x, its z axis pointing down
    (OpenCV's board convention seen from above)."""
    T = np.eye(4)
    T[:3, :3] = np.diag([1.0, -1.0, -1.0])
    w, h = size_m
    T[:3, 3] = (centre_xy[0] - w / 2, centre_xy[1] + h / 2, table_z)
    return T


def synthetic_views(camera_poses_: list[np.ndarray], T_flange_camera: np.ndarray,
                    T_base_target: np.ndarray) -> tuple[list[np.ndarray], list[np.ndarray]]:
    """The flange poses and exact target poses ``T_camera_target`` of camera poses for a
    known mount and board pose: the ground truth of tests and accuracy benchmarks."""
    flanges = [T @ np.linalg.inv(T_flange_camera) for T in camera_poses_]
    targets = [np.linalg.inv(T) @ T_base_target for T in camera_poses_]
    return flanges, targets
