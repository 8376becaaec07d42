"""The generator's working scene: object footprints at their current poses, and the tests
that candidate poses pass (inside the workspace, clear of the others, far enough from a
reference pose). Lengths in metres, angles in radians.
"""
from __future__ import annotations

import math
from typing import Protocol, Sequence

import numpy as np
import shapely

from planning.case import yaw_error
from planning.geometry import footprint, footprints_batch, inside_workspace, wrap_angle


class SceneLimits(Protocol):
    """The clearances and move thresholds the scene's tests read (a
    :class:`planning.generator.random_cases.GeneratorParams` has them): metres and degrees."""

    clearance: float
    wall_clearance: float
    min_move: float
    min_turn_deg: float

#: Pose coordinates are rounded to this many decimals (1 micrometre / microradian).
POSE_DECIMALS = 6


class Scene:
    """Current footprints of every object and the sampling/validity tests on them."""

    def __init__(self, polygons: list[np.ndarray], bounds: Sequence[float],
                 params: SceneLimits):
        self.polygons = polygons
        self.bounds = tuple(float(v) for v in bounds)
        x0, x1, y0, y1 = self.bounds
        w = params.wall_clearance
        self.inner = (x0 + w, x1 - w, y0 + w, y1 - w)
        self.params = params
        self.poses: list[np.ndarray | None] = [None] * len(polygons)
        self.footprints: list = [None] * len(polygons)

    def set_pose(self, i: int, pose: np.ndarray) -> None:
        """Put object ``i`` at ``pose`` ``[x, y, yaw]``."""
        self.poses[i] = np.asarray(pose, dtype=float)
        self.footprints[i] = footprint(self.polygons[i], pose)

    def others(self, i: int) -> list:
        """True footprints (shapely) of the placed objects other than ``i``."""
        return [f for k, f in enumerate(self.footprints) if k != i and f is not None]

    def free_mask(self, i: int, poses: np.ndarray) -> np.ndarray:
        """Which candidate poses ``(k, 3)`` of object ``i`` are inside and ``clearance``-free."""
        polys = footprints_batch(self.polygons[i], poses)
        ok = inside_workspace(polys, self.inner)
        others = self.others(i)
        if others and ok.any():
            tree = shapely.STRtree(others)
            cand, _ = tree.query(polys, predicate="dwithin", distance=self.params.clearance)
            ok[np.unique(cand)] = False
        return ok

    def uniform_poses(self, rng: np.random.Generator, k: int) -> np.ndarray:
        """``(k, 3)`` poses uniform in the workspace shrunk by ``wall_clearance`` (yaw uniform)."""
        x0, x1, y0, y1 = self.inner
        return np.column_stack([rng.uniform(x0, x1, k), rng.uniform(y0, y1, k),
                                rng.uniform(-np.pi, np.pi, k)])


def round_poses(poses: np.ndarray) -> np.ndarray:
    """``(k, 3)`` poses with yaw wrapped to (-pi, pi] and every value rounded to
    ``POSE_DECIMALS`` (a new array)."""
    out = np.array(poses, dtype=float)
    out[..., 2] = wrap_angle(out[..., 2])
    return np.round(out, POSE_DECIMALS) + 0.0


def far_enough(poses: np.ndarray, ref: np.ndarray, symmetry: int,
               params: SceneLimits) -> np.ndarray:
    """Which poses ``(k, 3)`` are at least ``params.min_move`` (m) or ``params.min_turn_deg``
    (degrees, modulo ``symmetry``) from ``ref`` ``[x, y, yaw]``."""
    d = np.hypot(poses[:, 0] - ref[0], poses[:, 1] - ref[1])
    turn = yaw_error(poses[:, 2], ref[2], symmetry)
    return (d >= params.min_move) | (turn >= math.radians(params.min_turn_deg))
