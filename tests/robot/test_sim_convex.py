"""Convex decomposition of case polygons."""
from __future__ import annotations

import numpy as np
from shapely.geometry import Polygon
from shapely.ops import unary_union

from robot.sim.convex import convex_pieces

L_SHAPE = np.array([[0, 0], [0.1, 0], [0.1, 0.03], [0.03, 0.03], [0.03, 0.1], [0, 0.1]])
STAR = np.array([[np.cos(a) * r, np.sin(a) * r] for a, r in
                 zip(np.linspace(0, 2 * np.pi, 10, endpoint=False), [0.1, 0.04] * 5)])


def test_convex_polygon_is_one_piece():
    square = np.array([[0, 0], [0.1, 0], [0.1, 0.1], [0, 0.1]])
    pieces = convex_pieces(square)
    assert len(pieces) == 1 and np.isclose(Polygon(pieces[0]).area, 0.01)


def test_concave_pieces_are_convex_and_cover_the_polygon():
    for poly in (L_SHAPE, STAR, L_SHAPE[::-1]):
        pieces = [Polygon(p) for p in convex_pieces(poly)]
        assert len(pieces) >= 2
        for p in pieces:
            assert p.is_valid and np.isclose(p.convex_hull.area, p.area)
        union = unary_union(pieces)
        assert np.isclose(union.area, Polygon(poly).area, rtol=1e-9)
        assert np.isclose(sum(p.area for p in pieces), Polygon(poly).area, rtol=1e-9)
    assert len(convex_pieces(L_SHAPE)) == 2
