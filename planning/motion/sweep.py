"""Collision checks of an object moving along a piecewise-linear SE(2) path.

A path ``(k, 3)`` is sampled so that no vertex of the moving polygon travels
more than ``max_step`` metres between consecutive samples (translation plus
``radius * |dyaw|``); every sample is checked against the obstacles and the
workspace. With ``max_step`` = 1 mm and planners that plan with a 4 mm margin,
a plan the planner accepts passes the true-footprint check with room to spare.
"""
from __future__ import annotations

import math
from typing import Sequence

import numpy as np

from planning.geometry import (OVERLAP_AREA_TOL, any_collision, footprints_batch, inflate,
                               inside_workspace, wrap_angle)

#: Default sampling step of swept checks (m of vertex travel between samples).
SWEEP_STEP = 0.001
#: Largest yaw change (rad) a push segment may have between two waypoints: 179 degrees
#: (``outputs.md``). At half a turn both arcs are the shorter one, so the direction of the
#: turn would be up to whoever interpolates; a segment turning this much or more is refused
#: by the validator.
MAX_SEGMENT_TURN = math.radians(179.0)
#: Turn (rad) from which the push planner splits a segment (:func:`split_large_turns`):
#: 178 degrees, a degree below :data:`MAX_SEGMENT_TURN` so that rounding the poses when a
#: plan is written never brings a segment up to the limit.
SPLIT_SEGMENT_TURN = math.radians(178.0)


def interpolate_path(path: np.ndarray, radius: float, max_step: float = SWEEP_STEP) -> np.ndarray:
    """Densify ``path`` ``(k, 3)``: linear in x, y and (shorter-arc) yaw.

    Args:
        path: waypoints ``[x, y, yaw]``.
        radius: largest vertex distance (m) of the moving polygon from its origin.
        max_step: largest vertex travel (m) between consecutive returned poses.

    Returns:
        ``(s, 3)`` poses including every waypoint; yaw wrapped to (-pi, pi].
    """
    path = np.asarray(path, dtype=float).reshape(-1, 3)
    if len(path) == 1:
        return path.copy()
    chunks = []
    for a, b in zip(path[:-1], path[1:]):
        dyaw = float(wrap_angle(b[2] - a[2]))
        travel = math.hypot(b[0] - a[0], b[1] - a[1]) + radius * abs(dyaw)
        steps = max(1, int(math.ceil(travel / max_step)))
        t = np.linspace(0.0, 1.0, steps + 1)[:-1, None]
        seg = np.empty((steps, 3))
        seg[:, :2] = a[:2] + t * (b[:2] - a[:2])
        seg[:, 2:] = a[2] + t * dyaw
        chunks.append(seg)
    chunks.append(path[-1:])
    out = np.concatenate(chunks)
    out[:, 2] = wrap_angle(out[:, 2])
    return out


def segment_turns(path: np.ndarray) -> np.ndarray:
    """``(k - 1,)`` signed yaw change (rad, in (-pi, pi]) of each segment of ``path`` ``(k, 3)``,
    along the shorter arc: the turn :func:`interpolate_path` sweeps."""
    path = np.asarray(path, dtype=float).reshape(-1, 3)
    return wrap_angle(np.diff(path[:, 2]))


def split_large_turns(path: np.ndarray, limit: float = SPLIT_SEGMENT_TURN) -> np.ndarray:
    """``path`` ``(k, 3)`` with every segment that turns by ``limit`` (rad) or more cut into
    equal pieces that turn by less, each turning the same way as the segment did under
    :func:`interpolate_path` (its shorter arc; at exactly pi, the positive one). The poses
    swept are the same, so a path that was free stays free; only waypoints are added.

    Returns:
        ``(k', 3)`` waypoints, ``k' >= k``: the given waypoints unchanged, with the added
        ones (yaw wrapped to (-pi, pi]) between them; a float copy of ``path`` when no
        segment turns that much.
    """
    path = np.array(path, dtype=float).reshape(-1, 3)
    turns = segment_turns(path)
    if not len(turns) or np.all(np.abs(turns) < limit):
        return path
    out = [path[:1]]
    for a, b, dyaw in zip(path[:-1], path[1:], turns):
        pieces = int(abs(float(dyaw)) // limit) + 1 if abs(dyaw) >= limit else 1
        t = np.arange(1, pieces + 1, dtype=float)[:, None] / pieces
        seg = np.empty((pieces, 3))
        seg[:, :2] = a[:2] + t * (b[:2] - a[:2])
        seg[:, 2] = wrap_angle(a[2] + t[:, 0] * float(dyaw))
        seg[-1] = b  # the waypoints themselves are kept exactly
        out.append(seg)
    return np.concatenate(out)


def first_collision(vertices: np.ndarray, path: np.ndarray, obstacles: Sequence,
                    bounds: Sequence[float], margin: float = 0.0,
                    max_step: float = SWEEP_STEP,
                    area_tol: float = OVERLAP_AREA_TOL) -> tuple[int, str] | None:
    """The first sampled pose along ``path`` that is not free, or ``None`` if all are.

    Args:
        vertices: ``(m, 2)`` polygon of the moving object, object frame.
        path: ``(k, 3)`` waypoints.
        obstacles: true footprints (shapely polygons, case frame) of the other objects.
        bounds: workspace ``(x_min, x_max, y_min, y_max)``.
        margin: inflation (m) of the moving footprint against obstacles; the
            workspace test always uses the true footprint.
        max_step: sampling step, see :func:`interpolate_path`.

    Returns:
        ``(sample_index, reason)`` with reason ``"workspace"`` or ``"collision"``.
    """
    radius = float(np.max(np.linalg.norm(vertices, axis=1)))
    poses = interpolate_path(path, radius, max_step)
    polys = footprints_batch(vertices, poses)
    outside = ~inside_workspace(polys, bounds)
    grown = inflate(polys, margin) if margin > 0 else polys
    hits = any_collision(grown, obstacles, area_tol=area_tol if margin <= 0 else 0.0)
    bad = np.flatnonzero(outside | hits)
    if len(bad) == 0:
        return None
    k = int(bad[0])
    return k, ("workspace" if outside[k] else "collision")


def path_is_free(vertices: np.ndarray, path: np.ndarray, obstacles: Sequence,
                 bounds: Sequence[float], margin: float = 0.0,
                 max_step: float = SWEEP_STEP) -> bool:
    """Whether every sampled pose of ``path`` is free (see :func:`first_collision`)."""
    return first_collision(vertices, path, obstacles, bounds, margin, max_step) is None
