"""Cutting a region of touching look-alike objects with the case's footprints."""
from __future__ import annotations

import numpy as np
from matplotlib.path import Path as MplPath

from perception.heightmap import Grid
from perception.model_split import split_region

GRID = Grid.over((0.0, 0.4, -0.3, 0.0), 0.002)


def _rect(w, d):
    return np.array([[-w / 2, -d / 2], [w / 2, -d / 2], [w / 2, d / 2], [-w / 2, d / 2]])


def _mask(poly, pose):
    c, s = np.cos(pose[2]), np.sin(pose[2])
    world = poly @ np.array([[c, s], [-s, c]]) + pose[:2]
    rc = np.stack(np.meshgrid(np.arange(GRID.rows), np.arange(GRID.cols), indexing="ij"), -1)
    return MplPath(world).contains_points(GRID.pixel_to_world(rc.reshape(-1, 2))).reshape(GRID.shape)


def test_square_and_bar_are_cut_apart():
    sq, bar = _rect(0.08, 0.08), _rect(0.12, 0.05)
    a, b = _mask(sq, [0.15, -0.15, 0.3]), None
    # The bar against the square's +x face, along the square's axes.
    c, s = np.cos(0.3), np.sin(0.3)
    b = _mask(bar, [0.15 + 0.10 * c, -0.15 + 0.10 * s, 0.3])
    pieces = split_region(a | b, [bar, sq, _rect(0.03, 0.03)], GRID.pixel_size, 3)
    assert len(pieces) == 2
    ious = sorted(max((p & t).sum() / (p | t).sum() for p in pieces) for t in (a, b))
    assert ious[0] > 0.9
    assert not (pieces[0] & pieces[1]).any() and ((pieces[0] | pieces[1]) == (a | b)).all()


def test_single_object_region_is_kept_whole():
    sq = _rect(0.08, 0.08)
    m = _mask(sq, [0.2, -0.15, 0.7])
    pieces = split_region(m, [sq, _rect(0.03, 0.03)], GRID.pixel_size, 2)
    assert len(pieces) == 1 and (pieces[0] == m).all()
