"""Depth image -> coloured point cloud in the robot base frame."""
from __future__ import annotations

import numpy as np

from perception.errors import PerceptionError
from perception.frame import Frame


def deproject(frame: Frame, stride: int = 1, max_depth: float = 3.0
              ) -> tuple[np.ndarray, np.ndarray]:
    """Back-project every valid depth pixel of ``frame`` into the base frame.

    Pinhole model (OpenCV camera frame): ``x = (u - cx) z / fx``, ``y = (v - cy) z / fy``
    with ``u`` the column and ``v`` the row of the pixel centre; then
    ``p_base = T_base_camera @ p_cam``.

    Args:
        frame: the RGB-D frame; depth in metres, 0 or non-finite = invalid.
        stride: use every ``stride``-th row and column (1 = all pixels).
        max_depth: depths beyond this (m) are treated as invalid.

    Returns:
        ``(points, colors)``: ``(N, 3)`` float32 base-frame coordinates in metres and
        ``(N, 3)`` uint8 RGB, one row per valid pixel, in row-major pixel order.

    Raises:
        PerceptionError: (field ``depth``) when no pixel has a valid depth.
    """
    k = frame.intrinsics
    depth = np.asarray(frame.depth, dtype=np.float32)[::stride, ::stride]
    color = np.asarray(frame.color)[::stride, ::stride]
    valid = np.isfinite(depth) & (depth > 0) & (depth <= max_depth)
    if not valid.any():
        raise PerceptionError("no valid depth pixel", source=frame.name, field="depth")
    T = np.asarray(frame.T_base_camera, dtype=np.float32)
    rays = _base_rays(k, stride, T[:3, :3])          # (h, w, 3): base-frame ray per unit z
    z = depth[valid]
    pts = rays[valid] * z[:, None] + T[:3, 3]
    return pts.astype(np.float32, copy=False), color[valid]


_RAY_CACHE: dict = {}


def _base_rays(k, stride: int, R: np.ndarray) -> np.ndarray:
    """``(h, w, 3)`` float32: ``R @ [(u - cx) / fx, (v - cy) / fy, 1]`` per pixel.

    The last few results are cached by (intrinsics, stride, R): a robot observes from the
    same pose again and again. Callers must not modify the returned array.
    """
    key = (k, stride, R.tobytes())
    hit = _RAY_CACHE.get(key)
    if hit is not None:
        return hit
    if len(_RAY_CACHE) >= 4:
        _RAY_CACHE.clear()
    u = np.arange(0, k.width, stride, dtype=np.float32)
    v = np.arange(0, k.height, stride, dtype=np.float32)
    xr = (u - np.float32(k.cx)) / np.float32(k.fx)
    yr = (v - np.float32(k.cy)) / np.float32(k.fy)
    # R @ [x, y, 1] = x R[:, 0] + y R[:, 1] + R[:, 2]
    rays = (xr[None, :, None] * R[:, 0] + yr[:, None, None] * R[:, 1] + R[:, 2]).astype(np.float32)
    rays.flags.writeable = False
    _RAY_CACHE[key] = rays
    return rays
