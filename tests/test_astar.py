"""A*: same action count as exhaustive BFS over the same move set, certificates, determinism."""
from __future__ import annotations

import time
from collections import deque

import numpy as np
import pytest

from planning.astar import AStarParams, AStarSearch, plan_astar
from planning.case_io import resolve_case
from planning.robust_dependency import robust_lower_bound
from planning.validator import validate_actions


def bfs_actions(search: AStarSearch, pool: int, limit: int) -> int | None:
    """Fewest actions to the goal by breadth-first search over the A* move set (with the
    same lazy push checks), or None if there is none within ``limit`` actions."""
    case = search.case
    start = case.start.copy()
    seen = {search.key(start)}
    frontier = deque([(start, 0)])
    while frontier:
        state, depth = frontier.popleft()
        if case.is_solved(state):
            return depth
        if depth >= limit:
            continue
        for obj, pose in search.successors(state, pool):
            nxt = state.copy()
            nxt[obj] = pose
            k = search.key(nxt)
            if k in seen:
                continue
            if search.checker.make_action(state, obj, pose) is None:
                continue
            seen.add(k)
            frontier.append((nxt, depth + 1))
    return None


def test_astar_matches_bfs_on_small_case(small_case):
    params = AStarParams(weights=(1.0,), pools=(2,), budget_s=120)
    plan = plan_astar(small_case, params)
    assert plan.solved and validate_actions(small_case, plan.actions).valid
    expected = bfs_actions(AStarSearch(small_case, params), pool=2, limit=6)
    assert expected is not None and len(plan.actions) == expected
    cert = plan.extra["certificate"]
    assert cert["optimal_for_move_set"]
    assert cert["moveset_bound"] <= len(plan.actions)


def test_astar_matches_bfs_on_generated_case():
    case = resolve_case("demo")
    params = AStarParams(weights=(1.0,), pools=(2,), budget_s=120)
    plan = plan_astar(case, params)
    expected = bfs_actions(AStarSearch(case, params), pool=2,
                           limit=plan.extra["certificate"]["moveset_bound"] + 1)
    assert plan.solved and len(plan.actions) == expected


def test_certificate_rests_on_the_sound_bound():
    """demo: 6 actions meet the move-set bound (6) but not the sound bound (5: the goal
    tolerance may dodge one overlap), so the plan is optimal for the move set, not proven
    optimal."""
    case = resolve_case("demo")
    plan = plan_astar(case, AStarParams())
    cert = plan.extra["certificate"]
    assert plan.solved and validate_actions(case, plan.actions).valid
    assert cert["lower_bound"] == plan.extra["lower_bound"] == robust_lower_bound(case).actions
    assert (cert["lower_bound"], cert["moveset_bound"], len(plan.actions)) == (5, 6, 6)
    assert cert["proven_optimal"] == (len(plan.actions) <= cert["lower_bound"])
    assert not cert["proven_optimal"] and cert["optimal_for_move_set"]


def test_certificate_proven_optimal_when_the_sound_bound_is_met(small_case):
    plan = plan_astar(small_case, AStarParams())
    cert = plan.extra["certificate"]
    assert plan.solved and len(plan.actions) == cert["lower_bound"] == 4
    assert cert["proven_optimal"] and cert["optimal_for_move_set"]


def test_the_sound_bound_never_exceeds_the_moveset_bound(paper_dir):
    """What the rounds stop at, max(sound, move set), is the move-set bound on every paper
    case, as it was (min(exact-footprint count, move set)) before the sound bound."""
    from planning.case_io import load_case
    from planning.lower_bound import action_lower_bound

    for f in sorted(paper_dir.glob("*.txt")):
        case = load_case(f)
        moveset = AStarSearch(case, AStarParams()).heuristic(case.start)
        assert robust_lower_bound(case).actions <= moveset, case.name
        assert min(action_lower_bound(case).actions, moveset) == moveset, case.name


def test_moveset_bound_never_exceeds_bfs(small_case):
    search = AStarSearch(small_case, AStarParams())
    assert search.heuristic(small_case.start) <= bfs_actions(search, pool=2, limit=6)
    assert search.heuristic(small_case.goal) == 0


def test_deterministic():
    case = resolve_case("gen_6_a")
    a = plan_astar(case, AStarParams(seed=2))
    b = plan_astar(case, AStarParams(seed=2))
    assert [(x.kind, x.obj) for x in a.actions] == [(y.kind, y.obj) for y in b.actions]
    for x, y in zip(a.actions, b.actions):
        assert np.array_equal(x.path, y.path)


@pytest.mark.slow
def test_portfolio_solves_and_leaves_no_process():
    import multiprocessing as mp
    case = resolve_case("demo")
    before = {p.pid for p in mp.active_children()}
    plan = plan_astar(case, AStarParams(workers=2))
    assert plan.solved and validate_actions(case, plan.actions).valid
    assert {p.pid for p in mp.active_children()} == before


