"""``GeneratorParams(difficulty="hard")``: cycles that force buffer moves, the paper's real-case
fill, the heaviest objects push-only, feasible by construction. All seeded; no timing."""
from __future__ import annotations

import numpy as np
import pytest

from planning.case import PUSH
from planning.case_io import dump_case
from planning.dependency_cycles import count_simple_cycles
from planning.errors import BadInputError
from planning.generator.density import density_scales, heaviest
from planning.generator.hard import HardParams, plan_cycles
from planning.generator.random_cases import (GeneratorParams, generate_case,
                                             generate_case_with_witness, nontrivial,
                                             params_from_meta, witness_from_meta)
from planning.generator.shapes import area, diameter, min_width
from planning.geometry import any_collision, inflate, inside_workspace
from planning.lower_bound import action_lower_bound, strongly_connected_components
from planning.motion.sweep import path_is_free
from planning.object_models import solid_volume
from planning.robust_dependency import robust_dependency_graph, robust_lower_bound
from planning.validator import validate_actions

HARD = GeneratorParams(difficulty="hard")
#: Planner inflation (m) the witness keeps along pushes and at placements.
PLANNER_MARGIN = 0.004
SIZES = (4, 6, 9)


@pytest.fixture(scope="module")
def hard_cases():
    return [generate_case_with_witness(n, seed, params=HARD) for n in SIZES for seed in (0, 1, 2)]


def fill(case) -> float:
    x0, x1, y0, y1 = case.workspace.bounds
    return sum(area(o.polygon) for o in case.objects) / ((x1 - x0) * (y1 - y0))


def replay_with_margin(case, actions) -> np.ndarray:
    """Replay keeping ``PLANNER_MARGIN`` from the others; returns the final state."""
    state = case.start.copy()
    for k, act in enumerate(actions):
        obj = case.objects[act.obj]
        assert act.kind in obj.primitives, k
        np.testing.assert_allclose(act.from_pose, state[act.obj], atol=1e-9)
        others = [case.objects[j].footprint(state[j]) for j in range(case.n) if j != act.obj]
        if act.kind == PUSH:
            assert path_is_free(obj.polygon, act.path, others, case.workspace.bounds,
                                margin=PLANNER_MARGIN), k
        else:
            poly = obj.footprint(act.to_pose)
            assert inside_workspace(poly, case.workspace.bounds), k
            grown = np.array([inflate(poly, PLANNER_MARGIN)], dtype=object)
            assert not any_collision(grown, others, area_tol=0.0)[0], k
        state = act.apply(state)
    return state


def test_hard_cases_are_feasible_by_construction(hard_cases):
    for case, witness in hard_cases:
        assert case.is_solved(replay_with_margin(case, witness))
        report = validate_actions(case, witness_from_meta(case))
        assert report.valid and report.solved, report.errors
        assert not case.at_goal(case.start).any()
        assert nontrivial(case)


def test_every_hard_case_has_a_cycle_that_forces_buffer_moves(hard_cases):
    hard = HardParams()
    for case, witness in hard_cases:
        bound = action_lower_bound(case)
        assert case.meta["lower_bound_actions"] == bound.actions == case.n + bound.mfvs
        robust = robust_lower_bound(case)    # cycles no placement within tolerance dodges
        assert robust.mfvs >= hard.min_mfvs(case.n) >= 1
        assert case.meta["robust_lower_bound_actions"] == robust.actions <= bound.actions
        assert count_simple_cycles(robust_dependency_graph(case))[0] >= 1
        assert len(witness) >= bound.actions


def test_a_push_only_object_is_on_a_robust_cycle(hard_cases):
    for case, _ in hard_cases:
        adj = robust_dependency_graph(case)
        assert any(case.objects[v].push_only for comp in strongly_connected_components(adj)
                   if len(comp) > 1 for v in comp), case.name


def test_hard_cases_need_more_actions_than_normal_ones():
    normal, hard, normal_robust, hard_robust = [], [], [], []
    for n in (6, 8):
        for seed in range(4):
            a, b = generate_case(n, seed), generate_case(n, seed, params=HARD)
            normal.append(a.meta["lower_bound_actions"] - n)
            hard.append(b.meta["lower_bound_actions"] - n)
            normal_robust.append(robust_lower_bound(a).mfvs)
            hard_robust.append(b.meta["robust_lower_bound_actions"] - n)
    assert min(hard) >= 1 and min(hard_robust) >= 1
    assert np.mean(hard) > np.mean(normal) + 0.5
    assert np.mean(hard_robust) > np.mean(normal_robust) + 1.0


