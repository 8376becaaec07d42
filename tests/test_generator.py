"""The random case generator: determinism, distribution rules, witness validity, filter."""
from __future__ import annotations

import numpy as np
import pytest
import yaml
from shapely.geometry import Point, Polygon

from planning.actions import Action
from planning.case import PAPER_WORKSPACE, PICK_PLACE, PUSH
from planning.case_io import builtin_case_names, case_from_dict, dump_case, resolve_case
from planning.errors import BadInputError
from planning.generator.random_cases import (GeneratorParams, generate_case,
                                             generate_case_with_witness, generate_cases,
                                             is_push_only, nontrivial, params_from_meta,
                                             witness_from_meta)
from planning.generator.shapes import (FAMILIES, area, diameter, is_convex, min_width,
                                       sample_footprint)
from planning.geometry import any_collision, inflate, inside_workspace
from planning.lower_bound import dependency_graph
from planning.motion.sweep import path_is_free
from planning.validator import validate_actions

#: Planner inflation (m) the witness must respect along pushes and at placements.
PLANNER_MARGIN = 0.004

SIZES = (2, 4, 6, 9)


@pytest.fixture(scope="module")
def generated():
    """A few cases with their witnesses, generated once for the module."""
    return [generate_case_with_witness(n, seed) for n in SIZES for seed in (0, 1)]


def replay_witness(case, actions: list[Action]) -> np.ndarray:
    """Replay with the planners' margin; returns the final state, asserts every step."""
    state = case.start.copy()
    bounds = case.workspace.bounds
    for k, act in enumerate(actions):
        obj = case.objects[act.obj]
        assert act.kind in obj.primitives, k
        np.testing.assert_allclose(act.from_pose, state[act.obj], atol=1e-9)
        others = [case.objects[j].footprint(state[j]) for j in range(case.n) if j != act.obj]
        if act.kind == PUSH:
            assert path_is_free(obj.polygon, act.path, others, bounds, margin=PLANNER_MARGIN), k
        else:
            poly = obj.footprint(act.to_pose)
            assert inside_workspace(poly, bounds), k
            grown = inflate(poly, PLANNER_MARGIN)
            assert not any_collision(np.array([grown], dtype=object), others, area_tol=0.0)[0], k
        state = act.apply(state)
    return state


def test_same_seed_same_case():
    a, b = generate_case(6, 11), generate_case(6, 11)
    assert dump_case(a) == dump_case(b)
    assert dump_case(a) != dump_case(generate_case(6, 12))


def test_generate_cases_counts_names_and_independence_of_count():
    three = generate_cases(4, 3, seed=5)
    assert [c.n for c in three] == [4, 4, 4]
    assert len({c.name for c in three}) == 3
    two = generate_cases(4, 2, seed=5)
    assert [dump_case(c) for c in two] == [dump_case(c) for c in three[:2]]
    assert generate_cases(4, 0, seed=5) == []


def test_regenerate_from_meta():
    case = generate_cases(5, 1, seed=3)[0]
    g = case.meta["generator"]
    again = generate_case(g["n_objects"], g["seed"], g["workspace"], name=case.name,
                          params=params_from_meta(case.meta))
    assert dump_case(again) == dump_case(case)


def test_round_trip_through_yaml_is_valid(generated):
    for case, _ in generated:
        back = case_from_dict(yaml.safe_load(dump_case(case)), source=case.name)
        np.testing.assert_allclose(back.start, case.start)
        np.testing.assert_allclose(back.goal, case.goal)
        assert back.meta["witness_actions"] == len(case.meta["witness"])


def test_distribution_rules(generated):
    params = GeneratorParams()
    lo, hi = params.diameter_range
    for case, _ in generated:
        for obj in case.objects:
            d = diameter(obj.polygon)
            assert lo - 1e-4 <= d <= hi + 1e-4
            assert min_width(obj.polygon) >= params.min_side - 1e-4
            assert params.height_range[0] <= obj.height <= params.height_range[1]
            assert obj.push_only == is_push_only(area(obj.polygon), obj.height, d, params)
            assert obj.primitives == ((PUSH,) if obj.push_only else (PICK_PLACE,))
            assert obj.color is not None
            # The suction point (origin) lies inside the footprint.
            assert Polygon(obj.polygon).contains(Point(0.0, 0.0))


