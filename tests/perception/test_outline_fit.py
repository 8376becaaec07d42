"""Regular shapes for built outlines and the symmetry decided with a margin
(:mod:`perception.outline_fit`), and the shape model that uses them."""
from __future__ import annotations

import numpy as np
import pytest
from shapely.geometry import Polygon

from perception.outline_fit import (OUTLINE_NOISE_MAX_M, SYMMETRY_MARGIN, boundary_distances,
                                    decide_symmetry, pattern_agrees, regularize, self_overlap)
from perception.shape_model import SYMMETRY_ORDERS, symmetry_order

THRESHOLD = 0.95


def _noisy_rectangle(seed: int = 3) -> Polygon:
    """A 60 x 24 mm rectangle traced as 11 vertices: its 4 corners cut or pushed and 7
    points along its sides, each off the true outline by up to about 1 mm, the
    perpendicular noise of a traced 2 mm-pixel outline."""
    rng = np.random.default_rng(seed)
    w, h = 0.030, 0.012
    pts = [(-w, -h), (-0.01, -h), (0.012, -h), (w, -h), (w, 0.0), (w, h), (0.015, h),
           (-0.005, h), (-0.02, h), (-w, h), (-w, 0.001)]
    out = []
    for x, y in pts:
        nx = 0.0 if abs(abs(x) - w) > 1e-9 else np.sign(x)
        ny = 0.0 if abs(abs(y) - h) > 1e-9 else np.sign(y)
        d = rng.uniform(-0.0011, 0.0011)
        out.append((x + nx * d, y + ny * d))
    return Polygon(out)


def _l_shape() -> Polygon:
    return Polygon([(0, 0), (0.08, 0), (0.08, 0.03), (0.03, 0.03), (0.03, 0.07), (0, 0.07)])


def test_a_rectangle_traced_as_11_noisy_vertices_is_a_rectangle_with_symmetry_2():
    traced = _noisy_rectangle()
    assert len(traced.exterior.coords) - 1 == 11
    half = self_overlap(traced, 180.0)
    # the case: just under the plain threshold, which calls it not symmetric
    assert THRESHOLD - SYMMETRY_MARGIN <= half < THRESHOLD
    assert symmetry_order(np.asarray(traced.exterior.coords)[:-1], THRESHOLD) == 1
    regular = regularize(traced)
    assert regular.kind == "rectangle" and regular.symmetry == 2
    assert len(regular.polygon.exterior.coords) - 1 == 4
    assert regular.max <= OUTLINE_NOISE_MAX_M
    true = Polygon([(-0.03, -0.012), (0.03, -0.012), (0.03, 0.012), (-0.03, 0.012)])
    # the fitted rectangle is nearer the truth than the traced outline
    assert boundary_distances(regular.polygon, true)[0] < boundary_distances(traced, true)[0]
    assert decide_symmetry(traced, regular, THRESHOLD, SYMMETRY_ORDERS) == (2, "shape")


def test_an_l_shape_is_not_symmetric_and_not_a_rectangle():
    rng = np.random.default_rng(0)
    v = np.asarray(_l_shape().exterior.coords)[:-1] + rng.normal(0.0, 0.0005, (6, 2))
    traced = Polygon(v)
    regular = regularize(traced)
    assert regular.kind not in ("rectangle", "circle") and regular.symmetry is None
    assert decide_symmetry(traced, regular, THRESHOLD, SYMMETRY_ORDERS) == (1, "overlap")


def test_a_noisy_circle_is_a_circle_with_symmetry_36():
    rng = np.random.default_rng(1)
    t = np.linspace(0, 2 * np.pi, 40, endpoint=False)
    r = 0.04 + rng.uniform(-0.0008, 0.0008, t.size)
    traced = Polygon(np.stack([r * np.cos(t), r * np.sin(t)], axis=1))
    regular = regularize(traced)
    assert regular.kind == "circle" and regular.symmetry == 36
    assert decide_symmetry(traced, regular, THRESHOLD, SYMMETRY_ORDERS)[0] == 36


def test_clear_overlaps_decide_before_the_shape():
    """Above the band a rotation is a symmetry whatever the regular shape; a near-square
    rectangle (sides 50 and 44 mm) is 2-fold, not 4-fold."""
    rect = Polygon([(0, 0), (0.05, 0), (0.05, 0.044), (0, 0.044)])
    regular = regularize(rect)
    assert regular.kind == "rectangle" and regular.symmetry == 2
    assert self_overlap(rect, 90.0) < THRESHOLD - SYMMETRY_MARGIN
    assert decide_symmetry(rect, regular, THRESHOLD, SYMMETRY_ORDERS) == (2, "overlap")


def test_a_pattern_decides_only_where_the_top_has_one():
    mask = np.zeros((60, 60), bool)
    mask[10:50, 15:45] = True
    plain = np.zeros((60, 60, 3), np.uint8)
    plain[mask] = (200, 40, 40)
    assert pattern_agrees(mask, plain, 2) is None            # one colour: cannot tell
    half = plain.copy()
    half[10:30, 15:45] = (40, 40, 200)                       # one end blue, one end red
    assert pattern_agrees(mask, half, 2) is False
    stripe = plain.copy()
    stripe[27:33, 15:45] = (40, 40, 200)                     # a band across the middle
    assert pattern_agrees(mask, stripe, 2) is True


def test_the_pattern_decides_in_the_band_when_the_shape_cannot():
    """An outline in the ambiguous band that no regular shape explains: undecided (no
    symmetry) without colour evidence; a pattern that agrees with the half turn makes
    it 2-fold, one that does not keeps it 1."""
    traced = _noisy_rectangle()
    regular = regularize(traced, rms=1e-5, max_d=1e-5)      # nothing fits this tightly
    assert regular.kind == "traced"
    assert decide_symmetry(traced, regular, THRESHOLD, SYMMETRY_ORDERS) == (1, "undecided")
    mask = np.zeros((60, 60), bool)
    mask[10:50, 15:45] = True
    stripe = np.zeros((60, 60, 3), np.uint8)
    stripe[mask] = (200, 40, 40)
    stripe[27:33, 15:45] = (40, 40, 200)
    assert decide_symmetry(traced, regular, THRESHOLD, SYMMETRY_ORDERS, mask, stripe) \
        == (2, "pattern")
    half = stripe.copy()
    half[10:30, 15:45] = (40, 40, 200)
    assert decide_symmetry(traced, regular, THRESHOLD, SYMMETRY_ORDERS, mask, half)[0] == 1


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_regularized_outlines_stay_within_the_noise(seed):
    traced = _noisy_rectangle(seed)
    regular = regularize(traced)
    r, m = boundary_distances(regular.polygon, traced)
    assert m <= OUTLINE_NOISE_MAX_M + 1e-9 and regular.polygon.is_valid
