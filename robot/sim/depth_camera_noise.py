"""A RealSense D455-like noise model for the simulated wrist camera.

What a stereo depth camera gets wrong, applied to the renderer's ideal frame
(:class:`DepthCameraNoise`, seeded per capture; ``model: ideal`` turns it off):

- **Depth noise growing with distance squared.** Intel's RMS depth error of an
  active-stereo D400 camera, ``sigma_z = z^2 * subpixel / (f * B)`` (z the depth in m,
  f the focal length in px, B the baseline in m, ``subpixel`` the RMS disparity error in
  px; Grunnet-Jepsen et al., "Tuning depth cameras for best performance", Intel
  RealSense white paper, 2019), with the D455's baseline of 95 mm (D455 product
  datasheet). Stereo matching works on windows, so the noise is spatially correlated:
  white noise blurred over ``noise_correlation_px`` and scaled back to ``sigma_z``.
- **Missing depth in the stereo shadow.** The depth image is registered to the left
  imager; background just left of a nearer edge is hidden from the right imager (offset
  by B along the camera's x axis) and gets no depth. A pixel at column u and disparity
  ``d = f B / z`` is shadowed when a pixel right of it lands half a pixel or more left
  of it in the right image: ``min over u' > u of (u' - d(u')) <= u - d(u) - 0.5``. At
  0.5 m a 5 cm step casts a band of about 9 px.
- **Mixed returns at depth edges** ("flying pixels", a share ``flying_share`` of the
  edge pixels, :func:`perception.depth_noise.add_flying_pixels`).
- **Missing depth on dark and shiny surfaces**: pixels whose colour is darker than
  ``dark_luma`` (no texture for the projector pattern to lift) or saturated above
  ``shiny_luma`` (specular highlights) lose their depth with probability
  ``dark_dropout`` / ``shiny_dropout``.
- **Colour noise**: Gaussian, ``color_sigma`` levels of 255.
- **A small extrinsic error**: the camera renders from its mounted pose times a fixed
  offset drawn once per simulated camera (``extrinsic_rotation_deg``,
  ``extrinsic_translation_m``: one standard deviation per axis), while the frame reports
  the nominal mount, as a hand-eye calibration a little off would (0.1-0.2 degrees and
  about 1 mm are typical of a good one, see ``../shared/reference/perception-calibration.md``).

Frames: images are ``(H, W)`` / ``(H, W, 3)`` in the OpenCV camera frame of
:mod:`perception.frame`; depth in metres, 0 = no depth.
"""
from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import cv2
import numpy as np

from perception.depth_noise import add_flying_pixels
from perception.frame import Frame
from planning.errors import SettingError

#: Camera models of the configuration's ``sim_camera.model`` and ``--camera``.
CAMERA_MODELS = ("d455", "ideal")
#: The D455's stereo baseline (m), from its datasheet.
D455_BASELINE_M = 0.095


