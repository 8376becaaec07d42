"""Hungarian assignment of observations to case objects and its errors."""
from __future__ import annotations

import numpy as np
import pytest

from perception.errors import ObjectCountError
from perception.matching import Observation, match_objects
from planning.case import ObjectSpec


def _spec(name, w, d, h, color):
    poly = np.array([[-w / 2, -d / 2], [w / 2, -d / 2], [w / 2, d / 2], [-w / 2, d / 2]])
    return ObjectSpec(name=name, primitives=("pick_place",), polygon=poly, height=h,
                      symmetry=2, color=color)


SPECS = [_spec("red", 0.10, 0.05, 0.05, (0.9, 0.2, 0.2)),
         _spec("blue", 0.10, 0.05, 0.05, (0.2, 0.3, 0.9)),       # same shape, other colour
         _spec("tall", 0.08, 0.08, 0.09, (0.5, 0.5, 0.5)),
         _spec("slab", 0.20, 0.12, 0.03, (0.3, 0.8, 0.3))]


def _obs(spec, rng, shade=0.7):
    ext = np.sort(np.ptp(spec.polygon, axis=0)) * rng.uniform(0.97, 1.03, 2)
    return Observation(area=ext[0] * ext[1], extents=ext,
                       height=spec.height + rng.normal(0, 0.002),
                       color=np.array(spec.color) * shade, centre=rng.uniform(-0.3, 0.3, 2))


def test_assignment_finds_every_object_under_shading():
    rng = np.random.default_rng(0)
    order = [2, 0, 3, 1]
    obs = [_obs(SPECS[j], rng) for j in order]
    assigned, unmatched, missing = match_objects(obs, SPECS)
    assert assigned == {i: j for i, j in enumerate(order)}
    assert unmatched == [] and missing == []


def test_missing_object_is_named():
    rng = np.random.default_rng(1)
    obs = [_obs(SPECS[j], rng) for j in (0, 2, 3)]
    with pytest.raises(ObjectCountError) as info:
        match_objects(obs, SPECS, source="frame_7")
    assert "object 'blue'" in info.value.one_line() and "frame_7" in info.value.one_line()


def test_extra_object_is_located():
    rng = np.random.default_rng(2)
    obs = [_obs(s, rng) for s in SPECS] + [_obs(SPECS[2], rng)]
    with pytest.raises(ObjectCountError, match="extra object"):
        match_objects(obs, SPECS)


def test_non_strict_reports_missing():
    rng = np.random.default_rng(3)
    obs = [_obs(SPECS[j], rng) for j in (3, 1)]
    assigned, unmatched, missing = match_objects(obs, SPECS, strict=False)
    assert assigned == {0: 3, 1: 1} and missing == [0, 2]


def test_identical_copies_go_to_the_nearest_reference():
    twin = [_spec("a", 0.10, 0.05, 0.05, (0.5, 0.5, 0.5)), _spec("b", 0.10, 0.05, 0.05, (0.5, 0.5, 0.5))]
    rng = np.random.default_rng(4)
    obs = [_obs(twin[0], rng), _obs(twin[1], rng)]
    obs = [Observation(o.area, o.extents, o.height, o.color, np.array(c))
           for o, c in zip(obs, [(0.3, -0.4), (-0.2, -0.6)])]
    ref = np.array([[-0.19, -0.61, 0.0], [0.31, -0.41, 1.0]])
    assigned, _, _ = match_objects(obs, twin, reference=ref)
    assert assigned == {0: 1, 1: 0}
    assigned, _, _ = match_objects(obs, twin, reference=ref[::-1])
    assert assigned == {0: 0, 1: 1}
