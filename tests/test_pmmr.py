"""PMMR: tree statistics, rewards, determinism, solving, real parallel workers."""
from __future__ import annotations

import math
import multiprocessing as mp

import numpy as np
import pytest

from planning.case_io import resolve_case
from planning.pmmr.rollout import RewardModel, theta_sim
from planning.pmmr.search import PMMRParams, plan_pmmr
from planning.pmmr.tree import (Node, add_virtual, backpropagate, best_child_by_ucb,
                                best_root_child, should_widen, ucb)
from planning.validator import validate_actions


def node(visits=0, virtual=0, rewards=()):
    n = Node(state=np.zeros((1, 3)), depth=0, cost=0.0, at_goal=np.array([False]), solved=False)
    for r in rewards:
        n.visits += 1
        n.add_reward(r, top_k=100)
    n.virtual = virtual
    return n


def test_ucb_with_virtual_visits_hand_computed():
    parent = node()
    parent.visits, parent.virtual = 10, 2
    a = node(rewards=[1.0, 0.5, 0.0, 0.5])  # N = 4, Q = 0.5
    a.virtual = 1
    expected = 0.5 * 4 / 5 + 1.5 * math.sqrt(2 * math.log(12) / 5)
    assert ucb(a, parent, 1.5) == pytest.approx(expected)
    assert ucb(node(), parent, 1.5) == math.inf


def test_virtual_visits_steer_selection_away():
    parent = node()
    parent.visits = 20
    a, b = node(rewards=[1.0] * 5), node(rewards=[0.9] * 5)
    parent.children = [a, b]
    assert best_child_by_ucb(parent, 1.5)[0] is a
    a.virtual = 5  # five simulations in flight below a
    assert best_child_by_ucb(parent, 1.5)[0] is b


def test_top_k_q_keeps_best_rewards():
    n = node()
    for r in [0.1, 0.9, 0.5, 0.7, 0.3]:
        n.add_reward(r, top_k=3)
    assert sorted(n.top) == [0.5, 0.7, 0.9]
    assert n.q == pytest.approx((0.5 + 0.7 + 0.9) / 3)


def test_backpropagate_and_virtual_bookkeeping():
    root, child = node(), node()
    path = [root, child]
    add_virtual(path)
    assert root.virtual == child.virtual == 1
    backpropagate(path, [0.4, 0.6], top_k=100, virtual=True)
    assert root.virtual == child.virtual == 0
    assert root.visits == child.visits == 2 and child.q == pytest.approx(0.5)
    root.children = [child, node(rewards=[0.2])]
    assert best_root_child(root) is child


def test_widening_rules():
    parent = node()
    parent.visits = 4
    assert should_widen(parent, 1.5, 0.7, widen_k=0)  # no children yet
    parent.children = [node(rewards=[5.0] * 4)]
    # the release's rule: a child far better than the first-play value stops widening
    assert not should_widen(parent, 1.5, 0.7, widen_k=0)
    # progressive widening: ceil(2 * (4 + 1) ** 0.5) = 5 children allowed at N = 4
    assert should_widen(parent, 1.5, 0.7, widen_k=2.0, widen_alpha=0.5)
    parent.children = [node() for _ in range(5)]
    assert not should_widen(parent, 1.5, 0.7, widen_k=2.0, widen_alpha=0.5)
    parent.exhausted = True
    assert not should_widen(parent, 1.5, 0.7, widen_k=0)


def test_reward_values_hand_computed(small_case):
    # objects a, b pick-n-place (0.7), slab push-only (0.77); root: nothing at goal
    rm = RewardModel.for_root(small_case, np.array([False, False, False]))
    assert rm.object_rewards.tolist() == pytest.approx([0.7, 0.7, 0.77])
    assert rm.goal_reward == pytest.approx(2 * 0.7 * 3) and rm.base_reward == 0.0
    assert rm.state_reward(np.array([True, False, True]), 0.6) == pytest.approx(1.47 - 0.6)
    assert rm.state_reward(np.array([True, True, True]), 1.5) == pytest.approx(4.2 - 1.5)
    assert rm.state_reward(np.array([False, False, False]), 0.3) == 0.0
    with_base = RewardModel.for_root(small_case, np.array([True, False, False]))
    assert with_base.base_reward == pytest.approx(0.7)
    assert with_base.state_reward(np.array([True, True, False]), 0.3) == pytest.approx(1.4 - 0.3 - 0.7)
    # max(beta * max earlier, last) * gamma^m
    assert rm.rollout_return([0.0, 1.0, 0.2], 3) == pytest.approx(max(0.5, 0.2) * 0.9 ** 3)
    assert rm.rollout_return([0.0, 0.3, 1.2], 2) == pytest.approx(1.2 * 0.81)