def test_push_only_share_is_realistic():
    cases = generate_cases(6, 8, seed=21)
    share = np.mean([o.push_only for c in cases for o in c.objects])
    assert 0.25 <= share <= 0.6


def test_push_only_rule():
    p = GeneratorParams()
    assert not is_push_only(0.005, 0.05, 0.12, p)          # 0.15 kg
    assert is_push_only(0.02, 0.05, 0.18, p)               # 0.6 kg
    assert is_push_only(0.005, 0.03, 0.25, p)              # too long to lift


@pytest.mark.parametrize("family", FAMILIES)
def test_every_family_is_simple_and_of_its_kind(family):
    rng = np.random.default_rng(4)
    for _ in range(10):
        v = sample_footprint(rng, family, rng.uniform(0.05, 0.3))
        if family in ("rect", "ellipse", "convex"):
            assert is_convex(v)
        else:
            assert not is_convex(v)
        if family == "ellipse":
            assert 16 <= len(v) <= 24


def test_witness_replays_to_the_goal(generated):
    for case, witness in generated:
        assert len(witness) >= case.n
        assert {a.obj for a in witness} == set(range(case.n))
        final = replay_witness(case, witness)
        assert case.is_solved(final)
        assert not case.at_goal(case.start).any()
        report = validate_actions(case, witness)
        assert report.valid and report.solved, report.errors


def test_start_and_goal_keep_clearance(generated):
    clearance = GeneratorParams().clearance
    for case, _ in generated:
        for state in (case.start, case.goal):
            polys = case.footprints(state)
            for i in range(case.n):
                for j in range(i + 1, case.n):
                    assert polys[i].distance(polys[j]) >= clearance - 1e-5


def test_nontriviality_filter_holds(generated):
    for case, _ in generated:
        adj = dependency_graph(case, case.start)
        assert adj.sum() >= max(1, case.n // 3)
        assert 2 * adj.any(axis=1).sum() >= case.n
        assert nontrivial(case)
        assert case.meta["lower_bound_actions"] >= case.n


def test_twelve_objects_and_another_workspace():
    case, witness = generate_case_with_witness(12, 2)
    assert case.n == 12 and case.is_solved(replay_witness(case, witness))
    ws = (0.0, 0.6, 0.0, 0.4)
    small = generate_case(4, 2, workspace=ws)
    assert small.workspace.bounds == ws


def test_bad_arguments():
    with pytest.raises(BadInputError):
        generate_case(0, 1)
    with pytest.raises(BadInputError):
        generate_case(3, -1)
    with pytest.raises(BadInputError):
        generate_case(3, 1, workspace=(0.0, 0.0, 0.0, 1.0))
    with pytest.raises(BadInputError, match="fewer objects"):
        generate_case(12, 1, workspace=(0.0, 0.3, 0.0, 0.2),
                      params=GeneratorParams(max_attempts=3))


@pytest.mark.parametrize("name", ["demo", "gen_6_a", "gen_8_a", "gen_10_a"])
def test_packaged_cases_load_and_their_witness_is_valid(name):
    assert name in builtin_case_names()
    case = resolve_case(name)
    assert case.meta["source"] == "planning.generator"
    witness = witness_from_meta(case)
    assert case.is_solved(replay_witness(case, witness))
    assert nontrivial(case)


def test_demo_case_shape():
    case = resolve_case("demo")
    assert case.n == 5
    assert sum(o.push_only for o in case.objects) == 2
    assert not all(is_convex(o.polygon) for o in case.objects)
    assert case.meta["lower_bound_actions"] > case.n


def test_workspace_default_is_the_papers():
    assert generate_case(3, 0).workspace.bounds == PAPER_WORKSPACE
