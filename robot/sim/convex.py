"""Convex decomposition of simple polygons (for PyBullet's convex collision meshes).

A polygon ``(m, 2)`` (metres, object frame) is triangulated with shapely's constrained
Delaunay triangulation, then adjacent pieces are merged greedily while their union stays
convex (Hertel-Mehlhorn style). Convex input comes back as one piece.
"""
from __future__ import annotations

import numpy as np
import shapely
from shapely.geometry import Polygon

#: Relative area slack when testing whether a union of pieces is convex.
CONVEX_AREA_RTOL = 1e-9


def _is_convex(poly: Polygon) -> bool:
    return poly.convex_hull.area <= poly.area * (1.0 + CONVEX_AREA_RTOL) + 1e-14


def _ccw_coords(poly: Polygon) -> np.ndarray:
    poly = shapely.geometry.polygon.orient(poly, 1.0)
    return np.asarray(poly.exterior.coords, dtype=float)[:-1]


def convex_pieces(polygon) -> list[np.ndarray]:
    """Convex pieces covering ``polygon``: a list of ``(k, 2)`` counter-clockwise arrays."""
    poly = Polygon(np.asarray(polygon, dtype=float)).buffer(0)
    if poly.geom_type != "Polygon" or poly.area <= 0:
        raise ValueError("polygon must be simple with a positive area")
    if _is_convex(poly):
        return [_ccw_coords(poly.convex_hull)]
    tris = list(shapely.constrained_delaunay_triangles(poly).geoms)
    pieces = [t for t in tris if t.area > 1e-14]
    merged = True
    while merged:
        merged = False
        for i in range(len(pieces)):
            for j in range(i + 1, len(pieces)):
                shared = pieces[i].intersection(pieces[j])
                if shared.length <= 1e-12:
                    continue  # not edge-adjacent
                union = shapely.union(pieces[i], pieces[j]).buffer(0)
                if union.geom_type == "Polygon" and _is_convex(union):
                    pieces[i] = union.convex_hull
                    del pieces[j]
                    merged = True
                    break
            if merged:
                break
    return [_ccw_coords(p) for p in pieces]
