"""HBFS: the paper's hierarchical best-first search (Alg. 1), with parallel restarts.

Each step looks at the current state and executes one action (in the planner's
model), then replans from the new state, as the paper does; the plan is the
sequence of executed actions.

1. If some objects can go straight to their goals (the exact goal, or a pose
   inside the goal tolerance when only the safety margin blocks the exact one),
   do the cheapest such move.
2. Otherwise, for each object off its goal, move an object that occupies its
   goal: to poses around the blocker's own goal, else to random / nearby / grid
   buffer poses (DESIGN.md's samplers). Candidates must clear the blocked goal;
   they are ranked by how many other objects' goals they would block (our
   refinement of "cheapest first"), then by cost.
3. Otherwise a random valid action.

Restarts run with distinct seeds (``SeedSequence(seed).spawn``), in worker
processes when ``workers > 1``; the best plan wins (solved, fewest actions,
lowest cost). A restart that meets the action lower bound ends the search.
"""
from __future__ import annotations

import multiprocessing as mp
import time
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from dataclasses import asdict, dataclass, field

import numpy as np
import shapely

from planning.actions import Action
from planning.case import Case
from planning.cost import action_cost
from planning.geometry import inflate
from planning.lower_bound import action_lower_bound
from planning.moves import DEFAULT_MARGIN, MoveChecker
from planning.plan_io import Plan
from planning.sampling import buffer_candidates, goal_variants

#: How many of the best-ranked candidates of a step get a push path attempt.
PUSH_ATTEMPTS_PER_STEP = 6


@dataclass(frozen=True)
class HBFSParams:
    """HBFS settings.

    Attributes:
        seed: base seed; restart ``r`` uses the ``r``-th child of ``SeedSequence(seed)``.
        restarts: number of independent greedy runs.
        workers: worker processes (1 = run in this process, deterministic).
        budget_s: total wall-clock budget (s); no restart starts after it.
        step_budget_s: per-step budget (s); a step over it falls through to step 3.
        max_actions: an episode stops unsolved after this many actions.
        margin: safety margin (m) of placement and push checks.
    """

    seed: int = 0
    restarts: int = 6
    workers: int = 1
    budget_s: float = 60.0
    step_budget_s: float = 5.0
    max_actions: int = 20
    margin: float = DEFAULT_MARGIN


@dataclass
class Episode:
    """One greedy run: executed actions, whether it solved the case, per-step seconds."""

    actions: list[Action]
    solved: bool
    step_times: list[float] = field(default_factory=list)
    seed_index: int = 0

    def key(self) -> tuple:
        """Sort key: solved first, then fewer actions, then lower cost."""
        return (not self.solved, len(self.actions), sum(action_cost(a) for a in self.actions))


class HBFSEpisode:
    """The greedy policy of one restart, with its own RNG and move checker."""

    def __init__(self, case: Case, params: HBFSParams, rng: np.random.Generator,
                 checker: MoveChecker):
        self.case = case
        self.params = params
        self.rng = rng
        self.checker = checker
        self._goal_polys = [inflate(o.footprint(g), params.margin)
                            for o, g in zip(case.objects, case.goal)]

    # -- step 1 ---------------------------------------------------------------
    def direct_to_goal(self, state: np.ndarray, off: np.ndarray) -> Action | None:
        options = []
        for i in np.flatnonzero(off):
            poses = goal_variants(self.case.goal[i], self.case.tolerance.position,
                                  self.case.objects[i].symmetry, float(state[i, 2]))
            ok = self.checker.feasible_mask(state, i, poses)
            if ok.any():
                cand = poses[ok]
                costs = self.checker.cost_estimate(state, i, cand)
                for c, p in zip(costs, cand):
                    options.append((float(c), int(i), p))
        return self._first_executable(state, options)

    # -- step 2 ---------------------------------------------------------------
    def clear_goals(self, state: np.ndarray, off: np.ndarray) -> Action | None:
        case = self.case
        polys = np.asarray(case.footprints(state), dtype=object)
        goal_arr = np.asarray(self._goal_polys, dtype=object)
        options = []
        for i in np.flatnonzero(off):
            blockers = np.flatnonzero(shapely.intersects(goal_arr[i], polys))
            for j in blockers:
                if j == i:
                    continue
                cand = buffer_candidates(case, state, int(j), self.rng)
                ok = self.checker.feasible_mask(state, int(j), cand)
                if not ok.any():
                    continue
                cand = cand[ok]
                moved = case.objects[j].footprints(cand)
                clears = ~shapely.intersects(moved, goal_arr[i])
                if not clears.any():
                    continue
                cand, moved = cand[clears], moved[clears]
                others = [k for k in np.flatnonzero(off) if k != j]
                blocked = np.zeros(len(cand), dtype=int)
                for k in others:
                    blocked += shapely.intersects(moved, goal_arr[k]).astype(int)
                costs = self.checker.cost_estimate(state, int(j), cand)
                for b, c, p in zip(blocked, costs, cand):
                    options.append((int(b) * 10.0 + float(c), int(j), p))
        return self._first_executable(state, options)

    # -- step 3 ---------------------------------------------------------------
    def random_action(self, state: np.ndarray) -> Action | None:
        for j in self.rng.permutation(self.case.n):
            cand = buffer_candidates(self.case, state, int(j), self.rng)
            ok = np.flatnonzero(self.checker.feasible_mask(state, int(j), cand))
            for k in self.rng.permutation(ok)[:PUSH_ATTEMPTS_PER_STEP]:
                action = self.checker.make_action(state, int(j), cand[k])
                if action is not None:
                    return action
        return None

    def _first_executable(self, state: np.ndarray, options: list) -> Action | None:
        options.sort(key=lambda o: o[0])
        push_tries = 0
        for _, obj, pose in options:
            if self.checker.uses_push(obj):
                if push_tries >= PUSH_ATTEMPTS_PER_STEP:
                    continue
                push_tries += 1
            action = self.checker.make_action(state, obj, pose)
            if action is not None:
                return action
        return None

    def run(self, deadline: float) -> Episode:
        """Greedy steps until solved, ``max_actions`` or ``deadline`` (``time.monotonic``)."""
        state = self.case.start.copy()
        actions: list[Action] = []
        step_times: list[float] = []
        while len(actions) < self.params.max_actions and time.monotonic() < deadline:
            off = ~self.case.at_goal(state)
            if not off.any():
                break
            t0 = time.monotonic()
            action = self.direct_to_goal(state, off)
            if action is None and time.monotonic() - t0 < self.params.step_budget_s:
                action = self.clear_goals(state, off)
            if action is None:
                action = self.random_action(state)
            step_times.append(time.monotonic() - t0)
            if action is None:
                break
            actions.append(action)
            state = action.apply(state)
        return Episode(actions, self.case.is_solved(state), step_times)