def test_theta_sim_profile():
    assert theta_sim(0) == 0.2 and theta_sim(1) == 0.2
    assert theta_sim(3) == pytest.approx(-0.106 + 0.693 - 0.117)
    assert theta_sim(9) == pytest.approx(-0.106 + 2.079 - 1.053)
    assert theta_sim(17) == 0.2


def test_solves_small_case_with_valid_plan(small_case):
    plan = plan_pmmr(small_case, PMMRParams(seed=0, iterations=150, budget_s=30))
    report = validate_actions(small_case, plan.actions)
    assert report.valid, report.errors
    assert plan.solved and report.solved


def test_deterministic_with_one_worker_and_iterations():
    case = resolve_case("demo")
    params = PMMRParams(seed=3, iterations=60, budget_s=60)
    a, b = plan_pmmr(case, params), plan_pmmr(case, params)
    assert [(x.kind, x.obj) for x in a.actions] == [(y.kind, y.obj) for y in b.actions]
    for x, y in zip(a.actions, b.actions):
        assert np.array_equal(x.path, y.path)
    assert a.extra["simulations"] == b.extra["simulations"]


def test_parallel_run_uses_workers_and_leaves_none_behind():
    case = resolve_case("demo")
    before = set(p.pid for p in mp.active_children())
    plan = plan_pmmr(case, PMMRParams(seed=1, workers=2, iterations=80, budget_s=30))
    report = validate_actions(case, plan.actions)
    assert report.valid and plan.solved, report.errors
    assert plan.extra["worker_pids"] >= 2
    assert set(p.pid for p in mp.active_children()) == before


def test_a_valid_incumbent_warm_starts_the_search(small_case):
    from planning.astar import AStarParams, plan_astar

    reference = plan_astar(small_case, AStarParams(weights=(1.0,), pools=(2,)))
    assert reference.solved
    moves = tuple((a.obj, tuple(a.path[-1])) for a in reference.actions)
    plan = plan_pmmr(small_case, PMMRParams(iterations=4, max_actions=1, incumbent=moves))
    # the incumbent is taken as the best complete plan, so the plan is at least as short
    assert plan.extra.get("incumbent_adopted") == 1
    assert plan.solved and len(plan.actions) <= len(reference.actions)
    assert validate_actions(small_case, plan.actions).valid


def test_an_incumbent_that_no_longer_solves_is_ignored(small_case):
    wrong = ((0, (0.5, 0.05, 0.0)),)  # moves one object somewhere: does not solve the case
    plan = plan_pmmr(small_case, PMMRParams(iterations=4, max_actions=1, incumbent=wrong))
    assert "incumbent_adopted" not in plan.extra
    assert validate_actions(small_case, plan.actions).valid


# ------------------------------------------------------------ targeted action set
def test_rollout_scene_without_margin_rejects_containment(small_case):
    """A pose whose footprint contains (or lies inside) another object's is not free, even
    with margin 0 (shapely's ``overlaps`` predicate is False for containment)."""
    from planning.pmmr.rollout_scene import RolloutScene

    scene = RolloutScene(small_case, small_case.start, margin=0.0)
    inside = small_case.start[0].copy()          # the slab (12 x 8 cm) over box a (6 x 6 cm)
    assert not scene.free(2, inside[None])[0]
    touching = small_case.start[0] + (0.09, 0.0, 0.0)  # slab edge meets a's edge: not overlap
    assert scene.free(2, touching[None])[0]


def test_targeted_rollouts_reach_the_goal_and_respect_the_bound(small_case):
    from planning.pmmr.rollout import rollouts
    from planning.pmmr.targeted_rollout import targeted_checker
    from planning.robust_dependency import robust_lower_bound

    checker = targeted_checker(small_case, 0.004, seed=0)
    rewards = RewardModel.for_root(small_case, small_case.at_goal(small_case.start))
    rng = np.random.default_rng(0)
    values, best = rollouts(small_case, checker, rewards, small_case.start, 0, 0.0,
                            2 * small_case.n + 2, 8, rng, policy="targeted")
    assert best is not None
    assert len(best) >= robust_lower_bound(small_case).actions
    end = small_case.start.copy()
    for obj, pose in best:
        end[obj] = pose
    assert small_case.is_solved(end)
    # a solved rollout of m moves earns R_g - cost - R_b discounted; some must be positive
    assert max(values) > 0.0


