"""The greedy baseline of the paper's public release (``greedy.py``), on our geometry.

As the release does it (``../shared/reference/remp-upstream.md``, section 7), each step
looks at the current state and executes the first of:

(a) **a direct move**: among the objects off their goals whose goal pose is free (and,
    for a push-only object, reachable by a push path), the cheapest;
(b) **a blocker stepped towards its own goal**: for every object whose goal is occupied
    and every object on that goal, poses along the blocker's straight line to its goal in
    ``STEP_M`` steps, its yaw turned ``STEP_YAW_DEG`` per step towards its goal yaw,
    clear of the other objects and of the blocked goal; the cheapest;
(c) **a blocker to a sampled pose**: ``AROUND_GOAL`` poses around its goal, ``RANDOM``
    uniform ones and ``AROUND_CURRENT`` around where it is, each with ``YAWS`` random
    yaws, and the workspace grid; clear as in (b); the cheapest;
(d) **a random valid action** of a random object.

Costs are the paper's (:func:`planning.cost.action_cost`; pushes by their planned path).
The release runs the policy in ``cpu_count() - 1`` processes and keeps the cheapest
result; here ``workers`` runs (seeds ``SeedSequence(seed).spawn``) do the same, in
worker processes when ``workers > 1``, and the result is the best solved one (fewest
actions, then cost). Nothing of our refinements is used: no lower bound, no revisit
check, no ranking by goals blocked.
"""
from __future__ import annotations

import time
from concurrent.futures import ProcessPoolExecutor
from dataclasses import asdict, dataclass

import numpy as np

from planning.actions import Action
from planning.case import Case
from planning.cost import action_cost
from planning.geometry import wrap_angle
from planning.moves import DEFAULT_MARGIN, MoveChecker
from planning.plan_io import Plan
from planning.process_context import worker_context
from planning.robust_dependency import robust_lower_bound
from planning.sampling import around, grid, uniform

#: (b): step length (m) along the blocker's line to its goal, and yaw step (degrees).
STEP_M = 0.02
STEP_YAW_DEG = 10.0
#: (c): sampled positions per blocker, and random yaws per position.
AROUND_GOAL, RANDOM, AROUND_CURRENT, YAWS = 30, 30, 15, 3
#: (d): random poses tried per object.
RANDOM_TRIES = 40


@dataclass(frozen=True)
class GreedyParams:
    """Greedy settings.

    Attributes:
        seed: base seed; run ``r`` uses the ``r``-th child of ``SeedSequence(seed)``.
        workers: parallel runs (the release: one per core but one), each in its own
            process when more than one.
        budget_s: wall-clock budget (s) of each run (the release waits 40 s, then 2 s).
        max_actions: a run stops unsolved after this many actions.
        margin: safety margin (m) of placement and push checks.
    """

    seed: int = 0
    workers: int = 1
    budget_s: float = 40.0
    max_actions: int = 20
    margin: float = DEFAULT_MARGIN


def greedy_step(case: Case, checker: MoveChecker, state: np.ndarray,
                rng: np.random.Generator) -> tuple[Action | None, str]:
    """The action of one greedy step from ``state`` and the rule that chose it (``a``,
    ``b``, ``c``, ``d``), or ``(None, "")`` when no object can move."""
    at = case.at_goal(state)
    direct = []
    for i in np.flatnonzero(~at):
        if checker.free_mask(state, int(i), case.goal[i][None])[0]:
            action = checker.make_action(state, int(i), case.goal[i])
            if action is not None:
                direct.append(action)
    if direct:
        return min(direct, key=action_cost), "a"
    blocked = [(int(i), blockers(case, state, int(i), checker.margin))
               for i in np.flatnonzero(~at)]
    for rule, poses_of in (("b", towards_goal_poses), ("c", _sampled)):
        options = []
        for i, on_goal in blocked:
            for j in on_goal:
                poses = poses_of(case, state, j, rng)
                ok = checker.free_mask(state, j, poses) \
                    & ~_on_goal_of(case, i, j, poses, checker.margin)
                for pose in poses[ok]:
                    action = checker.make_action(state, j, pose)
                    if action is not None:
                        options.append(action)
                        if checker.uses_push(j):
                            break  # one push path per blocker and rule (OMPL is dear)
        if options:
            return min(options, key=action_cost), rule
    for j in rng.permutation(case.n):
        poses = uniform(case, case.objects[int(j)], RANDOM_TRIES, rng)
        for pose in poses[checker.free_mask(state, int(j), poses)]:
            action = checker.make_action(state, int(j), pose)
            if action is not None:
                return action, "d"
    return None, ""


