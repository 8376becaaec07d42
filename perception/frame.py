"""The RGB-D frame type shared by camera sources (robot backends) and the pipeline.

Camera frame: OpenCV convention (x right, y down, z forward, metres).
``T_base_camera`` maps camera coordinates to robot-base coordinates:
``p_base = T_base_camera[:3, :3] @ p_cam + T_base_camera[:3, 3]``. A frame from a camera
that is not on a calibrated robot (a dataset frame, a hand-held camera) has
``T_base_camera = None``: perception then defines its own frame from the table plane
(:mod:`perception.table_frame`).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Intrinsics:
    """Pinhole intrinsics in pixels; ``width`` x ``height`` is the image size."""

    width: int
    height: int
    fx: float
    fy: float
    cx: float
    cy: float

    @property
    def matrix(self) -> np.ndarray:
        """The ``(3, 3)`` camera matrix K."""
        return np.array([[self.fx, 0.0, self.cx], [0.0, self.fy, self.cy], [0.0, 0.0, 1.0]])


#: RealSense D455-like colour/depth intrinsics at 848x480 (about 87 x 58 degrees field of view).
D455_848x480 = Intrinsics(width=848, height=480, fx=426.0, fy=426.0, cx=424.0, cy=240.0)


@dataclass(frozen=True, eq=False)
class Frame:
    """One aligned RGB-D capture.

    Attributes:
        color: ``(H, W, 3)`` uint8 RGB.
        depth: ``(H, W)`` float32 depth along the optical axis in metres; 0 = invalid.
        intrinsics: the pinhole model of both images (depth is aligned to colour).
        T_base_camera: ``(4, 4)`` camera pose in the robot base frame, or ``None`` when
            the camera pose is unknown (the table plane then defines the frame).
        depth_scale: metres per unit of the stored 16-bit depth PNG (0.001 = millimetres).
        timestamp: seconds (simulated time for ``sim``, UNIX time on hardware).
        source: who took it, e.g. ``"sim"`` or ``"realsense:123456"``.
        name: a frame identifier, e.g. ``"frame_0001"``.
    """

    color: np.ndarray
    depth: np.ndarray
    intrinsics: Intrinsics
    T_base_camera: np.ndarray | None
    depth_scale: float = 0.001
    timestamp: float = 0.0
    source: str = "unknown"
    name: str = "frame"
