"""The RealSense D4xx wrist camera as a :class:`~robot.interface.CameraSource`
(``pyrealsense2``, the optional ``realsense`` extra).

:class:`RealSenseCamera` streams depth (``z16``) and colour (``rgb8``) at 848 x 480 by
default (the D455's recommended depth resolution; its minimum range there is about
0.34 m, so the observe pose keeps the camera higher), aligns depth to colour with
``rs.align``, and turns each frameset into a :class:`~perception.frame.Frame`: colour
RGB ``uint8``, depth ``float32`` metres (the device's depth scale applied; 0 = no
return), the colour stream's intrinsics, and the camera pose the robot supplies.

:func:`frame_from_frameset` does the conversion for any frameset, so it is tested on
frames from a ``pyrealsense2.software_device`` through the real align block; the
streaming class itself needs a device (tests marked ``hardware``).

Caveat: :class:`~perception.frame.Intrinsics` is a pinhole model; the colour stream's
distortion coefficients (small on the D455) are not applied.
"""
from __future__ import annotations

import numpy as np

from perception.frame import Frame, Intrinsics
from robot.errors import RobotFault

#: Default stream size and rate.
WIDTH, HEIGHT, FPS = 848, 480, 30
#: Wall milliseconds to wait for a frameset.
FRAME_TIMEOUT_MS = 2000


class CameraError(RobotFault):
    """The camera is missing, stopped, or delivered an incomplete frameset."""


def _rs():
    try:
        import pyrealsense2 as rs
    except ImportError as exc:
        raise CameraError("pyrealsense2 is not installed (pip install -e '.[realsense]'; it "
                          f"needs libusb-1.0): {exc}") from None
    return rs


def intrinsics_from_rs(intr) -> Intrinsics:
    """Our pinhole intrinsics from a ``pyrealsense2.intrinsics``."""
    return Intrinsics(width=int(intr.width), height=int(intr.height), fx=float(intr.fx),
                      fy=float(intr.fy), cx=float(intr.ppx), cy=float(intr.ppy))


def frame_from_frameset(frameset, align, depth_scale: float, T_base_camera: np.ndarray,
                        timestamp: float = 0.0, name: str = "frame",
                        source: str = "realsense") -> Frame:
    """A :class:`Frame` from a colour + depth frameset.

    Args:
        frameset: a ``pyrealsense2.composite_frame`` with a depth and a colour frame.
        align: a ``pyrealsense2.align`` to the colour stream.
        depth_scale: metres per depth unit (the depth sensor's ``get_depth_scale()``).
        T_base_camera: ``(4, 4)`` the camera pose (base frame) to stamp.
        timestamp, name, source: the frame's metadata.

    Raises:
        CameraError: the frameset lacks a depth or a colour frame, or the colour format
            is neither RGB8 nor BGR8.
    """
    rs = _rs()
    aligned = align.process(frameset)
    depth, color = aligned.get_depth_frame(), aligned.get_color_frame()
    if not depth or not color:
        raise CameraError("the camera delivered a frameset without "
                          + ("depth" if not depth else "colour"))
    fmt = color.get_profile().format()
    pixels = np.asanyarray(color.get_data())
    if fmt == rs.format.bgr8:
        pixels = pixels[..., ::-1]
    elif fmt != rs.format.rgb8:
        raise CameraError(f"colour format {fmt} is not rgb8 or bgr8")
    depth_m = np.asanyarray(depth.get_data()).astype(np.float32) * np.float32(depth_scale)
    intr = intrinsics_from_rs(color.get_profile().as_video_stream_profile().get_intrinsics())
    return Frame(color=np.ascontiguousarray(pixels, dtype=np.uint8), depth=depth_m,
                 intrinsics=intr, T_base_camera=np.asarray(T_base_camera, dtype=float),
                 timestamp=float(timestamp), source=source, name=name)


class RealSenseCamera:
    """A streaming RealSense (see the module docstring).

    Args:
        serial: the device's serial number, or ``None`` for the first one found.
        width, height, fps: the depth and colour stream settings.
        timeout_ms: wall milliseconds :meth:`capture` waits for a frameset.
    """

    def __init__(self, serial: str | None = None, width: int = WIDTH, height: int = HEIGHT,
                 fps: int = FPS, timeout_ms: int = FRAME_TIMEOUT_MS):
        self.serial = serial
        self.width, self.height, self.fps = int(width), int(height), int(fps)
        self.timeout_ms = int(timeout_ms)
        self._pipeline = None
        self._align = None
        self.depth_scale = 0.001

    def start(self) -> "RealSenseCamera":
        """Open the device and start both streams (idempotent)."""
        if self._pipeline is not None:
            return self
        rs = _rs()
        # fail fast: pipeline.start() waits about 15 s for a device that is not there
        serials = [d.get_info(rs.camera_info.serial_number) for d in rs.context().query_devices()]
        if not serials or (self.serial and self.serial not in serials):
            raise CameraError(f"cannot start the RealSense"
                              f"{' ' + self.serial if self.serial else ''}: "
                              f"{'no device connected' if not serials else 'connected: ' + ', '.join(serials)}")
        pipeline, config = rs.pipeline(), rs.config()
        if self.serial:
            config.enable_device(self.serial)
        config.enable_stream(rs.stream.depth, self.width, self.height, rs.format.z16, self.fps)
        config.enable_stream(rs.stream.color, self.width, self.height, rs.format.rgb8, self.fps)
        try:
            profile = pipeline.start(config)
        except RuntimeError as exc:
            raise CameraError(f"cannot start the RealSense"
                              f"{' ' + self.serial if self.serial else ''}: {exc}") from None
        self.depth_scale = float(profile.get_device().first_depth_sensor().get_depth_scale())
        self._pipeline, self._align = pipeline, rs.align(rs.stream.color)
        return self

    def capture(self, T_base_camera: np.ndarray, timestamp: float = 0.0,
                name: str = "frame") -> Frame:
        """One aligned frame stamped with ``T_base_camera`` ``(4, 4)``."""
        self.start()
        try:
            frames = self._pipeline.wait_for_frames(self.timeout_ms)
        except RuntimeError as exc:
            raise CameraError(f"no frameset within {self.timeout_ms} ms: {exc}") from None
        return frame_from_frameset(frames, self._align, self.depth_scale, T_base_camera,
                                   timestamp, name,
                                   source=f"realsense:{self.serial}" if self.serial else "realsense")

    def close(self) -> None:
        if self._pipeline is not None:
            try:
                self._pipeline.stop()
            finally:
                self._pipeline = self._align = None