def blockers(case: Case, state: np.ndarray, i: int, margin: float = 0.0) -> list[int]:
    """Objects within ``margin`` (m) of object ``i``'s goal footprint: those that keep
    rule (a)'s margin-inflated goal test from passing."""
    goal = case.objects[i].footprint(case.goal[i])
    return [j for j in range(case.n)
            if j != i and case.objects[j].footprint(state[j]).distance(goal) <= margin]


def _on_goal_of(case: Case, i: int, j: int, poses: np.ndarray, margin: float) -> np.ndarray:
    """``(k,)`` bool: poses of ``j`` within ``margin`` of ``i``'s goal footprint."""
    goal = case.objects[i].footprint(case.goal[i])
    return np.array([p.distance(goal) <= margin for p in case.objects[j].footprints(poses)],
                    bool)


def towards_goal_poses(case: Case, state: np.ndarray, j: int, rng=None) -> np.ndarray:
    """Rule (b)'s poses of ``j``: its line to its goal in ``STEP_M`` steps, the yaw turned
    ``STEP_YAW_DEG`` per step towards the goal yaw (``(k, 3)``)."""
    start, goal = state[j], case.goal[j]
    d = goal[:2] - start[:2]
    steps = max(1, int(np.linalg.norm(d) // STEP_M))
    turn = float(wrap_angle(goal[2] - start[2]))
    k = np.arange(1, steps + 1)
    yaw_step = np.radians(STEP_YAW_DEG)
    out = np.empty((steps, 3))
    out[:, :2] = start[:2] + np.outer(np.minimum(k * STEP_M, np.linalg.norm(d)),
                                      d / max(np.linalg.norm(d), 1e-12))
    out[:, 2] = start[2] + np.sign(turn) * np.minimum(k * yaw_step, abs(turn))
    return out


def _sampled(case: Case, state: np.ndarray, j: int, rng) -> np.ndarray:
    """Rule (c)'s poses of ``j``: around its goal, uniform, around it, each with ``YAWS``
    random yaws, and the grid."""
    spec = case.objects[j]
    positions = np.concatenate([around(case.goal[j], AROUND_GOAL, rng),
                                uniform(case, spec, RANDOM, rng),
                                around(state[j], AROUND_CURRENT, rng)])
    poses = np.repeat(positions, YAWS, axis=0)
    poses[:, 2] = rng.uniform(-np.pi, np.pi, size=len(poses))
    return np.concatenate([poses, grid(case, spec)])


def greedy_run(case: Case, params: GreedyParams, run: int) -> dict:
    """One greedy run (seed: the ``run``-th child of ``SeedSequence(params.seed)``):
    ``{"actions", "solved", "rules", "step_times"}``."""
    rng = np.random.default_rng(np.random.SeedSequence(params.seed).spawn(run + 1)[run])
    checker = MoveChecker(case, margin=params.margin, seed=params.seed + run)
    state = case.start.copy()
    actions, rules, step_times = [], [], []
    deadline = time.monotonic() + params.budget_s
    while not case.is_solved(state) and len(actions) < params.max_actions \
            and time.monotonic() < deadline:
        t0 = time.monotonic()
        action, rule = greedy_step(case, checker, state, rng)
        step_times.append(time.monotonic() - t0)
        if action is None:
            break
        actions.append(action)
        rules.append(rule)
        state = action.apply(state)
    return {"actions": actions, "solved": bool(case.is_solved(state)), "rules": rules,
            "step_times": step_times}


def plan_greedy(case: Case, params: GreedyParams = GreedyParams(), progress=None) -> Plan:
    """Plan ``case`` with the release's greedy baseline (module docstring)."""
    t0 = time.monotonic()
    runs = max(1, params.workers)
    if runs == 1:
        results = [greedy_run(case, params, 0)]
    else:
        with ProcessPoolExecutor(max_workers=runs, mp_context=worker_context()) as pool:
            results = list(pool.map(greedy_run, [case] * runs, [params] * runs, range(runs)))
    best = min(results, key=lambda r: (not r["solved"], len(r["actions"]),
                                       sum(action_cost(a) for a in r["actions"])))
    if progress is not None:
        progress(runs, runs, len(best["actions"]))
    steps = [s for r in results for s in r["step_times"]]
    return Plan(case=case.name, planner="greedy", params=asdict(params), actions=best["actions"],
                solved=best["solved"], plan_time_s=time.monotonic() - t0,
                max_step_time_s=max(steps, default=0.0),
                extra={"lower_bound": robust_lower_bound(case).actions, "rules": best["rules"],
                       "runs": [{"solved": r["solved"], "actions": len(r["actions"])}
                                for r in results]})
