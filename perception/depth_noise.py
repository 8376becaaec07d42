"""A simple seeded depth-noise model for robustness checks of recorded or simulated frames."""
from __future__ import annotations

import dataclasses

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