def test_corridor_penalty_counts_objects_at_goal_in_a_push_corridor(case_dict):
    from planning.case_io import case_from_dict

    raw = case_dict
    raw["objects"][1]["goal"] = [0.32, 0.30, 0.0]   # b's goal lies in the slab's corridor
    case = case_from_dict(raw, "corridor.yaml")
    search = AStarSearch(case, AStarParams())
    b, slab = case.index("b"), case.index("slab")
    state = case.start.copy()
    assert search.corridor_penalty(state) == 0          # b is not at its goal yet
    state[b] = case.goal[b]
    assert search.corridor_penalty(state) == 2          # b must leave and come back
    state[slab] = case.goal[slab]
    assert search.corridor_penalty(state) == 0          # the slab is home: no corridor
    # the guidance never enters the admissible heuristic
    assert search.heuristic(case.start) <= len(plan_astar(case, AStarParams()).actions)


def test_incremental_heuristic_equals_the_rebuilt_one():
    case = resolve_case("gen_8_a")
    inc, full = AStarSearch(case, AStarParams()), AStarSearch(case, AStarParams())
    rng = np.random.default_rng(0)
    state = case.start.copy()
    inc.heuristic(state)
    checked = 0
    for _ in range(12):
        moves = inc.successors(state, 3)
        if not moves:
            break
        for obj, pose in moves[:5]:
            child = state.copy()
            child[obj] = pose
            assert inc.heuristic(child, state, obj) == full.heuristic(child)
            checked += 1
        obj, pose = moves[int(rng.integers(len(moves)))]
        state = state.copy()
        state[obj] = pose
    assert checked >= 20


def test_rollout_incumbent_is_valid_and_beats_the_given_length():
    """The targeted rollouts give an exactly validated plan shorter than the incumbent
    they are asked to beat, and nothing when asked to beat the lower bound."""
    case = resolve_case("gen_6_a")
    search = AStarSearch(case, AStarParams(seed=0))
    deadline = time.monotonic() + 60.0
    plan = search.rollout_incumbent(deadline, incumbent=case.n * 3)
    assert plan is not None and len(plan) < case.n * 3
    report = validate_actions(case, plan)
    assert report.valid and report.solved
    # its goal poses are the move set's, so the move-set bound holds for it too
    assert len(plan) >= search.heuristic(case.start)
    impossible = search.rollout_incumbent(deadline, incumbent=1)
    assert impossible is None


def test_rollout_incumbent_stops_at_the_bound_it_is_given(monkeypatch):
    """Once a run validates at ``enough`` actions or fewer, no further run is tried (none
    could beat the bound the rounds stop at); without ``enough`` the runs go on."""
    import planning.astar as astar_module

    case = resolve_case("gen_6_a")
    runs = []
    real = astar_module.targeted_plan

    def counted(*args, **kwargs):
        runs.append(1)
        return real(*args, **kwargs)

    monkeypatch.setattr(astar_module, "targeted_plan", counted)
    deadline = time.monotonic() + 60.0
    first = AStarSearch(case, AStarParams(seed=0)).rollout_incumbent(
        deadline, incumbent=case.n * 3, enough=case.n * 3)
    assert first is not None
    stopped_after = len(runs)
    runs.clear()
    AStarSearch(case, AStarParams(seed=0)).rollout_incumbent(deadline, incumbent=case.n * 3)
    assert stopped_after < len(runs)


def test_buffer_moves_match_the_uncached_free_test():
    """The cached candidate relations give the same buffer moves as testing every
    candidate with :meth:`MoveChecker.free_mask` (round margin) and ranking afresh."""
    import shapely

    case = resolve_case("gen_8_a")
    search = AStarSearch(case, AStarParams())
    rng = np.random.default_rng(1)
    state = case.start.copy()
    compared = 0
    for _ in range(6):
        off = ~case.at_goal(state)
        for j in range(case.n):
            got = search.buffer_moves(state, j, 4, off)
            yaws = sorted({round(float(state[j, 2]), 6), round(float(case.goal[j, 2]), 6)})
            poses = np.concatenate([search._buffer_candidates(j, y)[0] for y in yaws])
            ok = search.checker.free_mask(state, j, poses, by_distance=True)
            poses = poses[ok]
            if search.checker.uses_push(j) and len(poses):
                poses = poses[search.filter_push.reachable(state, j, poses)]
            moved = case.objects[j].footprints(poses)
            blocked = np.zeros(len(poses))
            corridor = np.zeros(len(poses))
            for i in np.flatnonzero(off):
                if i != j:
                    blocked += shapely.intersects(moved, search.goal_polys[i])
                    if case.objects[i].push_only:
                        hull = shapely.convex_hull(shapely.union(
                            case.objects[i].footprint(state[i]), search.goal_polys[i]))
                        corridor += shapely.intersects(moved, hull)
            travel = np.linalg.norm(poses[:, :2] - state[j, :2], axis=1)
            want = poses[np.lexsort((travel, corridor, blocked))[:4]]
            assert len(got) == len(want)
            assert all(np.array_equal(p, w) for (_, p), w in zip(got, want))
            compared += len(want)
        moves = search.successors(state, 3)
        obj, pose = moves[int(rng.integers(len(moves)))]
        state = state.copy()
        state[obj] = pose
    assert compared >= 40