def test_paper_action_set_still_solves(small_case):
    plan = plan_pmmr(small_case, PMMRParams(seed=0, iterations=150, budget_s=30,
                                            action_set="paper", follow_incumbent=False))
    assert plan.solved and validate_actions(small_case, plan.actions).valid


def test_unknown_action_set_is_refused(small_case):
    with pytest.raises(ValueError, match="action set"):
        plan_pmmr(small_case, PMMRParams(action_set="bogus"))


def test_complete_plans_that_do_not_validate_are_not_kept(small_case):
    """The best complete plan is only replaced by plans that pass the validator."""
    from planning.pmmr.search import PMMRSearch

    search = PMMRSearch(small_case, PMMRParams(), pool=None)
    search.history_moves = []
    root = search.make_node(small_case.start.copy(), 0, 0.0)
    search.root_state = root.state
    overlapping = [(0, small_case.start[1].copy())]   # a onto b: overlaps, solves nothing
    search._record_complete(root, overlapping, 0.0)
    assert search.best_complete is None and search.stats["plans_rejected"] == 1


def test_targeted_pmmr_meets_the_bound_on_the_small_case(small_case):
    from planning.robust_dependency import robust_lower_bound

    plan = plan_pmmr(small_case, PMMRParams(seed=0, iterations=100, budget_s=30))
    assert plan.solved and validate_actions(small_case, plan.actions).valid
    assert len(plan.actions) == robust_lower_bound(small_case).actions == plan.extra["lower_bound"]


def test_following_the_incumbent_never_returns_a_longer_plan(small_case):
    """With a detour incumbent (one needless buffer move first) and almost no search,
    the plan is never longer than the incumbent, whatever the seed."""
    from planning.astar import AStarParams, plan_astar

    reference = plan_astar(small_case, AStarParams(weights=(3.0,), pools=(2,)))
    detour = ((1, (0.5, 0.1, 0.0)),)  # b out of the way first: one action too many
    moves = detour + tuple((a.obj, tuple(a.path[-1])) for a in reference.actions)
    for seed in range(3):
        plan = plan_pmmr(small_case, PMMRParams(seed=seed, iterations=1, incumbent=moves))
        assert plan.extra.get("incumbent_adopted") == 1
        assert plan.solved and validate_actions(small_case, plan.actions).valid
        assert len(plan.actions) <= len(moves)


def test_one_step_search_still_returns_the_complete_plan_it_found(small_case):
    """The run loop's online mode: one executed step (``max_actions`` 1), complete plans
    up to ``plan_limit`` kept, so the loop gets a whole plan to warm-start the next call."""
    one = plan_pmmr(small_case, PMMRParams(seed=0, iterations=100, budget_s=30, max_actions=1))
    assert len(one.actions) == 1 and not one.solved
    whole = plan_pmmr(small_case, PMMRParams(seed=0, iterations=100, budget_s=30, max_actions=1,
                                             plan_limit=10))
    assert whole.solved and len(whole.actions) > 1
    assert validate_actions(small_case, whole.actions).valid


def test_without_anytime_the_plan_is_the_executed_steps(small_case):
    """``anytime=False`` (``pmmr:paper``): a one-step search returns its one executed step
    even where the anytime search hands back the whole plan it found (test above)."""
    params = dict(seed=0, iterations=100, budget_s=30, max_actions=1, plan_limit=10)
    whole = plan_pmmr(small_case, PMMRParams(**params))
    assert whole.solved and len(whole.actions) > 1
    paper = plan_pmmr(small_case, PMMRParams(**params, anytime=False))
    assert len(paper.actions) == 1 and not paper.solved
    assert paper.extra["anytime_plan_used"] == 0


def test_the_paper_variant_solves_with_the_papers_settings(small_case):
    from planning.planners import PlannerOptions, run_planner

    plan = run_planner("pmmr:paper", small_case, PlannerOptions(
        seed=0, budget_s=30, extra={"iterations": 150}))
    assert plan.solved and validate_actions(small_case, plan.actions).valid
    assert plan.params["anytime"] is False and plan.params["reuse_subtree"] is False
    assert plan.params["plan_wait"] == 1.0 and plan.params["widen_k"] == 0.0
    assert plan.extra["steps"] == len(plan.actions)
