"""HBFS as the paper publishes it (Alg. 1), without our refinements: ``hbfs:paper``.

The public release has no HBFS (``../shared/reference/remp-upstream.md``, section 7), so
this follows the paper's text (``../shared/DESIGN.md``, "HBFS (paper, Alg. 1)"). Each
step looks at the current state and executes the first of:

1. **Direct moves.** Among the objects off their goals whose exact goal pose is free
   (the moved footprint inflated by the safety margin clears the others; a push-only
   object also needs a push path), the move of least paper cost.
2. **Blockers moved away.** For each object off its goal, the objects that occupy its goal
   (whose footprints come within the margin of it, the test step 1 failed on) move
   *towards their own goals* (``SampleCounts.around_goal`` poses 3-15 cm around the
   blocker's goal), *else to a random free pose* (``SampleCounts.random`` uniform poses);
   the target must be free and clear the blocked goal by the margin. Options are taken
   cheapest first. ``HBFSParams(towards="step")`` reads "towards" as the release greedy's
   rule (b) instead: the blocker's line to its goal in 2 cm steps.
3. **A random valid action**: a random object (every object alike) to a random sampled
   pose (DESIGN.md's expansion samplers; ``HBFSParams(random_poses="uniform")``: uniform
   poses only).

Action costs are the paper's (:mod:`planning.cost`; a push ranked by its straight-line
estimate, then its planned path); placement checks are the shared footprint geometry and
push feasibility the shared push planner (:class:`planning.moves.MoveChecker`), or, with
``HBFSParams.push_check="rrt"``, first an RRT-Connect call under ``RRT_CHECK_TIMEOUT_S``
as the paper's code checks a push (a time-out is a "no"). The three readings are measured
against each other by ``benchmarks/hbfs_paper_readings.py``.

What is left out, against :class:`planning.hbfs.search.HBFSEpisode` (``hbfs``, "ours"): goal-region
poses when only the margin blocks the exact goal, the ranking of candidates by the other
goals they would block, the corridor blockers of a push-only object whose free goal has no
push path (here it waits for step 3), C-space buffer samples, the priority of the object
whose goal was just cleared, the visited-state set (a step may return to an earlier state)
and the restarts' cost noise. Restarts differ only by their seeds, as in the paper.
"""
from __future__ import annotations

import time

import numpy as np
import shapely

from planning.actions import Action
from planning.case import Case
from planning.geometry import inflate
from planning.greedy import towards_goal_poses
from planning.hbfs.params import Episode
from planning.motion.ompl_path import plan_rrt_connect
from planning.motion.push_planner import MarginPolicy
from planning.moves import MoveChecker
from planning.sampling import EXPANSION_COUNTS, around, buffer_candidates, uniform

#: ``HBFSParams.push_check="rrt"``: RRT-Connect's time limit per candidate push (s), the
#: upper end of the paper's 0.1-0.3 s (DESIGN.md).
RRT_CHECK_TIMEOUT_S = 0.3
#: Push-path attempts per step, over its three rules together (each failed attempt may
#: cost a push-planner time-out).
PUSH_ATTEMPTS_PER_STEP = 6