@dataclass(frozen=True)
class DepthCameraNoise:
    """The noise model's parameters (the configuration's ``sim_camera`` section).

    Attributes:
        model: ``d455`` (this model) or ``ideal`` (the renderer's frame as it is).
        baseline_m: stereo baseline (m).
        subpixel_px: RMS disparity error (px); Intel quotes 0.05-0.1 for textured scenes.
        noise_correlation_px: standard deviation (px) of the blur that correlates the
            depth noise (0: white noise).
        shadow: whether the stereo shadow removes depth.
        edge_jump_m: depth step (m) across 3x3 pixels that counts as an edge.
        flying_share: share of the edge pixels given a mixed depth.
        dark_luma, dark_dropout: luma (0-255) below which a pixel loses its depth with
            probability ``dark_dropout``.
        shiny_luma, shiny_dropout: luma at or above which a pixel (a highlight) loses its
            depth with probability ``shiny_dropout``.
        color_sigma: colour noise (levels of 255).
        extrinsic_rotation_deg, extrinsic_translation_m: standard deviation per axis of
            the fixed mount error (degrees, m).
    """

    model: str = "d455"
    baseline_m: float = D455_BASELINE_M
    subpixel_px: float = 0.08
    noise_correlation_px: float = 1.0
    shadow: bool = True
    edge_jump_m: float = 0.01
    flying_share: float = 0.3
    dark_luma: float = 25.0
    dark_dropout: float = 0.6
    shiny_luma: float = 250.0
    shiny_dropout: float = 0.8
    color_sigma: float = 2.0
    extrinsic_rotation_deg: float = 0.1
    extrinsic_translation_m: float = 0.001

    def __post_init__(self) -> None:

        if self.model not in CAMERA_MODELS:
            raise SettingError("model", f"unknown camera model {self.model!r} (one of "
                               f"{', '.join(CAMERA_MODELS)})")
        if not self.baseline_m > 0:
            raise SettingError("baseline_m", f"must be positive, got {self.baseline_m}")
        for name in ("subpixel_px", "noise_correlation_px", "edge_jump_m", "color_sigma",
                     "extrinsic_rotation_deg", "extrinsic_translation_m"):
            if not getattr(self, name) >= 0:
                raise SettingError(name, f"must be non-negative, got {getattr(self, name)}")
        for name in ("dark_luma", "shiny_luma"):
            if not 0.0 <= getattr(self, name) <= 255.0:
                raise SettingError(name, f"must lie in [0, 255], got {getattr(self, name)}")
        for name in ("flying_share", "dark_dropout", "shiny_dropout"):
            if not 0.0 <= getattr(self, name) <= 1.0:
                raise SettingError(name, f"must lie in [0, 1], got {getattr(self, name)}")

    @property
    def ideal(self) -> bool:
        return self.model == "ideal"

    def mount_error(self, rng: np.random.Generator) -> np.ndarray:
        """``(4, 4)`` the fixed extrinsic error ``T_nominal_true`` of one camera (identity
        for the ideal camera): a rotation about a random axis and a translation, each
        component normal with the model's standard deviations."""
        T = np.eye(4)
        if self.ideal:
            return T
        rvec = np.radians(rng.normal(0.0, self.extrinsic_rotation_deg, 3))
        T[:3, :3] = cv2.Rodrigues(rvec)[0]
        T[:3, 3] = rng.normal(0.0, self.extrinsic_translation_m, 3)
        return T

    def capture(self, camera, T_nominal: np.ndarray, mount_error: np.ndarray,
                stream: list[int], frame_number: int, **kwargs) -> Frame:
        """What a simulated camera sees: ``camera`` (a :class:`robot.sim.camera.WristCamera`)
        renders from ``T_nominal @ mount_error`` (the mount's true pose), the frame reports
        ``T_nominal``, and the noise is seeded by ``[*stream, frame_number]``.
        ``kwargs`` go to ``camera.capture`` (``timestamp``, ``name``)."""
        frame = camera.capture(np.asarray(T_nominal) @ mount_error, **kwargs)
        frame = dataclasses.replace(frame, T_base_camera=np.array(T_nominal, dtype=float))
        rng = np.random.default_rng(np.random.SeedSequence([*stream, frame_number]))
        return self.apply(frame, rng)

    def depth_sigma(self, depth: np.ndarray, fx: float) -> np.ndarray:
        """RMS depth error (m) at ``depth`` (m): ``z^2 * subpixel / (fx * baseline)``."""
        return np.square(depth) * (self.subpixel_px / (fx * self.baseline_m))

    def apply(self, frame: Frame, rng: np.random.Generator) -> Frame:
        """A noisy copy of the ideal ``frame`` (the ideal camera returns it unchanged)."""
        if self.ideal:
            return frame
        fx = frame.intrinsics.fx
        depth = np.asarray(frame.depth, dtype=np.float32)
        valid = depth > 0
        noisy = depth + self._correlated_noise(depth.shape, rng) * self.depth_sigma(depth, fx)
        noisy = np.where(valid, noisy, 0.0).astype(np.float32)
        drop = np.zeros(depth.shape, dtype=bool)
        if self.shadow:
            drop |= stereo_shadow(depth, fx * self.baseline_m)
        luma = cv2.cvtColor(np.ascontiguousarray(frame.color), cv2.COLOR_RGB2GRAY).astype(float)
        u = rng.random(depth.shape)
        drop |= (luma < self.dark_luma) & (u < self.dark_dropout)
        drop |= (luma >= self.shiny_luma) & (u < self.shiny_dropout)
        noisy[drop] = 0.0
        out = dataclasses.replace(frame, depth=noisy)
        if self.flying_share > 0:
            out = add_flying_pixels(out, seed=int(rng.integers(2 ** 31)),
                                    fraction=self.flying_share, min_jump=self.edge_jump_m)
        color = frame.color.astype(np.float32) + rng.normal(0.0, self.color_sigma,
                                                            frame.color.shape)
        return dataclasses.replace(out, color=np.clip(np.rint(color), 0, 255).astype(np.uint8))

    def _correlated_noise(self, shape, rng: np.random.Generator) -> np.ndarray:
        """Unit-variance noise ``shape``, blurred over ``noise_correlation_px``."""
        white = rng.standard_normal(shape).astype(np.float32)
        s = self.noise_correlation_px
        if s <= 0:
            return white
        blurred = cv2.GaussianBlur(white, (0, 0), s)
        # the blur's gain on white noise: 1 / sqrt(sum of the squared kernel weights)
        k = cv2.getGaussianKernel(int(2 * np.ceil(3 * s) + 1), s)
        return blurred / float(np.sqrt(np.sum(np.square(k @ k.T))))


def stereo_shadow(depth: np.ndarray, focal_baseline_px_m: float) -> np.ndarray:
    """``(H, W)`` bool: pixels hidden from the right imager of a stereo pair whose left
    imager is this camera (module docstring). ``depth`` in m (0 = no depth, ignored as an
    occluder); ``focal_baseline_px_m`` is ``f * B`` (px m)."""
    h, w = depth.shape
    d = np.where(depth > 0, focal_baseline_px_m / np.maximum(depth, 1e-6), 0.0)
    cols = np.arange(w, dtype=float)[None, :]
    landing = np.where(depth > 0, cols - d, np.inf)  # column in the right image
    # the smallest landing column of the pixels strictly right of each pixel
    right_min = np.minimum.accumulate(landing[:, ::-1], axis=1)[:, ::-1]
    right_min = np.concatenate([right_min[:, 1:], np.full((h, 1), np.inf)], axis=1)
    # half a pixel of slack (a pixel is shadowed when covered by half a pixel or more):
    # neighbours on one surface land about a pixel apart
    return (depth > 0) & (right_min <= landing - 0.5)
