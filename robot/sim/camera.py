"""The wrist RGB-D camera (RealSense D455-like) rendered with PyBullet's TinyRenderer.

Frames: the camera frame follows the OpenCV convention of :mod:`perception.frame`
(x right, y down, z forward along the optical axis, metres). The camera is mounted on the
flange by a mount (``T_flange_camera``, ``(4, 4)``): the nominal one of
:func:`planning.arm.mounts.T_flange_camera` or a calibrated one the application passes in.
OpenGL's camera looks down its -z with y up; the
conversion is ``T_camera_gl = diag(1, -1, -1)``.

Depth: PyBullet returns the OpenGL depth buffer ``b`` in [0, 1]; metric depth along the
optical axis is ``z = far * near / (far - (far - near) * b)``; background (``b`` at the
far plane) is stored as 0 (invalid), like a RealSense.
"""
from __future__ import annotations

import numpy as np

from perception.frame import D455_848x480, Frame, Intrinsics

#: Clipping planes (m) of the renderer.
NEAR_M = 0.02
FAR_M = 3.0
#: Depth-buffer values at or above this count as background (no return, depth 0).
FAR_BUFFER_EPS = 1e-7


def projection_matrix(intr: Intrinsics, near: float = NEAR_M, far: float = FAR_M) -> list[float]:
    """OpenGL projection (16 floats, column-major) reproducing the pinhole ``intr``.

    Pixel ``(u, v)`` (column, row from the top) of a point ``(X, Y, Z)`` in the OpenCV
    camera frame is ``u = fx X / Z + cx``, ``v = fy Y / Z + cy``.
    """
    w, h = intr.width, intr.height
    P = np.array([[2 * intr.fx / w, 0.0, 1.0 - 2 * intr.cx / w, 0.0],
                  [0.0, 2 * intr.fy / h, 2 * intr.cy / h - 1.0, 0.0],
                  [0.0, 0.0, -(far + near) / (far - near), -2 * far * near / (far - near)],
                  [0.0, 0.0, -1.0, 0.0]])
    return P.T.reshape(-1).tolist()


def view_matrix(T_base_camera: np.ndarray) -> list[float]:
    """OpenGL view matrix (16 floats, column-major) of an OpenCV camera pose ``(4, 4)``."""
    T_base_gl = np.asarray(T_base_camera, dtype=float) @ np.diag([1.0, -1.0, -1.0, 1.0])
    return np.linalg.inv(T_base_gl).T.reshape(-1).tolist()


def depth_from_buffer(buffer: np.ndarray, near: float = NEAR_M, far: float = FAR_M) -> np.ndarray:
    """Metric depth ``(H, W)`` float32 (m, along the optical axis; 0 = background)."""
    b = np.asarray(buffer, dtype=np.float64)
    z = far * near / (far - (far - near) * b)
    z[b >= 1.0 - FAR_BUFFER_EPS] = 0.0
    return z.astype(np.float32)


class WristCamera:
    """Renders RGB-D frames in the physics client ``client`` (a ``BulletClient``)."""

    def __init__(self, client, intrinsics: Intrinsics = D455_848x480,
                 near: float = NEAR_M, far: float = FAR_M):
        self.client = client
        self.intrinsics = intrinsics
        self.near = float(near)
        self.far = float(far)
        self._proj = projection_matrix(intrinsics, self.near, self.far)

    def capture(self, T_base_camera: np.ndarray, timestamp: float = 0.0,
                name: str = "frame") -> Frame:
        """Render from camera pose ``T_base_camera`` ``(4, 4)``; a :class:`Frame` (source ``sim``)."""
        p = self.client
        w, h = self.intrinsics.width, self.intrinsics.height
        _, _, rgba, depth_buf, _ = p.getCameraImage(
            w, h, viewMatrix=view_matrix(T_base_camera), projectionMatrix=self._proj,
            shadow=0, lightDirection=[0.3, 0.2, 1.0], renderer=p.ER_TINY_RENDERER,
            flags=p.ER_NO_SEGMENTATION_MASK)
        rgba = np.asarray(rgba, dtype=np.uint8).reshape(h, w, 4)
        depth = depth_from_buffer(np.asarray(depth_buf, dtype=np.float64).reshape(h, w),
                                  self.near, self.far)
        return Frame(color=np.ascontiguousarray(rgba[:, :, :3]), depth=depth,
                     intrinsics=self.intrinsics, T_base_camera=np.array(T_base_camera, dtype=float),
                     depth_scale=0.001, timestamp=float(timestamp), source="sim", name=name)
