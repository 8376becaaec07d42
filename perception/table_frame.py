"""The table frame: the frame perception works in when a frame has no camera pose.

A frame from a camera that is not on a calibrated robot (``T_base_camera is None``) has
no base frame; the table plane defines one instead (``reference_frame = "table_plane"``
in the results):

- **z** is the table's normal, pointing up (towards the camera); the table top is z = 0;
- the **origin** is where the optical axis meets the table (the point under the image
  centre; when the axis runs within ``MIN_AXIS_ELEVATION_DEG`` of the table, the foot of
  the camera centre on the table instead);
- **x** is the camera's x axis (image right) projected onto the table, **y** = z x x
  (for an oblique camera: away from the camera, "into" the image).

Poses and polygons found in such a frame are in metres in this frame; two frames share
it only when the camera did not move between them.
"""
from __future__ import annotations

import numpy as np

from perception.table_plane import TablePlane

#: Below this elevation (degrees) of the optical axis over the table, the origin is the
#: foot of the camera centre rather than the axis' far-away intersection.
MIN_AXIS_ELEVATION_DEG = 5.0

#: ``reference_frame`` of results in the robot base frame and in the table frame.
ROBOT_BASE = "robot_base"
TABLE_PLANE = "table_plane"


def table_frame(plane_in_camera: TablePlane) -> np.ndarray:
    """``(4, 4)`` ``T_table_camera``: the camera pose in the table frame (module docstring).

    Args:
        plane_in_camera: the table plane in camera coordinates (OpenCV frame, m); its
            normal may point either way.
    """
    n = np.asarray(plane_in_camera.normal, dtype=float)
    offset = float(plane_in_camera.offset)
    # the camera centre (the camera-frame origin) must lie above the table
    if offset < 0:
        n, offset = -n, -offset
    foot = -offset * n                                  # camera centre projected on the plane
    axis = np.array([0.0, 0.0, 1.0])
    along = float(n @ axis)                             # < 0 when the camera looks down
    if -along > np.sin(np.radians(MIN_AXIS_ELEVATION_DEG)):
        origin = axis * (-offset / along)
    else:
        origin = foot
    x = np.array([1.0, 0.0, 0.0]) - n * n[0]
    if np.linalg.norm(x) < 1e-6:                        # camera x along the normal
        x = np.array([0.0, 1.0, 0.0]) - n * n[1]
    x /= np.linalg.norm(x)
    y = np.cross(n, x)
    T_camera_table = np.eye(4)
    T_camera_table[:3, :3] = np.stack([x, y, n], axis=1)
    T_camera_table[:3, 3] = origin
    return np.linalg.inv(T_camera_table)