def test_weighted_round_hands_over_when_rollouts_supply_a_plan(monkeypatch):
    """A weighted round stops as soon as the rollout phase supplies a plan (weighted
    rounds only look for a first one); a weight-1 round goes on, pruning with it."""
    import planning.astar as astar_module

    monkeypatch.setattr(astar_module, "INCUMBENT_AFTER_EXPANSIONS", 0)  # hook on first pop
    case = resolve_case("gen_8_a")
    supplied = case.n + 4
    for weight, expect_complete in ((3.0, False), (1.0, True)):
        search = AStarSearch(case, AStarParams())
        calls = []
        search._rollout_hook = lambda incumbent, deadline, calls=calls: (
            calls.append(incumbent) or supplied)
        found, complete = search.round(weight, 2, time.monotonic() + 120.0, incumbent=30)
        assert calls == [30]
        assert complete is expect_complete
        if expect_complete:
            assert found is not None and found.g < supplied
        else:
            assert found is None and search.expanded == 0


@pytest.mark.parametrize("secondary", ["cost", "robot_time"])
def test_secondary_objective_is_recorded_and_keeps_the_action_count(small_case, secondary):
    """The tie-break changes no certified action count; the plan records the value of
    its secondary objective, computed as the plan writer computes it."""
    from planning.cost import RobotTimeModel, summarise

    model = RobotTimeModel(tool_speed=0.3)
    params = AStarParams(weights=(1.0,), pools=(2,), budget_s=120, secondary=secondary,
                         time_model=model)
    plan = plan_astar(small_case, params)
    reference = plan_astar(small_case, AStarParams(weights=(1.0,), pools=(2,), budget_s=120))
    assert plan.solved and len(plan.actions) == len(reference.actions)
    totals = summarise(plan.actions, small_case, model)
    want = totals.robot_time_s if secondary == "robot_time" else totals.cost
    assert plan.extra["secondary"] == {"objective": secondary, "value": pytest.approx(want)}


def test_unknown_secondary_objective_is_bad_input(small_case):
    from planning.errors import BadInputError

    with pytest.raises(BadInputError, match="secondary"):
        AStarSearch(small_case, AStarParams(secondary="travel"))


def _same_plan(a, b) -> bool:
    return (len(a.actions) == len(b.actions)
            and all(x.kind == y.kind and x.obj == y.obj and np.array_equal(x.path, y.path)
                    for x, y in zip(a.actions, b.actions)))


class _JumpingClock:
    """A ``time`` module whose ``monotonic`` jumps by an hour at every call: a search that
    read it for a decision would stop at once (any time budget is over)."""

    def __init__(self):
        self.t = 0.0

    def monotonic(self) -> float:
        self.t += 3600.0
        return self.t


def test_node_budget_cuts_the_search_alike_and_never_reads_the_clock(monkeypatch):
    """gen_8_a needs more than 20 node units for its best plan (the time budget's run finds 9
    actions): cut at 20, the plan is the same twice, and the same again when the clock
    jumps by an hour at every read (no deadline or share depends on it)."""
    import planning.astar as astar_module

    case = resolve_case("gen_8_a")
    params = AStarParams(seed=3, budget_nodes=20)
    a = plan_astar(case, params)
    b = plan_astar(case, params)
    cert = a.extra["certificate"]
    assert a.solved and validate_actions(case, a.actions).valid
    assert not all(r.get("complete", True) for r in cert["rounds"])  # the budget cut a round
    assert _same_plan(a, b)
    assert a.params["budget_nodes"] == 20
    monkeypatch.setattr(astar_module, "time", _JumpingClock())
    assert _same_plan(a, plan_astar(case, params))


def test_node_budget_shares_are_shares_of_the_nodes():
    """Under a node budget the rounds and the rollout phase spend node units: the search
    stops within the budget plus the last rollout run's moves (at most ``max_actions``)."""
    case = resolve_case("gen_8_a")
    search = AStarSearch(case, AStarParams(budget_nodes=60))
    actions, cert = search.plan(search.params.weights, search.params.pools,
                                search.budget_end())
    assert actions and search.spent <= 60 + 1 + search.params.max_actions
    assert search.now() == float(search.spent)


def test_portfolio_under_a_node_budget_is_deterministic():
    """workers 2 under a node budget: both members run to their own budget, and the better
    plan (the first member's on a tie) wins, whichever finishes first."""
    case = resolve_case("gen_8_a")
    params = AStarParams(seed=1, workers=2, budget_nodes=20)
    a = plan_astar(case, params)
    b = plan_astar(case, params)
    assert a.solved and _same_plan(a, b)


def test_node_budget_must_be_positive(small_case):
    from planning.errors import BadInputError

    with pytest.raises(BadInputError) as info:
        plan_astar(small_case, AStarParams(budget_nodes=0))
    assert info.value.field == "--budget-nodes"