class PaperHBFSEpisode:
    """One restart of the published HBFS, with its own RNG and move checker.

    Args:
        case: the case.
        params: :class:`planning.hbfs.params.HBFSParams` (``max_actions``, ``margin``).
        rng: this restart's generator (all sampling).
        checker: this restart's move checker.
    """

    def __init__(self, case: Case, params, rng: np.random.Generator, checker: MoveChecker):
        self.case = case
        self.params = params
        self.rng = rng
        self.checker = checker
        self.rule = ""
        self._pushes = 0       # push-path attempts of the current step
        self._rrt_calls = 0    # RRT-Connect feasibility checks (push_check "rrt")
        self._goal_zones = [inflate(o.footprint(g), params.margin)
                            for o, g in zip(case.objects, case.goal)]

    # -- step 1 ---------------------------------------------------------------
    def direct_to_goal(self, state: np.ndarray, off: np.ndarray) -> Action | None:
        """The least-cost executable move of an object off its goal to its exact goal."""
        options = []
        for i in np.flatnonzero(off):
            i = int(i)
            goal = self.case.goal[i][None, :]
            if self.checker.free_mask(state, i, goal)[0]:
                options.append((float(self.checker.cost_estimate(state, i, goal)[0]), i,
                                self.case.goal[i]))
        return self._cheapest_executable(state, options)

    # -- step 2 ---------------------------------------------------------------
    def occupants(self, state: np.ndarray, i: int) -> list[int]:
        """Objects whose true footprint comes within the margin of ``i``'s goal footprint."""
        polys = self.case.footprints(state)
        return [j for j in range(self.case.n)
                if j != i and shapely.intersects(polys[j], self._goal_zones[i])]

    def clear_goals(self, state: np.ndarray, off: np.ndarray) -> Action | None:
        """Move an occupant of some object's goal towards its own goal (per
        ``HBFSParams.towards``), else to a random free pose, clear of that goal; cheapest
        first (tier by tier)."""
        counts = EXPANSION_COUNTS
        pairs = [(int(i), j) for i in np.flatnonzero(off) for j in self.occupants(state, int(i))]

        def towards(j: int) -> np.ndarray:
            if self.params.towards == "step":
                return towards_goal_poses(self.case, state, j)
            return around(self.case.goal[j], counts.around_goal, self.rng)

        for sampler in (towards,
                        lambda j: uniform(self.case, self.case.objects[j], counts.random,
                                          self.rng)):
            options = []
            for i, j in pairs:
                cand = sampler(j)
                ok = self.checker.free_mask(state, j, cand)
                if not ok.any():
                    continue
                cand = cand[ok]
                clear = ~shapely.intersects(self.case.objects[j].footprints(cand),
                                            self._goal_zones[i])
                cand = cand[clear]
                for cost, pose in zip(self.checker.cost_estimate(state, j, cand), cand):
                    options.append((float(cost), j, pose))
            action = self._cheapest_executable(state, options)
            if action is not None:
                return action
        return None

    # -- step 3 ---------------------------------------------------------------
    def random_action(self, state: np.ndarray) -> Action | None:
        """A random object to a random free sampled pose (objects in random order; the
        poses per ``HBFSParams.random_poses``)."""
        for j in self.rng.permutation(self.case.n):
            j = int(j)
            if self.params.random_poses == "uniform":
                cand = uniform(self.case, self.case.objects[j], EXPANSION_COUNTS.random,
                               self.rng)
            else:
                cand = buffer_candidates(self.case, state, j, self.rng)
            cand = cand[self.checker.free_mask(state, j, cand)]
            for k in self.rng.permutation(len(cand)):
                if self.checker.uses_push(j):
                    if self._pushes >= PUSH_ATTEMPTS_PER_STEP:
                        break
                    self._pushes += 1
                action = self._make_action(state, j, cand[k])
                if action is not None:
                    return action
        return None

    def _make_action(self, state: np.ndarray, obj: int, pose: np.ndarray) -> Action | None:
        """The checker's action, after (``push_check="rrt"``, for a push) an RRT-Connect
        feasibility check under ``RRT_CHECK_TIMEOUT_S`` as the paper's code makes it: a
        push RRT-Connect does not solve in time counts as infeasible."""
        if self.checker.uses_push(obj) and self.params.push_check == "rrt":

            spec = self.case.objects[obj]
            obstacles = [fp for k, fp in enumerate(self.case.footprints(state)) if k != obj]
            policy = MarginPolicy(spec.polygon, obstacles, self.case.workspace.bounds,
                                  self.params.margin, start=state[obj], target=pose,
                                  reach=self.case.workspace.reach)
            self._rrt_calls += 1
            seed = int(self.rng.integers(1, 2**31 - 1))
            result = plan_rrt_connect(policy.valid_pose, state[obj], pose,
                                      self.case.workspace.bounds, spec.radius,
                                      timeout_s=RRT_CHECK_TIMEOUT_S, seed=seed, simplify=False)
            if result.status != "exact":
                return None
        return self.checker.make_action(state, obj, pose)

    def _cheapest_executable(self, state: np.ndarray, options: list) -> Action | None:
        """The first executable of ``options`` ``(cost, obj, pose)`` in cost order; push
        paths count against the step's ``PUSH_ATTEMPTS_PER_STEP``."""
        options.sort(key=lambda o: o[0])
        for _, obj, pose in options:
            if self.checker.uses_push(obj):
                if self._pushes >= PUSH_ATTEMPTS_PER_STEP:
                    continue
                self._pushes += 1
            action = self._make_action(state, obj, pose)
            if action is not None:
                return action
        return None

    def step(self, state: np.ndarray) -> Action | None:
        """The action of one step of Alg. 1 from ``state`` (``self.rule`` says which step
        chose it: ``"1"``, ``"2"`` or ``"3"``), or ``None`` when nothing can move."""
        off = ~self.case.at_goal(state)
        self._pushes = 0
        for rule, choose in (("1", lambda: self.direct_to_goal(state, off)),
                             ("2", lambda: self.clear_goals(state, off)),
                             ("3", lambda: self.random_action(state))):
            action = choose()
            if action is not None:
                self.rule = rule
                return action
        self.rule = ""
        return None

    def run(self, deadline: float):
        """Steps until solved, ``max_actions`` or ``deadline`` (``time.monotonic``); an
        :class:`planning.hbfs.params.Episode`."""
        state = self.case.start.copy()
        actions: list[Action] = []
        step_times: list[float] = []
        while (len(actions) < self.params.max_actions and time.monotonic() < deadline
               and not self.case.is_solved(state)):
            t0 = time.monotonic()
            action = self.step(state)
            step_times.append(time.monotonic() - t0)
            if action is None:
                break
            actions.append(action)
            state = action.apply(state)
        return Episode(actions, bool(self.case.is_solved(state)), step_times)
