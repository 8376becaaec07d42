"""Candidate target poses for one object (the action-space sampling of DESIGN.md).

Counts per object follow the public release: around the goal 10 (expansion) /
7 (rollout) poses with offsets of 3-15 cm per axis; uniformly random 16 / 7;
around the current pose 7 / 5; and a grid of tiled rotated bounding boxes with
the long axis along x or y. Yaw is uniform except on the grid. All functions
return ``(k, 3)`` pose arrays in the case frame; none checks collisions.
"""
from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np
import shapely

from planning.case import Case, ObjectSpec

#: Offsets (m) per axis of the "around" samplers.
AROUND_MIN_OFFSET = 0.03
AROUND_MAX_OFFSET = 0.15
#: Gap (m) between tiles of the grid sampler.
GRID_GAP = 0.01
#: Fractions of the goal tolerance used for the goal-variant poses.
GOAL_VARIANT_FRACTIONS = (0.4, 0.8)
#: Rows of :func:`goal_variants` that form the planners' goal-pose move set (A* and the
#: targeted rollouts): the exact goal and the four axis shifts by 0.8 of the tolerance.
AXIS_GOAL_VARIANT_ROWS = (0, 9, 10, 11, 12)


@dataclass(frozen=True)
class SampleCounts:
    """How many poses each sampler draws for one object."""

    around_goal: int = 10
    random: int = 16
    around_current: int = 7
    grid: bool = True


#: Expansion-sized sampling (tree search expansion, HBFS buffers).
EXPANSION_COUNTS = SampleCounts(10, 16, 7, True)
#: The smaller action set of rollouts.
ROLLOUT_COUNTS = SampleCounts(7, 7, 5, False)


def around(center: np.ndarray, count: int, rng: np.random.Generator,
           lo: float = AROUND_MIN_OFFSET, hi: float = AROUND_MAX_OFFSET) -> np.ndarray:
    """``count`` poses offset from ``center[:2]`` by ``lo..hi`` metres per axis (random sign), random yaw."""
    mag = rng.uniform(lo, hi, size=(count, 2))
    sign = rng.choice((-1.0, 1.0), size=(count, 2))
    out = np.empty((count, 3))
    out[:, :2] = center[:2] + mag * sign
    out[:, 2] = rng.uniform(-np.pi, np.pi, size=count)
    return out


def uniform(case: Case, obj: ObjectSpec, count: int, rng: np.random.Generator) -> np.ndarray:
    """``count`` poses uniform over the workspace shrunk by the object's radius, random yaw."""
    x0, x1, y0, y1 = case.workspace.bounds
    r = min(obj.radius, 0.45 * min(x1 - x0, y1 - y0))
    out = np.empty((count, 3))
    out[:, 0] = rng.uniform(x0 + r, x1 - r, size=count)
    out[:, 1] = rng.uniform(y0 + r, y1 - r, size=count)
    out[:, 2] = rng.uniform(-np.pi, np.pi, size=count)
    return out


def goal_variants(goal: np.ndarray, tolerance_position: float, symmetry: int = 1,
                  current_yaw: float | None = None) -> np.ndarray:
    """The goal and poses shifted inside the goal tolerance: ``(1 + 8 * f, 3)``.

    Used when the exact goal is blocked by the safety margin only. For an object
    with rotational ``symmetry`` > 1, the goal yaw is replaced by the equivalent
    yaw (``goal + k 2 pi / symmetry``) closest to ``current_yaw``.
    """
    goal = np.array(goal, dtype=float)
    if symmetry > 1 and current_yaw is not None:
        period = 2.0 * np.pi / symmetry
        d = np.mod(current_yaw - goal[2] + period / 2.0, period) - period / 2.0
        goal[2] = np.mod(current_yaw - d + np.pi, 2.0 * np.pi) - np.pi
    out = [goal]
    for frac in GOAL_VARIANT_FRACTIONS:
        d = frac * tolerance_position
        for dx, dy in ((d, 0), (-d, 0), (0, d), (0, -d), (d, d), (d, -d), (-d, d), (-d, -d)):
            out.append(goal + (dx, dy, 0.0))
    return np.array(out)


@lru_cache(maxsize=256)
def _grid_for(bounds: tuple, polygon_key: bytes, m: int) -> np.ndarray:
    polygon = np.frombuffer(polygon_key).reshape(m, 2)
    rect = shapely.minimum_rotated_rectangle(shapely.Polygon(polygon))
    c = np.asarray(rect.exterior.coords)[:4]
    e1, e2 = c[1] - c[0], c[2] - c[1]
    long_edge, short_edge = (e1, e2) if np.linalg.norm(e1) >= np.linalg.norm(e2) else (e2, e1)
    length, width = np.linalg.norm(long_edge), np.linalg.norm(short_edge)
    phi = float(np.arctan2(long_edge[1], long_edge[0]))
    centre_obj = c.mean(axis=0)  # box centre in the object frame
    x0, x1, y0, y1 = bounds
    poses = []
    for axis_yaw, (sx, sy) in ((0.0, (length, width)), (np.pi / 2, (width, length))):
        yaw = axis_yaw - phi  # rotate the long axis onto x (or y)
        nx = int((x1 - x0 + GRID_GAP) // (sx + GRID_GAP))
        ny = int((y1 - y0 + GRID_GAP) // (sy + GRID_GAP))
        if nx < 1 or ny < 1:
            continue
        used_x, used_y = nx * (sx + GRID_GAP) - GRID_GAP, ny * (sy + GRID_GAP) - GRID_GAP
        cx = x0 + (x1 - x0 - used_x) / 2 + sx / 2 + np.arange(nx) * (sx + GRID_GAP)
        cy = y0 + (y1 - y0 - used_y) / 2 + sy / 2 + np.arange(ny) * (sy + GRID_GAP)
        cs, sn = np.cos(yaw), np.sin(yaw)
        offset = np.array([cs * centre_obj[0] - sn * centre_obj[1],
                           sn * centre_obj[0] + cs * centre_obj[1]])
        gx, gy = np.meshgrid(cx, cy, indexing="ij")
        for px, py in zip(gx.ravel(), gy.ravel()):
            for flip in (0.0, np.pi):
                f = np.array([np.cos(flip) * offset[0] - np.sin(flip) * offset[1],
                              np.sin(flip) * offset[0] + np.cos(flip) * offset[1]])
                poses.append((px - f[0], py - f[1], yaw + flip))
    out = np.array(poses, dtype=float).reshape(-1, 3)
    out[:, 2] = np.mod(out[:, 2] + np.pi, 2 * np.pi) - np.pi
    return out


def grid(case: Case, obj: ObjectSpec) -> np.ndarray:
    """Poses tiling the workspace with the object's rotated bounding box, long axis along x or y."""
    poly = np.ascontiguousarray(obj.polygon, dtype=float)
    return _grid_for(tuple(case.workspace.bounds), poly.tobytes(), len(poly)).copy()


def buffer_candidates(case: Case, state: np.ndarray, obj: int, rng: np.random.Generator,
                      counts: SampleCounts = EXPANSION_COUNTS) -> np.ndarray:
    """All sampled buffer poses for object ``obj``: around goal, random, around current, grid."""
    spec = case.objects[obj]
    parts = [around(case.goal[obj], counts.around_goal, rng),
             uniform(case, spec, counts.random, rng),
             around(state[obj], counts.around_current, rng)]
    if counts.grid:
        parts.append(grid(case, spec))
    return np.concatenate([p for p in parts if len(p)])
