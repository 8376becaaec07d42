"""Depth image -> coloured point cloud in the robot base frame."""
from __future__ import annotations

import cv2
import numpy as np

from perception.errors import PerceptionError
from perception.frame import Frame


def flying_pixels(depth: np.ndarray, min_jump: float = 0.01, margin: float = 0.2,
                  min_gap: float = 0.005) -> np.ndarray:
    """Pixels that hang between the two sides of a depth edge ("flying pixels").

    A pixel whose 3x3 neighbourhood spans more than ``min_jump`` metres of depth and whose
    own depth is farther than ``margin`` of that span (and at least ``min_gap``) from both the
    nearest and the farthest neighbour: real edge pixels belong to one side or the other.
    ``min_gap`` (m) keeps ordinary depth noise (about 1-2 mm at 0.5 m) from flagging real
    edge pixels. Invalid (0) pixels are ignored as neighbours. Returns ``(H, W)`` bool.
    """
    d = np.asarray(depth, dtype=np.float32)
    valid = np.isfinite(d) & (d > 0)
    k = np.ones((3, 3), np.uint8)
    hi = cv2.dilate(np.where(valid, d, 0.0).astype(np.float32), k)
    lo = cv2.erode(np.where(valid, d, np.inf).astype(np.float32), k)
    span = hi - lo
    gap = np.maximum(margin * span, min_gap)
    return valid & (span > min_jump) & (d - lo > gap) & (hi - d > gap)


def valid_depth(frame: Frame, max_depth: float = 3.0,
                flying_jump: float | None = 0.01) -> np.ndarray:
    """``(H, W)`` bool: pixels with a finite depth in ``(0, max_depth]`` that are not
    :func:`flying_pixels` (at depth edges of more than ``flying_jump`` m; ``None`` keeps
    them)."""
    depth = np.asarray(frame.depth, dtype=np.float32)
    valid = np.isfinite(depth) & (depth > 0) & (depth <= max_depth)
    if flying_jump is not None:
        valid &= ~flying_pixels(depth, min_jump=flying_jump)
    return valid


def deproject_image(frame: Frame, T_out_camera: np.ndarray, valid: np.ndarray) -> np.ndarray:
    """``(H, W, 3)`` float32 point of every pixel in the frame ``T_out_camera`` maps the
    camera into (``(4, 4)``; e.g. ``T_base_camera``), NaN where ``valid`` is False.

    Pinhole model (OpenCV camera frame): ``x = (u - cx) z / fx``, ``y = (v - cy) z / fy``
    with ``u`` the column and ``v`` the row of the pixel centre; then
    ``p_out = T_out_camera @ p_cam``.
    """
    T = np.asarray(T_out_camera, dtype=np.float32)
    rays = _base_rays(frame.intrinsics, 1, T[:3, :3])
    z = np.where(valid, np.asarray(frame.depth, dtype=np.float32), np.nan)
    return rays * z[..., None] + T[:3, 3]


def deproject(frame: Frame, stride: int = 1, max_depth: float = 3.0,
              flying_jump: float | None = 0.01,
              T_out_camera: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Back-project every valid depth pixel of ``frame`` into the base frame.

    Pinhole model as in :func:`deproject_image`; ``p_base = T_base_camera @ p_cam``.

    Args:
        frame: the RGB-D frame; depth in metres, 0 or non-finite = invalid.
        stride: use every ``stride``-th row and column (1 = all pixels).
        max_depth: depths beyond this (m) are treated as invalid.
        flying_jump: drop :func:`flying_pixels` at depth edges of more than this (m);
            ``None`` keeps them.
        T_out_camera: ``(4, 4)`` the frame to express the points in instead of
            ``frame.T_base_camera`` (required when that is ``None``; the identity gives
            camera coordinates).

    Returns:
        ``(points, colors)``: ``(N, 3)`` float32 coordinates in metres and
        ``(N, 3)`` uint8 RGB, one row per valid pixel, in row-major pixel order.

    Raises:
        PerceptionError: (field ``depth``) when no pixel has a valid depth.
    """
    k = frame.intrinsics
    depth = np.asarray(frame.depth, dtype=np.float32)[::stride, ::stride]
    color = np.asarray(frame.color)[::stride, ::stride]
    valid = np.isfinite(depth) & (depth > 0) & (depth <= max_depth)
    if flying_jump is not None:
        valid &= ~flying_pixels(depth, min_jump=flying_jump)
    if not valid.any():
        raise PerceptionError("no valid depth pixel", source=frame.name, field="depth")
    T = np.asarray(frame.T_base_camera if T_out_camera is None else T_out_camera,
                   dtype=np.float32)
    rays = _base_rays(k, stride, T[:3, :3])          # (h, w, 3): ray per unit z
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
