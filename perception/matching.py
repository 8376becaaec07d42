"""Observed objects -> the case's objects: Hungarian assignment on shape, height, colour."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.optimize import linear_sum_assignment

from perception.errors import ObjectCountError
from perception.polygons import polygon_area, polygon_centroid, polygon_extents


@dataclass(frozen=True)
class Observation:
    """Features of one segmented object.

    Attributes:
        area: mask area (m^2).
        extents: ``(2,)`` minimum-area-rectangle sides of the mask (m, ascending).
        height: top height above the table (m; a high percentile of the mask's heights).
        color: ``(3,)`` float RGB in 0..1 of the top surface (median), or ``None``.
        centre: ``(2,)`` base-frame centroid (m), for messages.
    """

    area: float
    extents: np.ndarray
    height: float
    color: np.ndarray | None
    centre: np.ndarray


@dataclass(frozen=True)
class MatchWeights:
    """Cost scales of the assignment: each term is ``difference / scale``.

    Attributes:
        log_area: scale of ``|log(area_obs / area_spec)|``.
        log_extent: scale of the summed ``|log|`` ratios of the two extents.
        height: metres.
        chroma: scale of the distance between chromaticities ``rgb / sum(rgb)``
            (insensitive to shading).
        max_cost: an assigned pair costing more than this is rejected (unmatched).
        reference_distance: scale (m) of the distance between an observation's centre and
            the object's centroid at its reference pose; it breaks ties between objects
            that look the same (identical copies) without outweighing real differences.
    """

    log_area: float = 0.15
    log_extent: float = 0.15
    height: float = 0.008
    chroma: float = 0.05
    max_cost: float = 40.0
    reference_distance: float = 1.0


def _chroma(rgb) -> np.ndarray:
    rgb = np.asarray(rgb, dtype=float)
    return rgb / max(rgb.sum(), 1e-6)


def cost_matrix(observations: list[Observation], specs, weights: MatchWeights = MatchWeights(),
                reference: np.ndarray | None = None) -> np.ndarray:
    """``(n_obs, n_spec)`` float costs between observations and :class:`ObjectSpec` s.

    ``reference``: optional ``(n_spec, 3)`` poses where the objects are believed to be
    (the previous state, or the case's start); adds the tie-break distance term.
    """
    cost = np.zeros((len(observations), len(specs)))
    for j, spec in enumerate(specs):
        poly = np.asarray(spec.polygon, dtype=float)
        area = polygon_area(poly)
        ext = polygon_extents(poly)
        ref_c = None
        if reference is not None:
            p = np.asarray(reference[j], dtype=float)
            c_o = polygon_centroid(poly)
            ref_c = p[:2] + np.array([[np.cos(p[2]), -np.sin(p[2])],
                                      [np.sin(p[2]), np.cos(p[2])]]) @ c_o
        for i, ob in enumerate(observations):
            c = abs(np.log(max(ob.area, 1e-9) / area)) / weights.log_area
            c += np.sum(np.abs(np.log(np.maximum(ob.extents, 1e-6) / ext))) / weights.log_extent
            c += abs(ob.height - spec.height) / weights.height
            if spec.color is not None and ob.color is not None:
                c += np.linalg.norm(_chroma(ob.color) - _chroma(spec.color)) / weights.chroma
            if ref_c is not None:
                c += np.linalg.norm(ob.centre - ref_c) / weights.reference_distance
            cost[i, j] = c
    return cost


def match_objects(observations: list[Observation], specs, source: str | None = None,
                  weights: MatchWeights = MatchWeights(), strict: bool = True,
                  reference: np.ndarray | None = None
                  ) -> tuple[dict[int, int], list[int], list[int]]:
    """Assign observations to case objects (minimum total cost, ``linear_sum_assignment``).

    Identical-looking objects are told apart only by ``reference`` (``(n, 3)`` believed
    poses, see :func:`cost_matrix`): perception cannot know which copy is which.

    Returns:
        ``(assigned, unmatched_obs, missing_specs)``: observation index -> spec index,
        the observation indices left over, the spec indices not found.

    Raises:
        ObjectCountError: with ``strict``, when the counts differ or a pair's cost
            exceeds ``weights.max_cost``; the message names the missing object(s) or the
            extra observation's position.
    """
    n_obs, n_spec = len(observations), len(specs)
    if strict and n_obs != n_spec:
        if n_obs < n_spec:
            reason = f"found {n_obs} objects, the case has {n_spec}"
        else:
            reason = f"found {n_obs} objects, the case has only {n_spec}"
        cost = cost_matrix(observations, specs, weights, reference) if n_obs and n_spec else None
        obj = None
        if cost is not None:
            rows, cols = linear_sum_assignment(cost)
            if n_obs < n_spec:
                missing = sorted(set(range(n_spec)) - set(cols.tolist()))
                obj = ", ".join(specs[j].name for j in missing)
                reason += " (not found)"
            else:
                extra = sorted(set(range(n_obs)) - set(rows.tolist()))
                reason += "; extra object(s) at " + ", ".join(
                    f"({observations[i].centre[0]:.3f}, {observations[i].centre[1]:.3f})"
                    for i in extra)
        raise ObjectCountError(reason, source=source, obj=obj, field="objects")
    if not n_obs or not n_spec:
        return {}, list(range(n_obs)), list(range(n_spec))
    cost = cost_matrix(observations, specs, weights, reference)
    rows, cols = linear_sum_assignment(cost)
    assigned = {}
    for i, j in zip(rows.tolist(), cols.tolist()):
        if cost[i, j] <= weights.max_cost:
            assigned[i] = j
        elif strict:
            raise ObjectCountError(
                f"best match costs {cost[i, j]:.1f} (limit {weights.max_cost}): observed "
                f"object at ({observations[i].centre[0]:.3f}, {observations[i].centre[1]:.3f}) "
                f"does not look like it", source=source, obj=specs[j].name, field="objects")
    unmatched = [i for i in range(n_obs) if i not in assigned]
    missing = [j for j in range(n_spec) if j not in assigned.values()]
    return assigned, unmatched, missing
