"""Which object in the goal frame is which object in the start frame.

Each object is described by its footprint's area and extents, its height, its colour
and its outline's shape (Hu moments, ``cv2.matchShapes``, rotation invariant). The pair
cost adds the differences over their scales (:class:`perception.matching.MatchWeights`
for the first four, ``shape_scale`` for the shape); a minimum-cost assignment
(``scipy.optimize.linear_sum_assignment``) pairs them. Objects that look alike (a pair
cost under ``alike_cost`` between two objects of the same frame) cannot be told apart by
a camera; within each such group the goals are re-assigned so that the total travel
(start centroid to goal centroid) is least, and the group is reported.
"""
from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np
from scipy.optimize import linear_sum_assignment

from perception.matching import MatchWeights
from perception.polygons import polygon_extents
from perception.shape_model import ShapeEstimate


@dataclass(frozen=True)
class Pairing:
    """The start/goal correspondence.

    Attributes:
        goal_of: ``goal_of[i]`` is the goal object paired with start object ``i``.
        cost: ``(n,)`` pair costs.
        alike: groups (lists of start indices, two or more) of look-alike objects, paired
            by least travel.
    """

    goal_of: np.ndarray
    cost: np.ndarray
    alike: list[list[int]]


def _chroma(rgb) -> np.ndarray:
    rgb = np.asarray(rgb, dtype=float)
    return rgb / max(float(rgb.sum()), 1e-6)


def pair_cost(a: ShapeEstimate, b: ShapeEstimate, weights: MatchWeights,
              shape_scale: float) -> float:
    """Appearance cost between two observed objects (module docstring)."""
    c = abs(np.log(max(a.area, 1e-9) / max(b.area, 1e-9))) / weights.log_area
    ea, eb = polygon_extents(a.polygon), polygon_extents(b.polygon)
    c += float(np.sum(np.abs(np.log(np.maximum(ea, 1e-6) / np.maximum(eb, 1e-6))))) / weights.log_extent
    c += abs(a.height - b.height) / weights.height
    if a.color is not None and b.color is not None:
        c += float(np.linalg.norm(_chroma(a.color) - _chroma(b.color))) / weights.chroma
    pa = a.polygon.astype(np.float32).reshape(-1, 1, 2)
    pb = b.polygon.astype(np.float32).reshape(-1, 1, 2)
    c += cv2.matchShapes(pa, pb, cv2.CONTOURS_MATCH_I1, 0.0) / shape_scale
    return float(c)


def cost_matrix(starts: list[ShapeEstimate], goals: list[ShapeEstimate],
                weights: MatchWeights = MatchWeights(), shape_scale: float = 0.5) -> np.ndarray:
    """``(len(starts), len(goals))`` pair costs."""
    return np.array([[pair_cost(a, b, weights, shape_scale) for b in goals] for a in starts])


def _groups(cost: np.ndarray, limit: float) -> list[list[int]]:
    """Connected groups (size >= 2) of the graph ``cost[i, j] < limit``, ``i != j``."""
    n = cost.shape[0]
    seen = [False] * n
    groups = []
    for i in range(n):
        if seen[i]:
            continue
        stack, group = [i], []
        seen[i] = True
        while stack:
            k = stack.pop()
            group.append(k)
            for j in range(n):
                if not seen[j] and j != k and cost[k, j] < limit:
                    seen[j] = True
                    stack.append(j)
        if len(group) > 1:
            groups.append(sorted(group))
    return groups


def pair_objects(starts: list[ShapeEstimate], goals: list[ShapeEstimate],
                 weights: MatchWeights = MatchWeights(), shape_scale: float = 0.5,
                 alike_cost: float = 1.5) -> Pairing:
    """Pair ``starts`` with ``goals`` (same length; see the module docstring)."""
    cost = cost_matrix(starts, goals, weights, shape_scale)
    rows, cols = linear_sum_assignment(cost)
    goal_of = np.empty(len(starts), dtype=int)
    goal_of[rows] = cols
    alike = _groups(cost_matrix(starts, starts, weights, shape_scale), alike_cost)
    for group in alike:
        targets = goal_of[group]
        centres_s = np.array([starts[i].pose[:2] for i in group])
        centres_g = np.array([goals[j].pose[:2] for j in targets])
        travel = np.linalg.norm(centres_s[:, None, :] - centres_g[None, :, :], axis=2)
        r, c = linear_sum_assignment(travel)
        goal_of[np.asarray(group)[r]] = targets[c]
    return Pairing(goal_of=goal_of, cost=cost[np.arange(len(starts)), goal_of], alike=alike)