def test_hard_objects_fill_the_table_like_the_papers_real_cases(hard_cases):
    hard = HardParams()
    lo, hi = hard.fill_range
    for case, _ in hard_cases:
        target = case.meta["generator"]["target_fill"]
        assert lo <= target <= hi
        assert fill(case) == pytest.approx(target, abs=2e-3)
        for o in case.objects:
            assert diameter(o.polygon) <= hard.max_diameter + 1e-4
            assert min_width(o.polygon) >= hard.min_width - 1e-4


def test_the_heaviest_objects_are_push_only(hard_cases):
    for case, _ in hard_cases:
        mass = np.array([area(o.polygon) * o.height for o in case.objects])
        push = np.array([o.push_only for o in case.objects])
        assert push.sum() == int(np.floor(0.4 * case.n + 0.5))
        assert mass[push].min() >= mass[~push].max()


def test_hard_meta_records_the_difficulty_and_regenerates(hard_cases):
    case, _ = hard_cases[0]
    assert case.meta["difficulty"] == "hard"
    assert case.meta["generator"]["params"]["difficulty"] == "hard"
    assert params_from_meta(case.meta) == HARD
    g = case.meta["generator"]
    again = generate_case(g["n_objects"], g["seed"], g["workspace"], name=case.name,
                          params=params_from_meta(case.meta))
    assert dump_case(again) == dump_case(case)
    assert generate_case(4, 0).meta["difficulty"] == "normal"
    assert "difficulty" not in generate_case(4, 0).meta["generator"]["params"]


def test_hard_is_deterministic():
    a, b = generate_case(7, 5, params=HARD), generate_case(7, 5, params=HARD)
    assert dump_case(a) == dump_case(b)
    assert dump_case(a) != dump_case(generate_case(7, 6, params=HARD))


def test_twenty_objects_and_mixed_models():
    case, witness = generate_case_with_witness(20, 3, params=HARD)
    assert case.n == 20 and case.is_solved(replay_with_margin(case, witness))
    assert robust_lower_bound(case).mfvs >= HardParams().min_mfvs(20) == 3
    mixed = GeneratorParams(difficulty="hard", models="mixed")
    case, witness = generate_case_with_witness(6, 2, params=mixed)
    assert {o.model_type for o in case.objects} == {"cylinder", "box", "bowl"}
    assert validate_actions(case, witness).solved
    mass = np.array([solid_volume(o) for o in case.objects])
    push = np.array([o.push_only for o in case.objects])
    assert mass[push].min() >= mass[~push].max()


def test_bad_hard_arguments():
    with pytest.raises(BadInputError, match="at least 2 objects"):
        generate_case(1, 0, params=HARD)
    with pytest.raises(BadInputError, match="difficulty"):
        GeneratorParams(difficulty="brutal")
    with pytest.raises(BadInputError, match="fill_range"):
        HardParams(fill_range=(0.4, 0.2))
    with pytest.raises(BadInputError, match="cycle_sizes"):
        HardParams(cycle_sizes=(1, 2), cycle_size_weights=(1.0, 1.0))


def test_density_scales():
    areas, diam, width = np.array([0.01, 0.02]), np.array([0.1, 0.2]), np.array([0.05, 0.1])
    f = density_scales(areas, diam, width, 0.06, min_side=0.03, max_diameter=0.32)
    assert np.sum(f ** 2 * areas) == pytest.approx(0.06)
    assert np.allclose(f, f[0])                                   # no bound active
    f = density_scales(areas, diam, width, 0.15, min_side=0.03, max_diameter=0.32)
    assert f[1] == pytest.approx(1.6) and f[0] > 1.6              # the long one is capped
    assert density_scales(areas, diam, width, 1.0, 0.03, 0.32) is None
    assert density_scales(areas, diam, width, 1e-4, 0.03, 0.32) is None


def test_heaviest():
    assert heaviest(np.array([1.0, 5.0, 3.0, 2.0, 4.0]), 0.4).tolist() == [False, True, False,
                                                                          False, True]
    assert heaviest(np.array([2.0, 1.0, 3.0, 0.5]), 0.4).sum() == 2   # floor(1.6 + 0.5)


def test_plan_cycles_groups():
    rng = np.random.default_rng(1)
    n = 12
    start = np.column_stack([rng.uniform(-0.3, 0.3, n), rng.uniform(-0.7, -0.3, n), np.zeros(n)])
    areas = rng.uniform(0.002, 0.02, n)
    push = np.arange(n) < 5
    hard = HardParams()
    groups = plan_cycles(rng, start, areas, push, hard, push_reach=0.35)
    members = [i for g in groups for i in g]
    assert len(members) == len(set(members)) and len(members) <= round(hard.cycle_share * n)
    for g in groups:
        assert 2 <= len(g) <= max(hard.cycle_sizes)
        if not push[g].all():
            assert not push[g[0]]                 # a liftable head when there is one
        for a, b in zip(g, g[1:]):
            if push[a] or push[b]:
                assert np.hypot(*(start[a, :2] - start[b, :2])) <= 0.35
