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

The configuration's ``camera`` section (:class:`CameraSettings`) names the device
(``serial``; without one the first device found), the stream size and rate, a D4xx
visual ``preset`` (``rs.rs400_visual_preset``: ``high_accuracy``, ``high_density``,
...), the framesets discarded after the streams start (``warmup_frames``: auto exposure
settles) and before each capture (``settle_frames``: the frame kept was taken after the
arm stopped, not queued while it moved).

Distortion: :class:`~perception.frame.Intrinsics` is a pinhole model. A colour stream
whose distortion model is not ``none`` with non-zero coefficients is refused
(``camera.distortion: refuse``, the default: a :class:`~planning.errors.BadInputError`
naming the model and its coefficients) unless the configuration accepts the pinhole
approximation explicitly (``camera.distortion: ignore``); undistorting is not built.
Presets, warm-up and settling need a device (untested without one).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from perception.frame import Frame, Intrinsics
from planning.errors import BadInputError, SettingError
from robot.errors import RobotFault

#: Default stream size and rate.
WIDTH, HEIGHT, FPS = 848, 480, 30
#: Wall milliseconds to wait for a frameset.
FRAME_TIMEOUT_MS = 2000
#: What a non-zero distortion model may be met with.
DISTORTION_POLICIES = ("refuse", "ignore")


@dataclass(frozen=True)
class CameraSettings:
    """The real cell's RealSense (the configuration's ``camera`` section).

    Attributes:
        serial: the device's serial number; ``None``: the first device found.
        width, height: pixels of both streams; fps: frames per second.
        preset: a D4xx visual preset's name (``rs.rs400_visual_preset``, e.g.
            ``high_accuracy``), or ``None`` to keep the device's.
        warmup_frames: framesets discarded after the streams start.
        settle_frames: framesets discarded before each capture.
        distortion: ``refuse`` (default) or ``ignore`` a colour stream with a non-zero
            distortion model (module docstring).
    """

    serial: str | None = None
    width: int = WIDTH
    height: int = HEIGHT
    fps: int = FPS
    preset: str | None = None
    warmup_frames: int = 30
    settle_frames: int = 3
    distortion: str = "refuse"

    def __post_init__(self):
        for name in ("width", "height", "fps"):
            if not int(getattr(self, name)) > 0:
                raise SettingError(name, f"expected a positive integer, got "
                                         f"{getattr(self, name)!r}")
        if self.distortion not in DISTORTION_POLICIES:
            raise SettingError("distortion", f"expected one of {', '.join(DISTORTION_POLICIES)}"
                                             f", got {self.distortion!r}")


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


def check_distortion(intr, policy: str = "refuse") -> None:
    """Refuse (``policy`` ``refuse``) a ``pyrealsense2.intrinsics`` whose distortion model
    is not ``none`` with a non-zero coefficient: a :class:`BadInputError` naming
    ``camera.distortion``; ``ignore`` accepts the pinhole approximation."""
    coeffs = [float(c) for c in intr.coeffs]
    if policy == "ignore" or not any(coeffs) or str(intr.model).endswith(".none"):
        return
    raise BadInputError(f"the colour stream has distortion model {intr.model} with "
                        f"coefficients {[round(c, 5) for c in coeffs]}, and frames are a "
                        f"pinhole model: set camera.distortion: ignore to accept that "
                        f"approximation", source="RealSense", field="camera.distortion")


