"""A simple seeded depth-noise model for robustness checks of recorded or simulated frames."""
from __future__ import annotations

import dataclasses

import cv2
import numpy as np

from perception.frame import Frame


def add_depth_noise(frame: Frame, seed: int, sigma: float = 0.0015, drop: float = 0.05
                    ) -> Frame:
    """A copy of ``frame`` with Gaussian depth noise and missing pixels.

    Args:
        frame: the frame (depth in metres, 0 = invalid; stays invalid).
        seed: seed of the noise.
        sigma: standard deviation (m) of the additive depth noise, per pixel.
        drop: fraction of pixels set invalid (0), uniformly at random.
    """
    rng = np.random.default_rng(seed)
    depth = frame.depth + rng.normal(0.0, sigma, frame.depth.shape).astype(np.float32)
    depth[rng.random(frame.depth.shape) < drop] = 0.0
    depth[frame.depth <= 0] = 0.0
    return dataclasses.replace(frame, depth=depth.astype(np.float32))


def add_flying_pixels(frame: Frame, seed: int, fraction: float = 0.7, min_jump: float = 0.01
                      ) -> Frame:
    """A copy of ``frame`` where a ``fraction`` of the pixels at depth edges (3x3 depth
    span above ``min_jump`` m) take a depth uniformly between the edge's two sides, like
    the mixed returns of a real RGB-D camera at object borders; seeded."""
    rng = np.random.default_rng(seed)
    d = np.asarray(frame.depth, dtype=np.float32).copy()
    k = np.ones((3, 3), np.uint8)
    hi, lo = cv2.dilate(d, k), cv2.erode(d, k)
    sel = ((hi - lo) > min_jump) & (d > 0) & (lo > 0) & (rng.random(d.shape) < fraction)
    t = rng.random(d.shape).astype(np.float32)
    d[sel] = (lo + t * (hi - lo))[sel]
    return dataclasses.replace(frame, depth=d)