def run_restart(case: Case, params: HBFSParams, index: int, deadline_s: float) -> Episode:
    """One restart with the ``index``-th child seed; ``deadline_s`` is seconds from now."""
    child = np.random.SeedSequence(params.seed).spawn(index + 1)[index]
    rng = np.random.default_rng(child)
    ompl_seed = int(child.generate_state(1)[0] % (2**31 - 1)) + 1
    checker = MoveChecker(case, margin=params.margin, seed=ompl_seed)
    episode = HBFSEpisode(case, params, rng, checker).run(time.monotonic() + deadline_s)
    episode.seed_index = index
    return episode


def _pool_context():
    methods = mp.get_all_start_methods()
    return mp.get_context("fork" if "fork" in methods else "spawn")


def plan_hbfs(case: Case, params: HBFSParams = HBFSParams(), progress=None) -> Plan:
    """Plan with HBFS restarts and return the best :class:`Plan`.

    Args:
        progress: optional callable ``progress(done, total, best_actions)``.
    """
    t0 = time.monotonic()
    bound = action_lower_bound(case).actions
    episodes: list[Episode] = []

    def remaining() -> float:
        return params.budget_s - (time.monotonic() - t0)

    def good_enough() -> bool:
        best = min(episodes, key=Episode.key)
        return best.solved and len(best.actions) <= bound

    if params.workers <= 1:
        for r in range(params.restarts):
            if remaining() <= 0:
                break
            episodes.append(run_restart(case, params, r, remaining()))
            if progress:
                progress(len(episodes), params.restarts, len(min(episodes, key=Episode.key).actions))
            if good_enough():
                break
    else:
        with ProcessPoolExecutor(max_workers=params.workers, mp_context=_pool_context()) as pool:
            pending = set()
            next_index = 0
            while next_index < min(params.workers, params.restarts):
                pending.add(pool.submit(run_restart, case, params, next_index, remaining()))
                next_index += 1
            while pending:
                done, pending = wait(pending, return_when=FIRST_COMPLETED)
                for fut in done:
                    episodes.append(fut.result())
                if progress:
                    progress(len(episodes), params.restarts,
                             len(min(episodes, key=Episode.key).actions))
                if good_enough():
                    for fut in pending:
                        fut.cancel()
                    break
                while (next_index < params.restarts and remaining() > 0
                       and len(pending) < params.workers):
                    pending.add(pool.submit(run_restart, case, params, next_index, remaining()))
                    next_index += 1
            for fut in pending:
                fut.cancel()
    best = min(episodes, key=Episode.key) if episodes else Episode([], case.is_solved(case.start))
    params_doc = asdict(params)
    return Plan(case=case.name, planner="hbfs", params=params_doc, actions=best.actions,
                solved=best.solved, plan_time_s=time.monotonic() - t0,
                max_step_time_s=max(best.step_times, default=0.0),
                extra={"lower_bound": bound, "restarts_run": len(episodes),
                       "best_restart": best.seed_index})
