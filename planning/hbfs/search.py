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
   refinement of "cheapest first"), then by cost. Our second refinement: a
   push-only object whose goal is free but unreachable has its *corridor*
   blockers (objects whose removal opens a push path) moved instead, to poses
   checked to open the corridor.
3. Otherwise a random valid action, preferring objects off their goals.

Further refinements of ours, each a named constant below: a step never returns
to a state the episode has visited (no oscillation); a direct move that would
cut another push object's only corridor is ranked last; the object whose goal
step 2 just cleared moves next; restarts after the first perturb costs.

Restarts run with distinct seeds (``SeedSequence(seed).spawn``), in worker
processes when ``workers > 1``; the best plan wins (solved, fewest actions,
lowest cost). A restart that meets the action lower bound (the tolerance-robust one,
:func:`planning.robust_dependency.robust_lower_bound`) ends the search.

``HBFSParams(published=True)`` (``hbfs:paper``) runs Alg. 1 as the paper publishes it
instead, none of the refinements above: :mod:`planning.hbfs.paper`.
"""
from __future__ import annotations

import time
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from dataclasses import asdict

import numpy as np
import shapely

from planning.actions import Action
from planning.case import Case
from planning.geometry import inflate, overlaps_elementwise
from planning.hbfs.paper import PaperHBFSEpisode
from planning.hbfs.params import Episode, HBFSParams
from planning.moves import MoveChecker
from planning.plan_io import Plan
from planning.process_context import worker_context
from planning.robust_dependency import robust_lower_bound
from planning.sampling import buffer_candidates, goal_variants

#: How many of the best-ranked candidates of a step get a push path attempt.
PUSH_ATTEMPTS_PER_STEP = 6
#: How many push targets of one object get a path attempt in one step.
PUSH_ATTEMPTS_PER_OBJECT = 2
#: Score penalty (paper cost units) of push targets the conservative grid does not confirm.
UNSURE_PUSH_PENALTY = 1.0
#: Score penalty per other object's goal that a candidate pose would block.
BLOCKING_PENALTY = 10.0
#: Score penalty for moving an object that is already at its goal (it must come back).
AT_GOAL_MOVE_PENALTY = 0.5
#: Score bonus of the object whose goal or corridor the previous step cleared.
PRIORITY_BONUS = 100.0
#: Buffer candidates drawn from the free configuration-space grid per object and step.
CSPACE_SAMPLES = 24
#: Quantisation (m and rad) of the visited-state set that stops oscillations.
STATE_KEY_STEP = 0.003
#: How many objects' best direct moves are checked for cutting a push corridor.
CORRIDOR_HARM_CHECKS = 3
#: How many buffer candidates per corridor blocker are checked for opening the corridor.
CORRIDOR_CHECKS = 12


class HBFSEpisode:
    """The greedy policy of one restart, with its own RNG and move checker."""

    def __init__(self, case: Case, params: HBFSParams, rng: np.random.Generator,
                 checker: MoveChecker, noise: float = 0.0):
        self.case = case
        self.noise = noise
        self.priority: set[int] = set()
        self.chosen_for = -1
        self.visited: set[bytes] = set()
        self.params = params
        self.rng = rng
        self.checker = checker
        self.stuck: set[int] = set()
        self._true_goals = [o.footprint(g) for o, g in zip(case.objects, case.goal)]
        self._goal_polys = [inflate(o.footprint(g), params.margin)
                            for o, g in zip(case.objects, case.goal)]

    # -- step 1 ---------------------------------------------------------------
    def direct_to_goal(self, state: np.ndarray, off: np.ndarray) -> Action | None:
        """The cheapest executable move of an object straight to its goal (region).

        Objects whose goal or corridor step 2 just cleared come first; push targets the
        conservative grid confirms come before unconfirmed ones; goal-region poses that
        would overlap another object's goal are ranked last. Objects that get no
        executable move are remembered in ``self.stuck`` for step 2.
        """
        options = []
        self.stuck = set()
        for i in np.flatnonzero(off):
            i = int(i)
            poses = self._goal_poses(state, i)
            ok = self.checker.feasible_mask(state, i, poses)
            if not ok.any():
                # tight goal arrangements: the goal region with the margin waived
                ok = self.checker.feasible_mask(state, i, poses, margin=0.0)
            if not ok.any():
                self.stuck.add(i)
                continue
            cand = poses[ok]
            score = self._noisy(self.checker.cost_estimate(state, i, cand))
            if self.checker.uses_push(i):
                sure = self.checker.feasible_mask(state, i, cand, conservative=True, margin=0.0)
                score = score + np.where(sure, 0.0, UNSURE_PUSH_PENALTY)
            moved = self.case.objects[i].footprints(cand)
            for k in np.flatnonzero(off):
                if k != i:
                    score = score + BLOCKING_PENALTY * overlaps_elementwise(
                        self._true_goals[k], moved)
            if i in self.priority:
                score = score - PRIORITY_BONUS
            for c, p in zip(score, cand):
                options.append((float(c), i, p, i))
        options = self._demote_corridor_blocking(state, off, options)
        action = self._first_executable(state, options)
        if action is None:
            self.stuck |= {o[1] for o in options}
        return action

    def _demote_corridor_blocking(self, state: np.ndarray, off: np.ndarray,
                                  options: list) -> list:
        """Rank last the direct moves that would cut another push object's only corridor.

        For the best option of each of the first ``CORRIDOR_HARM_CHECKS`` objects, the
        state after the move is checked: an off-goal push-only object whose goal region
        was reachable (conservative grid, margin waived) and no longer is makes the move
        harmful; its object's options get ``BLOCKING_PENALTY``.
        """
        pushers = [k for k in np.flatnonzero(off) if self.checker.uses_push(int(k))]
        if not options or not pushers:
            return options
        options.sort(key=lambda o: o[0])
        goals = {int(k): self._goal_poses(state, int(k)) for k in pushers}
        before = {k: self.checker.feasible_mask(state, k, g, conservative=True,
                                                margin=0.0).any() for k, g in goals.items()}
        harmful: set[int] = set()
        seen: list[int] = []
        for _, obj, pose, _ in options:
            if obj in seen:
                continue
            seen.append(obj)
            if len(seen) > CORRIDOR_HARM_CHECKS:
                break
            after = state.copy()
            after[obj] = pose
            for k, g in goals.items():
                if k != obj and before[k] and not self.checker.feasible_mask(
                        after, k, g, conservative=True, margin=0.0).any():
                    harmful.add(obj)
                    break
            if obj not in harmful:
                break  # the best harmless object is known: no need to look further
        return [(o[0] + (BLOCKING_PENALTY if o[1] in harmful else 0.0),) + tuple(o[1:])
                for o in options]

    def _noisy(self, costs: np.ndarray) -> np.ndarray:
        """Costs perturbed by the restart's tie-breaking noise (none for restart 0)."""
        if self.noise <= 0.0:
            return costs
        return costs * self.rng.uniform(1.0 - self.noise, 1.0 + self.noise, size=len(costs))

    # -- step 2 ---------------------------------------------------------------
    def _goal_poses(self, state: np.ndarray, i: int) -> np.ndarray:
        return goal_variants(self.case.goal[i], self.case.tolerance.position,
                             self.case.objects[i].symmetry, float(state[i, 2]))

    def _path_blockers(self, state: np.ndarray, i: int) -> list[int]:
        """Objects whose removal would open a push path for ``i`` to its (free) goal."""
        goals = self._goal_poses(state, i)
        free = self.checker.free_mask(state, i, goals, margin=0.0)
        if not free.any():
            return []
        goals = goals[free]
        if self.checker.feasible_mask(state, i, goals, conservative=True, margin=0.0).any():
            return []
        return [j for j in range(self.case.n)
                if j != i and self.checker.reachable_without(state, i, goals, j).any()]

    def clear_goals(self, state: np.ndarray, off: np.ndarray) -> Action | None:
        """Move an object out of another object's goal (or out of its push corridor)."""
        case = self.case
        polys = np.asarray(case.footprints(state), dtype=object)
        goal_arr = np.asarray(self._goal_polys, dtype=object)
        options = []
        for i in np.flatnonzero(off):
            on_goal = overlaps_elementwise(self._true_goals[i], polys)
            blockers = [int(j) for j in np.flatnonzero(on_goal) if j != i]
            corridor = False
            if not blockers and self.checker.uses_push(int(i)) and int(i) in self.stuck:
                blockers = self._path_blockers(state, int(i))
                corridor = True
            for j in blockers:
                cand = self._buffers(state, j)
                ok = self.checker.feasible_mask(state, j, cand)
                if not ok.any():
                    continue
                cand = cand[ok]
                moved = case.objects[j].footprints(cand)
                clears = ~shapely.intersects(moved, goal_arr[i])
                if not clears.any():
                    continue
                cand, moved = cand[clears], moved[clears]
                blocked = np.zeros(len(cand), dtype=int)
                for k in np.flatnonzero(off):
                    if k != j:
                        blocked += shapely.intersects(moved, goal_arr[k]).astype(int)
                score = (BLOCKING_PENALTY * blocked
                         + self._noisy(self.checker.cost_estimate(state, j, cand))
                         + (AT_GOAL_MOVE_PENALTY if not off[j] else 0.0))
                if corridor:
                    keep = self._opening_moves(state, int(i), j, cand, score)
                    cand, score = cand[keep], score[keep]
                for sc, p in zip(score, cand):
                    options.append((float(sc), j, p, int(i)))
        return self._first_executable(state, options)

    def _opening_moves(self, state: np.ndarray, i: int, j: int, cand: np.ndarray,
                       score: np.ndarray) -> np.ndarray:
        """Indices of the best-scored candidates for ``j`` that really open ``i``'s corridor."""
        goals = self._goal_poses(state, i)
        keep = []
        for k in np.argsort(score, kind="stable")[:CORRIDOR_CHECKS]:
            trial = state.copy()
            trial[j] = cand[k]
            if self.checker.feasible_mask(trial, i, goals, conservative=True, margin=0.0).any():
                keep.append(int(k))
        return np.array(keep, dtype=int)

    # -- step 3 ---------------------------------------------------------------
    def random_action(self, state: np.ndarray, off: np.ndarray) -> Action | None:
        """A random valid action, moving an object off its goal when one can move."""
        order = self.rng.permutation(self.case.n)
        order = np.concatenate([order[off[order]], order[~off[order]]])
        for j in order:
            cand = self._buffers(state, int(j))
            ok = np.flatnonzero(self.checker.feasible_mask(state, int(j), cand))
            ok = [k for k in ok if not self._revisits(state, int(j), cand[k])]
            for k in self.rng.permutation(ok)[:PUSH_ATTEMPTS_PER_STEP]:
                action = self.checker.make_action(state, int(j), cand[k])
                if action is not None:
                    return action
        return None

    def _buffers(self, state: np.ndarray, j: int) -> np.ndarray:
        """Buffer candidates for ``j``: DESIGN.md's samplers plus free C-space samples."""
        return np.concatenate([buffer_candidates(self.case, state, j, self.rng),
                               self.checker.free_samples(state, j, CSPACE_SAMPLES, self.rng)])

    @staticmethod
    def state_key(state: np.ndarray) -> bytes:
        """A hashable key of ``state`` quantised to ``STATE_KEY_STEP`` m and rad."""
        q = np.round(np.asarray(state) / STATE_KEY_STEP).astype(np.int64)
        return q.tobytes()

    def _revisits(self, state: np.ndarray, obj: int, pose: np.ndarray) -> bool:
        """Whether moving ``obj`` to ``pose`` returns to a state this episode has been in."""
        nxt = state.copy()
        nxt[obj] = pose
        return self.state_key(nxt) in self.visited

    def _first_executable(self, state: np.ndarray, options: list) -> Action | None:
        """Try options ``(score, obj, pose, beneficiary)`` best first; pushes are tried a limited number
        of times in all and per object (each failed push may cost an OMPL time-out)."""
        options.sort(key=lambda o: o[0])
        push_tries = 0
        per_object: dict[int, int] = {}
        for _, obj, pose, beneficiary in options:
            if self._revisits(state, obj, pose):
                continue
            if self.checker.uses_push(obj):
                if (push_tries >= PUSH_ATTEMPTS_PER_STEP
                        or per_object.get(obj, 0) >= PUSH_ATTEMPTS_PER_OBJECT):
                    continue
                push_tries += 1
                per_object[obj] = per_object.get(obj, 0) + 1
            action = self.checker.make_action(state, obj, pose)
            if action is not None:
                self.chosen_for = beneficiary
                return action
        return None

    def run(self, deadline: float) -> Episode:
        """Greedy steps until solved, ``max_actions`` or ``deadline`` (``time.monotonic``)."""
        state = self.case.start.copy()
        self.visited = {self.state_key(state)}
        actions: list[Action] = []
        step_times: list[float] = []
        while len(actions) < self.params.max_actions and time.monotonic() < deadline:
            off = ~self.case.at_goal(state)
            if not off.any():
                break
            t0 = time.monotonic()
            action = self.direct_to_goal(state, off)
            self.priority = set()
            if action is None and time.monotonic() - t0 < self.params.step_budget_s:
                action = self.clear_goals(state, off)
                if action is not None:
                    self.priority = {self.chosen_for}
            if action is None:
                action = self.random_action(state, off)
            step_times.append(time.monotonic() - t0)
            if action is None:
                break
            actions.append(action)
            state = action.apply(state)
            self.visited.add(self.state_key(state))
        return Episode(actions, self.case.is_solved(state), step_times)


def run_restart(case: Case, params: HBFSParams, index: int, deadline_s: float) -> Episode:
    """One restart with the ``index``-th child seed; ``deadline_s`` is seconds from now."""
    child = np.random.SeedSequence(params.seed).spawn(index + 1)[index]
    rng = np.random.default_rng(child)
    ompl_seed = int(child.generate_state(1)[0] % (2**31 - 1)) + 1
    checker = MoveChecker(case, margin=params.margin, seed=ompl_seed)
    if params.published:
        policy = PaperHBFSEpisode(case, params, rng, checker)
    else:
        noise = 0.0 if index == 0 else params.restart_noise
        policy = HBFSEpisode(case, params, rng, checker, noise)
    episode = policy.run(time.monotonic() + deadline_s)
    episode.seed_index = index
    return episode


def plan_hbfs(case: Case, params: HBFSParams = HBFSParams(), progress=None) -> Plan:
    """Plan with HBFS restarts and return the best :class:`Plan`.

    Args:
        progress: optional callable ``progress(done, total, best_actions)``.
    """
    t0 = time.monotonic()
    bound = robust_lower_bound(case).actions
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
        with ProcessPoolExecutor(max_workers=params.workers, mp_context=worker_context()) as pool:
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
