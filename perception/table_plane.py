"""Table plane from the point cloud: seeded RANSAC with open3d ``segment_plane``."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from perception.errors import NoTablePlaneError


@dataclass(frozen=True)
class TablePlane:
    """A plane ``normal . p + offset = 0`` in the base frame, ``normal`` a unit vector
    pointing up (positive base z component); heights above it are in metres.

    Attributes:
        normal: ``(3,)`` float64 unit normal.
        offset: metres.
        inlier_fraction: share of the fitted sample within the RANSAC threshold.
    """

    normal: np.ndarray
    offset: float
    inlier_fraction: float = 1.0

    def height_above(self, points: np.ndarray) -> np.ndarray:
        """Signed distances (m) of ``(N, 3)`` base-frame points above the plane, ``(N,)`` float32."""
        n = self.normal.astype(np.float32)
        return np.asarray(points, dtype=np.float32) @ n + np.float32(self.offset)

    @classmethod
    def horizontal(cls, z: float = 0.0) -> "TablePlane":
        """The plane ``z = z`` (the nominal table top)."""
        return cls(normal=np.array([0.0, 0.0, 1.0]), offset=-float(z))


def fit_table_plane(points: np.ndarray, distance_threshold: float = 0.004,
                    num_iterations: int = 300, sample_size: int = 20000, seed: int = 0,
                    min_inlier_fraction: float = 0.2, max_tilt_deg: float = 30.0,
                    source: str | None = None) -> TablePlane:
    """Fit the dominant, roughly horizontal plane of ``points`` ``(N, 3)`` (base frame, m).

    A seeded random sample of at most ``sample_size`` points goes to open3d's RANSAC
    (``segment_plane(distance_threshold, ransac_n=3, num_iterations)``); the plane is then
    refined by least squares on its inliers.

    Raises:
        NoTablePlaneError: fewer than 3 points, too few inliers, or a plane tilted more
            than ``max_tilt_deg`` from the base frame's xy-plane.
    """
    import open3d as o3d

    pts = np.asarray(points, dtype=np.float64)
    if pts.shape[0] < 3:
        raise NoTablePlaneError(f"only {pts.shape[0]} points", source=source, field="table_plane")
    rng = np.random.default_rng(seed)
    if pts.shape[0] > sample_size:
        pts = pts[rng.choice(pts.shape[0], size=sample_size, replace=False)]
    o3d.utility.random.seed(int(seed))
    cloud = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(pts))
    model, inliers = cloud.segment_plane(distance_threshold=distance_threshold, ransac_n=3,
                                         num_iterations=num_iterations)
    fraction = len(inliers) / pts.shape[0]
    if len(inliers) < 3 or fraction < min_inlier_fraction:
        raise NoTablePlaneError(f"no plane: best has {fraction:.0%} inliers "
                                f"(need {min_inlier_fraction:.0%})", source=source,
                                field="table_plane")
    # open3d's RANSAC runs multithreaded, so its inlier set varies slightly between runs
    # even when seeded; least-squares refits on the threshold inliers converge to the same
    # plane (reproducible to ~1e-9).
    inl = pts[np.asarray(inliers)]
    for _ in range(3):
        centre = inl.mean(axis=0)
        _, _, vt = np.linalg.svd(inl - centre, full_matrices=False)
        normal = vt[2]
        inl = pts[np.abs((pts - centre) @ normal) < distance_threshold]
    fraction = inl.shape[0] / pts.shape[0]
    if normal[2] < 0:
        normal = -normal
    tilt = np.degrees(np.arccos(np.clip(normal[2], -1.0, 1.0)))
    if tilt > max_tilt_deg:
        raise NoTablePlaneError(f"best plane is tilted {tilt:.0f} degrees from horizontal",
                                source=source, field="table_plane")
    return TablePlane(normal=normal, offset=float(-normal @ centre), inlier_fraction=float(fraction))