def frame_from_frameset(frameset, align, depth_scale: float, T_base_camera: np.ndarray,
                        timestamp: float = 0.0, name: str = "frame",
                        source: str = "realsense", distortion: str = "refuse") -> Frame:
    """A :class:`Frame` from a colour + depth frameset.

    Args:
        frameset: a ``pyrealsense2.composite_frame`` with a depth and a colour frame.
        align: a ``pyrealsense2.align`` to the colour stream.
        depth_scale: metres per depth unit (the depth sensor's ``get_depth_scale()``).
        T_base_camera: ``(4, 4)`` the camera pose (base frame) to stamp.
        timestamp, name, source: the frame's metadata.
        distortion: the policy of :func:`check_distortion`.

    Raises:
        CameraError: the frameset lacks a depth or a colour frame, or the colour format
            is neither RGB8 nor BGR8.
        BadInputError: a distortion model the policy refuses.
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
    rs_intr = color.get_profile().as_video_stream_profile().get_intrinsics()
    check_distortion(rs_intr, distortion)
    intr = intrinsics_from_rs(rs_intr)
    return Frame(color=np.ascontiguousarray(pixels, dtype=np.uint8), depth=depth_m,
                 intrinsics=intr, T_base_camera=np.asarray(T_base_camera, dtype=float),
                 timestamp=float(timestamp), source=source, name=name)


class RealSenseCamera:
    """A streaming RealSense (see the module docstring).

    Args:
        serial: the device's serial number, or ``None`` for the first one found.
        width, height, fps: the depth and colour stream settings.
        timeout_ms: wall milliseconds :meth:`capture` waits for a frameset.
        preset, warmup_frames, settle_frames, distortion: as :class:`CameraSettings`.
    """

    def __init__(self, serial: str | None = None, width: int = WIDTH, height: int = HEIGHT,
                 fps: int = FPS, timeout_ms: int = FRAME_TIMEOUT_MS, preset: str | None = None,
                 warmup_frames: int = 0, settle_frames: int = 0, distortion: str = "refuse"):
        self.serial = serial
        self.width, self.height, self.fps = int(width), int(height), int(fps)
        self.timeout_ms = int(timeout_ms)
        self.preset = preset
        self.warmup_frames, self.settle_frames = int(warmup_frames), int(settle_frames)
        self.distortion = distortion
        self._pipeline = None
        self._align = None
        self.depth_scale = 0.001

    @classmethod
    def from_settings(cls, settings: CameraSettings) -> "RealSenseCamera":
        """The camera the configuration's ``camera`` section describes."""
        return cls(serial=settings.serial, width=settings.width, height=settings.height,
                   fps=settings.fps, preset=settings.preset,
                   warmup_frames=settings.warmup_frames, settle_frames=settings.settle_frames,
                   distortion=settings.distortion)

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
        sensor = profile.get_device().first_depth_sensor()
        self.depth_scale = float(sensor.get_depth_scale())
        self._pipeline, self._align = pipeline, rs.align(rs.stream.color)
        if self.preset:
            self._apply_preset(rs, sensor)
        self._discard(self.warmup_frames)
        return self

    def _apply_preset(self, rs, sensor) -> None:
        """Set the visual preset named :attr:`preset` (``rs.rs400_visual_preset``)."""
        presets = {str(name): value for name, value in rs.rs400_visual_preset.__members__.items()}
        if self.preset not in presets:
            self.close()
            raise BadInputError(f"unknown visual preset {self.preset!r} (known: "
                                f"{', '.join(sorted(presets))})", source="RealSense",
                                field="camera.preset")
        sensor.set_option(rs.option.visual_preset, float(int(presets[self.preset])))

    def _discard(self, count: int) -> None:
        """Wait for and drop ``count`` framesets."""
        for _ in range(count):
            try:
                self._pipeline.wait_for_frames(self.timeout_ms)
            except RuntimeError as exc:
                raise CameraError(f"no frameset within {self.timeout_ms} ms: {exc}") from None

    def capture(self, T_base_camera: np.ndarray, timestamp: float = 0.0,
                name: str = "frame") -> Frame:
        """One aligned frame stamped with ``T_base_camera`` ``(4, 4)``, taken after
        :attr:`settle_frames` framesets were dropped."""
        self.start()
        self._discard(self.settle_frames)
        try:
            frames = self._pipeline.wait_for_frames(self.timeout_ms)
        except RuntimeError as exc:
            raise CameraError(f"no frameset within {self.timeout_ms} ms: {exc}") from None
        return frame_from_frameset(frames, self._align, self.depth_scale, T_base_camera,
                                   timestamp, name,
                                   source=f"realsense:{self.serial}" if self.serial else "realsense",
                                   distortion=self.distortion)

    def close(self) -> None:
        if self._pipeline is not None:
            try:
                self._pipeline.stop()
            finally:
                self._pipeline = self._align = None
