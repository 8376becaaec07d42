"""Cutting a region of touching look-alike objects with the case's footprints."""
from __future__ import annotations

from types import SimpleNamespace

import cv2
import numpy as np
from matplotlib.path import Path as MplPath

from perception.heightmap import Grid
from perception.model_split import split_region
from perception.pipeline import _split_merged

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


#: IoU a cut piece must reach with the object it stands for on a clean region (the
#: one-pixel rasterisation differences between the truth and the templates stay under).
PIECE_IOU = 0.9
#: On a ragged region: the share of its object a piece must hold, and the most of the
#: other object it may hold (the ragged band itself goes to either piece).
PIECE_RECALL = 0.95
PIECE_LEAK = 0.05


def _piece_ious(pieces, truths):
    """Per true mask (ascending), the best IoU of a piece with it."""
    return sorted(max((p & t).sum() / (p | t).sum() for p in pieces) for t in truths)


def _noisy(mask, seed, width_px=2, share=0.5):
    """``mask`` with a ragged outline: each pixel within ``width_px`` outside it joins it
    with probability ``share`` (seeded), as a noisy depth camera's footprints do; pixels
    left unconnected to it are dropped (a region is one 8-connected piece)."""
    k = np.ones((2 * width_px + 1, 2 * width_px + 1), np.uint8)
    band = cv2.dilate(mask.astype(np.uint8), k).astype(bool) & ~mask
    out = mask | (band & (np.random.default_rng(seed).random(mask.shape) < share))
    _, labels = cv2.connectedComponents(out.astype(np.uint8), connectivity=8)
    return np.isin(labels, np.unique(labels[mask]))


def _assert_cut_apart(pieces, a, b, label):
    """Two pieces, each holding its object (``PIECE_RECALL``) and little of the other
    (``PIECE_LEAK``)."""
    assert len(pieces) == 2, label
    for t, other in ((a, b), (b, a)):
        p = max(pieces, key=lambda p: (p & t).sum())
        assert (p & t).sum() >= PIECE_RECALL * t.sum(), label
        assert (p & other).sum() <= PIECE_LEAK * other.sum(), label


def test_noisy_pair_is_cut_although_a_larger_footprint_fits_inside():
    """A 20 x 10 cm box with a 6 cm cube against its end, the outline ragged: a 23 x 10
    cm footprint lies 94 % inside that region. Placing the largest footprint that fits
    first took it and kept the region whole; the pair explains the region better."""
    box, cube, long_box = _rect(0.20, 0.10), _rect(0.06, 0.06), _rect(0.23, 0.10)
    yaw = 0.4
    c, s = np.cos(yaw), np.sin(yaw)
    a = _mask(box, [0.18, -0.15, yaw])
    b = _mask(cube, [0.18 + 0.13 * c, -0.15 + 0.13 * s, yaw])
    for seed in range(3):
        region = _noisy(a | b, seed)
        pieces = split_region(region, [long_box, box, cube], GRID.pixel_size, 2)
        _assert_cut_apart(pieces, a, b, seed)
        assert not (pieces[0] & pieces[1]).any() and ((pieces[0] | pieces[1]) == region).all()


def test_l_shape_and_the_square_in_its_notch_are_cut_at_any_yaw():
    """The L is placed first and shares a pixel or two with the square (rasterisation):
    the square then lies under 93 % on what the L left, which stopped the old search;
    and an L turned past 180 degrees is not an L turned by less (no point symmetry)."""
    ell = np.array([[-0.03, -0.05], [0.05, -0.05], [0.05, -0.02], [0.0, -0.02], [0.0, 0.06],
                    [-0.03, 0.06]])
    notch = np.array([0.02, 0.0]) - ell.mean(axis=0)     # the square's centre, L frame
    ell = ell - ell.mean(axis=0)
    sq = _rect(0.04, 0.04)
    for deg in (20.0, 100.0, 200.0, 290.0):
        yaw = np.radians(deg)
        c, s = np.cos(yaw), np.sin(yaw)
        a = _mask(ell, [0.2, -0.15, yaw])
        b = _mask(sq, [0.2 + c * notch[0] - s * notch[1], -0.15 + s * notch[0] + c * notch[1],
                       yaw])
        pieces = split_region(a | b, [ell, sq], GRID.pixel_size, 2)
        assert len(pieces) == 2, deg
        assert _piece_ious(pieces, (a, b))[0] > PIECE_IOU, deg


def test_boxes_a_centimetre_apart_with_the_gap_closed_are_cut():
    """As on the simulated D455's frames: two boxes 1 cm apart, the occluded gap between
    them closed into their region, the outline ragged. The 8.5 x 10 cm box lies more
    inside that region turned by 90 degrees (99.7 %) than at its true yaw (98.5 %), and
    placed so it leaves the other box too little room: the cut must find the yaws at
    which the two tile the region, not the first placement that fits."""
    a_poly, b_poly = _rect(0.085, 0.10), _rect(0.066, 0.117)
    pool = [_rect(0.12, 0.15), a_poly, b_poly, _rect(0.06, 0.05)]
    centre, apart = np.array([0.12, -0.15]), 0.085 / 2 + 0.01 + 0.066 / 2
    for seed in range(4):
        yaw = 0.03 * seed
        u = np.array([np.cos(yaw), np.sin(yaw)])
        a = _mask(a_poly, [*centre, yaw])
        b = _mask(b_poly, [*(centre + apart * u), yaw])
        gap = _mask(_rect(0.012, 0.08), [*(centre + (0.085 / 2 + 0.005) * u), yaw])
        region = _noisy(a | b | gap, seed)
        pieces = split_region(region, pool, GRID.pixel_size, 2)
        _assert_cut_apart(pieces, a, b, seed)


def test_only_the_best_cuts_are_kept_when_more_regions_could_be_cut():
    """One object short, two regions that each cut in two (a made-up scene: the same box
    and cube twice): the cut that gains most over one footprint (the clean region's) is
    kept and the other region stays whole, instead of dropping every cut because four
    pieces are one too many."""
    box, cube, long_box = _rect(0.20, 0.10), _rect(0.06, 0.06), _rect(0.23, 0.10)

    def pair(x, y):
        return _mask(box, [x, y, 0.0]) | _mask(cube, [x + 0.13, y, 0.0])

    clean, ragged = pair(0.14, -0.07), _noisy(pair(0.14, -0.22), 0, width_px=3, share=0.7)
    case = SimpleNamespace(n=3, objects=[SimpleNamespace(polygon=p)
                                         for p in (box, cube, long_box)])
    out = _split_merged([clean, ragged], case, GRID, min_area=5e-4)
    assert len(out) == 3
    assert (out[2] == ragged).all() and ((out[0] | out[1]) == clean).all()
