"""PMMR: parallel Monte Carlo tree search for rearrangement with two primitives.

Each step searches from the current state (tree selection with virtual visits,
progressive widening, biased rollouts; :mod:`planning.pmmr.tree`,
:mod:`planning.pmmr.rollout`), executes the root child with the highest Q in the
planner's model, and searches again from the new state, reusing that child's
subtree. The plan is the sequence of executed actions ("PMMR-X": X seconds of
search per step).

Tree parallelisation: the main process owns the tree and does selection and
expansion; rollouts go to worker processes in tasks of ``rollouts_per_task``
simulations. Workers build the case's static geometry once (pool initializer)
and receive only pose arrays and a task seed, so a task's result does not
depend on which worker ran it. In-flight simulations count as virtual visits.
No ``multiprocessing.Manager``: the master counts its own futures. The pool is
shut down, with its processes, on return, error and Ctrl-C.

Beyond the paper: the executed child's subtree is reused (its nodes and their
untried candidates; its statistics are reset, since they were measured against
the old root's base reward); every goal node the tree reaches and every rollout
that reaches the goal is a complete plan, and the shortest one that passes the
validator is kept (anytime); the search ends as soon as a complete plan meets the
lower bound from the current state (objects off goal + MFVS of the tolerance-robust
dependency graph, :func:`planning.robust_dependency.robust_lower_bound`), which no plan
can beat; push feasibility comes from the configuration-space grid. The default
``action_set="targeted"`` expands nodes with the A* move set (goal moves, buffer
moves of the objects in the way; children ordered by the A* move-set heuristic of
their state) and rolls out with the goal-directed policy of
:mod:`planning.pmmr.targeted_rollout`; ``"paper"`` keeps the release's sampling and
random rollouts for the ablations. While a validated complete plan continues the
executed history, the step executes its next move (``follow_incumbent``), so the
result is never worse than a plan already found; while none is known, a step may
search past its budget (``plan_wait``) rather than commit blind. The release's
bugs are not repeated: a child's goal flags are computed on the child's own
state, every worker has its own seed, rewards use one formula everywhere.
"""
from __future__ import annotations

import os
import time
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from dataclasses import asdict, dataclass

import numpy as np

from planning.actions import Action
from planning.astar import AStarParams, AStarSearch
from planning.case import Case
from planning.moves import DEFAULT_MARGIN, MoveChecker
from planning.plan_io import Plan
from planning.pmmr.rollout import ROLLOUT_POLICIES, RewardModel, rollouts
from planning.pmmr.targeted_rollout import targeted_checker
from planning.pmmr.tree import (Node, add_virtual, backpropagate, best_child_by_ucb,
                                best_root_child, should_widen)
from planning.process_context import worker_context
from planning.robust_dependency import robust_lower_bound
from planning.sampling import EXPANSION_COUNTS, buffer_candidates, goal_variants
from planning.validator import validate_actions

#: Expansion candidates per push-only object drawn from its free configuration space.
CSPACE_SAMPLES = 16
#: Pending rollout tasks per worker (keeps workers busy while the master selects).
TASKS_PER_WORKER = 2
#: ``PMMRParams.action_set`` values: each names the rollout policy it uses too.
ACTION_SETS = ROLLOUT_POLICIES


@dataclass(frozen=True)
class PMMRParams:
    """PMMR settings (DESIGN.md's values are the defaults).

    Attributes:
        seed: base seed of the master's and the tasks' randomness.
        workers: rollout worker processes (1 = rollouts in this process).
        budget_s: search seconds per step ("PMMR-X").
        iterations: simulations per step; with ``workers=1`` the run is deterministic
            when this, not the clock, ends each step (``budget_s`` then only caps it).
        max_actions: the plan stops unsolved after this many executed actions.
        c: exploration constant.
        top_k: rewards kept per node for Q.
        depth: tree depth limit below the root; ``None`` = ``2 N + 2``.
        base_reward: subtract ``R_b`` (the ablation ``--no-base-reward`` turns it off).
        beta, gamma: rollout return blend and discount.
        fpu: first-play value of the release's widening rule (used when ``widen_k`` = 0).
        widen_k, widen_alpha: progressive widening, children <= ceil(k (N + 1)^alpha).
        rollouts_per_task: simulations per worker task (and per selected leaf).
        margin: safety margin (m) of placement and push checks.
        reuse_subtree: keep the executed child's subtree for the next step.
        incumbent: a warm start: moves ``((obj, (x, y, yaw)), ...)`` believed to solve the
            case from its start (e.g. the rest of the previous plan in a percept-plan-act
            loop). When they still do, they are the first best complete plan.
        plan_wait: while no complete plan through the executed history is known, a step
            searches on past ``budget_s``, up to ``plan_wait * budget_s`` (1 = the paper's
            fixed step; not used when ``iterations`` ends the steps).
        plan_limit: the longest complete plan kept as the anytime plan (``None``:
            ``max_actions``). The percept-plan-act loop searches one step per call
            (``max_actions`` 1) and passes the actions it has left here.
        action_set: ``"targeted"`` (default; beyond the paper): tree expansions use the A*
            move set (goal moves, and buffer moves of the objects in the way, ranked;
            :meth:`planning.astar.AStarSearch.successors`), children ordered by the
            A* move-set heuristic of their state, and rollouts use the targeted policy
            (:mod:`planning.pmmr.targeted_rollout`); ``"paper"``: the release's sampled action
            set and theta_sim-biased random rollouts.
        buffer_pool: buffer poses per object in the way (``action_set="targeted"``).
        follow_incumbent: when the best complete plan seen continues the executed
            history, execute its next move rather than the highest-Q child, so the
            result is never worse than a plan already found (off: the paper's rule).
        anytime: the plan is the best complete plan seen when that is shorter than the
            executed one, and a complete plan at the lower bound is taken whole (off: the
            paper's rule, the plan is the executed steps, solved or not).
    """

    seed: int = 0
    workers: int = 1
    budget_s: float = 4.0
    iterations: int | None = None
    max_actions: int = 20
    c: float = 1.5
    top_k: int = 100
    depth: int | None = None
    base_reward: bool = True
    beta: float = 0.5
    gamma: float = 0.9
    fpu: float = 0.7
    widen_k: float = 2.0
    widen_alpha: float = 0.5
    rollouts_per_task: int = 4
    margin: float = DEFAULT_MARGIN
    reuse_subtree: bool = True
    incumbent: tuple = ()
    plan_wait: float = 3.0
    plan_limit: int | None = None
    action_set: str = "targeted"
    buffer_pool: int = 4
    follow_incumbent: bool = True
    anytime: bool = True


# ----------------------------------------------------------------- workers
_WORKER: dict = {}


def _init_worker(case: Case, margin: float, seed: int, action_set: str) -> None:
    """Pool initializer: the case's static geometry lives in the worker process."""
    _WORKER["case"] = case
    _WORKER["checker"] = _rollout_checker(case, margin, seed, action_set)


def _rollout_checker(case: Case, margin: float, seed: int, action_set: str) -> MoveChecker:
    """The rollouts' checker: the targeted policy's grid-only one, or the paper's."""
    if action_set == "targeted":
        return targeted_checker(case, margin, seed)
    return MoveChecker(case, margin=margin, seed=seed)


def _rollout_task(state, depth, cost, max_depth, rewards: RewardModel, count, task_seed, policy):
    """``count`` rollouts from one leaf in a worker: returns, a solving move list (or None), pid."""
    case, checker = _WORKER["case"], _WORKER["checker"]
    rng = np.random.default_rng(task_seed)
    values, solution = rollouts(case, checker, rewards, state, depth, cost, max_depth, count, rng,
                                policy)
    return values, solution, os.getpid()


def reset_statistics(node: Node) -> int:
    """Zero the visit and reward statistics of a reused subtree; returns its node count.

    The subtree's structure (children, untried candidates, grids in the caches) is
    what is worth keeping: its rewards were measured against the old root's base
    reward and depth, so they would bias the next search towards old nodes.
    """
    count, stack = 0, [node]
    while stack:
        n = stack.pop()
        n.visits, n.virtual, n.top, n.reward_sum = 0, 0, [], 0.0
        count += 1
        stack.extend(n.children)
    return count


# ----------------------------------------------------------------- search
class PMMRSearch:
    """The tree, the master's randomness and checker, and the step loop."""

    def __init__(self, case: Case, params: PMMRParams, pool: ProcessPoolExecutor | None):
        self.case = case
        self.params = params
        self.pool = pool
        self.seeds = np.random.SeedSequence(params.seed)
        self.rng = np.random.default_rng(self.seeds.spawn(1)[0])
        if params.action_set not in ACTION_SETS:
            raise ValueError(f"unknown PMMR action set {params.action_set!r}; "
                             f"expected one of {ACTION_SETS}")
        self.moves = None
        if params.action_set == "targeted":
            self.moves = AStarSearch(case, AStarParams(seed=params.seed + 1, margin=params.margin))
            self.checker = self.moves.checker
        else:
            self.checker = MoveChecker(case, margin=params.margin, seed=params.seed + 1)
        self.max_rel_depth = params.depth if params.depth is not None else 2 * case.n + 2
        self.task_counter = 0
        self.best_complete: list[tuple[int, np.ndarray]] | None = None
        self.best_complete_cost = np.inf
        self.worker_pids: set[int] = set()
        self.rollout_checker = (self.checker if pool is not None or self.moves is None else
                                _rollout_checker(case, params.margin, params.seed + 101,
                                                 params.action_set))
        self.stats = {"simulations": 0, "expansions": 0, "steps": 0, "reused_nodes": 0,
                      "anytime_plan_used": 0, "plans_rejected": 0, "incumbent_steps": 0}

    # -- tree construction --------------------------------------------------
    def make_node(self, state, depth, cost, parent=None, action=None) -> Node:
        at = self.case.at_goal(state)  # the child's own state (the release used the parent's)
        return Node(state=state, depth=depth, cost=cost, at_goal=at, solved=bool(at.all()),
                    parent=parent, action=action)

    def _candidates(self, node: Node) -> list:
        """Untried moves from ``node``, best first (see ``PMMRParams.action_set``)."""
        if self.moves is not None:
            return self._targeted_candidates(node)
        return self._paper_candidates(node)

    def _targeted_candidates(self, node: Node) -> list:
        """The A* move set at ``node``, ordered by the lower bound of the child state
        (then goal moves before buffer moves, then the move set's own ranking)."""
        moves = self.moves.successors(node.state, self.params.buffer_pool)
        h = []
        for obj, pose in moves:
            child = node.state.copy()
            child[obj] = pose
            h.append(self.moves.heuristic(child, node.state, obj))
        return [moves[k] for k in np.argsort(h, kind="stable")]

    def _paper_candidates(self, node: Node) -> list:
        """Feasible moves from ``node``: direct-to-goal ones first, then the rest shuffled."""
        direct, rest = [], []
        for i in range(self.case.n):
            if not node.at_goal[i]:
                poses = goal_variants(self.case.goal[i], self.case.tolerance.position,
                                      self.case.objects[i].symmetry, float(node.state[i, 2]))
                ok = np.flatnonzero(self.checker.feasible_mask(node.state, i, poses))
                if len(ok) == 0:
                    ok = np.flatnonzero(self.checker.feasible_mask(node.state, i, poses,
                                                                   margin=0.0))
                if len(ok):
                    direct.append((i, poses[ok[0]]))
            cand = buffer_candidates(self.case, node.state, i, self.rng, EXPANSION_COUNTS)
            if self.checker.uses_push(i):
                # the feasibility grid is built for this state anyway: sample its free space
                cand = np.concatenate([cand, self.checker.free_samples(
                    node.state, i, CSPACE_SAMPLES, self.rng, conservative=False)])
            ok = np.flatnonzero(self.checker.feasible_mask(node.state, i, cand))
            rest += [(i, cand[k]) for k in ok]
        order = self.rng.permutation(len(rest))
        costs = [float(self.checker.cost_estimate(node.state, i, p[None])[0]) for i, p in direct]
        direct = [direct[k] for k in np.argsort(costs, kind="stable")]
        return direct + [rest[k] for k in order]

    def expand(self, node: Node) -> Node | None:
        if node.candidates is None:
            node.candidates = self._candidates(node)
        if not node.candidates:
            node.exhausted = True
            return None
        obj, pose = node.candidates.pop(0)
        if not node.candidates:
            node.exhausted = True
        state = node.state.copy()
        state[obj] = pose
        cost = float(self.checker.cost_estimate(node.state, obj, pose[None])[0])
        child = self.make_node(state, node.depth + 1, node.cost + cost, node, (obj, pose))
        node.children.append(child)
        self.stats["expansions"] += 1
        if child.solved:
            self._record_complete(child)
        return child

    def _tree_moves(self, node: Node) -> list:
        """The moves from the episode's start to ``node``: executed history + tree path."""
        moves = []
        n = node
        while n.parent is not None:
            moves.append(n.action)
            n = n.parent
        return self.history_moves + moves[::-1]

    def _record_complete(self, node: Node, tail: list | None = None, cost: float = 0.0) -> None:
        """Keep the complete plan through ``node`` (plus a rollout's ``tail``) if it is the best."""
        moves = self._tree_moves(node) + list(tail or [])
        total = node.cost + cost
        if self.best_complete is None or (len(moves), total) < (len(self.best_complete),
                                                                 self.best_complete_cost):
            # only plans whose pushes have exact paths are kept: rollouts and expansions
            # decide pushes on C-space grids, which can be optimistic
            limit = self.params.plan_limit or self.params.max_actions
            if len(moves) > limit or not self._executable(moves):
                self.stats["plans_rejected"] += 1
                return
            self.best_complete = moves
            self.best_complete_cost = total

    def _record_rollout_solution(self, leaf: Node, solution: list | None) -> None:
        if solution is None:
            return
        if self.best_complete is not None and \
                len(self._tree_moves(leaf)) + len(solution) >= len(self.best_complete):
            return
        s, cost = leaf.state.copy(), 0.0
        for obj, pose in solution:
            cost += float(self.checker.cost_estimate(s, obj, pose[None])[0])
            s[obj] = pose
        self._record_complete(leaf, solution, cost)

    # -- one simulation -----------------------------------------------------
    def select(self, root: Node) -> list[Node]:
        node, path = root, [root]
        while True:
            if node.solved or node.depth - root.depth >= self.max_rel_depth:
                return path
            if should_widen(node, self.params.c, self.params.fpu, self.params.widen_k,
                            self.params.widen_alpha):
                child = self.expand(node)
                if child is not None:
                    path.append(child)
                    return path
            child, _ = best_child_by_ucb(node, self.params.c)
            if child is None:
                return path
            node = child
            path.append(node)

    def terminal_value(self, leaf: Node, root: Node, rewards: RewardModel) -> float | None:
        """The value of a leaf that is not simulated (solved, depth limit, dead end)."""
        rel = leaf.depth - root.depth
        if leaf.solved or rel >= self.max_rel_depth:
            return rewards.state_reward(leaf.at_goal, leaf.cost - root.cost) * rewards.gamma ** rel
        if leaf.exhausted and not leaf.children:
            return 0.0
        return None

    def _task_args(self, leaf: Node, root: Node, rewards: RewardModel):
        self.task_counter += 1
        seed = int(np.random.SeedSequence([self.params.seed, 7, self.task_counter])
                   .generate_state(1)[0])
        return (leaf.state, leaf.depth - root.depth, leaf.cost - root.cost,
                self.max_rel_depth, rewards, self.params.rollouts_per_task, seed,
                self.params.action_set)

    # -- one step -----------------------------------------------------------
    def search(self, root: Node, lower_bound_here: int) -> None:
        """Grow the tree under ``root`` until the step's budget, iterations or an optimal plan."""
        p = self.params
        rewards = RewardModel.for_root(self.case, root.at_goal, p.base_reward, p.beta, p.gamma)
        start = time.monotonic()
        deadline, longest = start + p.budget_s, start + p.budget_s * max(1.0, p.plan_wait)
        done = 0
        in_flight: dict = {}
        limit = p.iterations if p.iterations is not None else float("inf")
        try:
            while done < limit:
                now = time.monotonic()
                if now >= longest or (now >= deadline and self._plan_continues_history()):
                    break
                if p.anytime and self._optimal_found(lower_bound_here):
                    break
                if self.pool is not None and len(in_flight) >= p.workers * TASKS_PER_WORKER:
                    done += self._collect(in_flight, block=True)
                    continue
                path = self.select(root)
                leaf = path[-1]
                value = self.terminal_value(leaf, root, rewards)
                if value is not None:
                    backpropagate(path, [value], p.top_k, virtual=False)
                    done += 1
                    if not root.expandable and all(self._dead(c) for c in root.children):
                        break
                    continue
                args = self._task_args(leaf, root, rewards)
                if self.pool is None:
                    rng = np.random.default_rng(args[-2])
                    vals, solution = rollouts(self.case, self.rollout_checker, rewards, *args[:4],
                                              p.rollouts_per_task, rng, p.action_set)
                    self._record_rollout_solution(leaf, solution)
                    backpropagate(path, vals, p.top_k, virtual=False)
                    done += len(vals)
                else:
                    add_virtual(path)
                    in_flight[self.pool.submit(_rollout_task, *args)] = path
                    done += self._collect(in_flight, block=False)
        finally:
            while in_flight:
                self._collect(in_flight, block=True)
        self.stats["simulations"] += done

    def _plan_continues_history(self) -> bool:
        """Whether a complete plan through the executed history is known."""
        return self.best_complete is not None and self._same_prefix(self.best_complete)

    def _dead(self, node: Node) -> bool:
        return node.exhausted and all(self._dead(c) for c in node.children) and not node.solved

    def _collect(self, in_flight: dict, block: bool) -> int:
        if not in_flight:
            return 0
        done_set, _ = wait(list(in_flight), timeout=None if block else 0,
                           return_when=FIRST_COMPLETED)
        n = 0
        for fut in done_set:
            path = in_flight.pop(fut)
            vals, solution, pid = fut.result()
            self.worker_pids.add(pid)
            self._record_rollout_solution(path[-1], solution)
            backpropagate(path, vals, self.params.top_k, virtual=True)
            n += len(vals)
        return n

    def _optimal_found(self, lower_bound_here: int) -> bool:
        """Whether the best complete plan cannot be beaten: it continues the executed history
        and meets the bound from here, or it meets the bound from the start."""
        if self.best_complete is None:
            return False
        n = len(self.best_complete)
        return n <= self.start_bound or (self._same_prefix(self.best_complete)
                                         and n <= len(self.history_moves) + lower_bound_here)

    # -- the step loop ------------------------------------------------------
    def run(self) -> tuple[list[Action], list[float]]:
        """Search, execute, repeat; returns the executed actions and per-step seconds."""
        case, p = self.case, self.params
        self.history_moves: list[tuple[int, np.ndarray]] = []
        actions: list[Action] = []
        step_times: list[float] = []
        root = self.make_node(case.start.copy(), 0, 0.0)
        self.root_state = root.state
        self.start_bound = robust_lower_bound(case).actions
        self._adopt_incumbent()
        while not root.solved and len(actions) < p.max_actions:
            t0 = time.monotonic()
            bound = robust_lower_bound(case, root.state).actions
            self.search(root, bound)
            self.stats["steps"] += 1
            if p.anytime and self._optimal_found(bound):
                step_times.append(time.monotonic() - t0)
                if self._same_prefix(self.best_complete):
                    tail = self._materialise(self.best_complete[len(self.history_moves):],
                                             root.state)
                    if tail is not None:
                        return actions + tail, step_times
                else:
                    whole = self._materialise(self.best_complete, case.start.copy())
                    if whole is not None:
                        self.stats["anytime_plan_used"] = 1
                        return whole, step_times
                self.best_complete = None  # a push path failed: keep searching
            child, action = self._execute_best(root)
            step_times.append(time.monotonic() - t0)
            if child is None:
                break
            actions.append(action)
            self.history_moves.append(child.action)
            self.root_state = child.state
            if p.reuse_subtree:
                child.parent = None
                self.stats["reused_nodes"] += reset_statistics(child)
                root = child
            else:
                root = self.make_node(child.state, child.depth, child.cost)
        return (self._better_of(actions) if p.anytime else actions), step_times

    def _adopt_incumbent(self) -> None:
        """Take ``params.incumbent`` as the best complete plan if it still solves the case."""
        moves = [(int(obj), np.asarray(pose, dtype=float)) for obj, pose in self.params.incumbent]
        if not moves or not self._executable(moves):
            return
        s, cost = self.case.start.copy(), 0.0
        for obj, pose in moves:
            cost += float(self.checker.cost_estimate(s, obj, pose[None])[0])
            s[obj] = pose
        self.best_complete, self.best_complete_cost = moves, cost
        self.stats["incumbent_adopted"] = 1

    def _better_of(self, actions: list[Action]) -> list[Action]:
        """The executed plan, or the best complete plan seen if that is shorter (anytime)."""
        state = self.case.start.copy()
        for a in actions:
            state = a.apply(state)
        solved = self.case.is_solved(state)
        if self.best_complete is None or (solved and len(self.best_complete) >= len(actions)):
            return actions
        alternative = self._materialise(self.best_complete, self.case.start.copy())
        if alternative is None:
            return actions
        self.stats["anytime_plan_used"] = 1
        return alternative

    def _execute_best(self, root: Node) -> tuple[Node | None, Action | None]:
        """Make the best root child executable (push path); drop children that cannot be.

        Best: highest Q; ties (typically all Q = 0 when no simulation earned more than the
        base reward) go to the child whose own state scores best, then to visits.
        """
        rewards = RewardModel.for_root(self.case, root.at_goal, self.params.base_reward)
        followed = self._incumbent_child(root) if self.params.follow_incumbent else None
        if followed is not None:
            obj, pose = followed.action
            action = self.checker.make_action(root.state, obj, pose)
            if action is not None:
                self.stats["incumbent_steps"] += 1
                return followed, action
            root.children.remove(followed)
            self.best_complete = None
        while True:
            child = best_root_child(
                root, lambda ch: rewards.state_reward(ch.at_goal, ch.cost - root.cost))
            if child is None:
                child = self.expand(root) if root.expandable else None
                if child is None:
                    return None, None
            obj, pose = child.action
            action = self.checker.make_action(root.state, obj, pose)
            if action is not None:
                return child, action
            root.children.remove(child)

    def _incumbent_child(self, root: Node) -> Node | None:
        """The root child that makes the next move of the best complete plan, when that plan
        continues the executed history (made if the tree does not hold it yet)."""
        plan = self.best_complete
        k = len(self.history_moves)
        if plan is None or len(plan) <= k or not self._same_prefix(plan):
            return None
        obj, pose = plan[k]
        for child in root.children:
            if child.action[0] == obj and np.array_equal(child.action[1], pose):
                return child
        state = root.state.copy()
        state[obj] = pose
        cost = float(self.checker.cost_estimate(root.state, obj, pose[None])[0])
        child = self.make_node(state, root.depth + 1, root.cost + cost, root, (obj, pose))
        root.children.append(child)
        return child

    def _executable(self, moves: list) -> bool:
        """Whether ``moves`` (from the episode's start, through the executed history) has
        exact push paths and passes the validator from the current root."""
        tail = self._materialise(moves[len(self.history_moves):], self.root_state)
        if tail is None:
            return False
        report = validate_actions(self.case, tail, start=self.root_state)
        return report.valid and report.solved

    def _same_prefix(self, moves: list) -> bool:
        """Whether ``moves`` starts with the executed history (same objects and poses)."""
        if len(moves) < len(self.history_moves):
            return False
        return all(a[0] == b[0] and np.array_equal(a[1], b[1])
                   for a, b in zip(moves, self.history_moves))

    def _materialise(self, moves, state) -> list[Action] | None:
        """Executable actions for ``moves`` from ``state`` if they solve the case, else None."""
        out = self.checker.actions_for(state, moves)
        if out is None:
            return None
        s = np.array(state, dtype=float)
        for a in out:
            s = a.apply(s)
        return out if self.case.is_solved(s) else None


def plan_pmmr(case: Case, params: PMMRParams = PMMRParams(), progress=None) -> Plan:
    """Plan ``case`` with PMMR and return the executed sequence as a :class:`Plan`."""
    t0 = time.monotonic()
    pool = None
    if params.workers > 1:
        pool = ProcessPoolExecutor(max_workers=params.workers, mp_context=worker_context(),
                                   initializer=_init_worker,
                                   initargs=(case, params.margin, params.seed + 101,
                                             params.action_set))
    try:
        search = PMMRSearch(case, params, pool)
        actions, step_times = search.run()
    finally:
        if pool is not None:
            pool.shutdown(wait=True, cancel_futures=True)
    state = case.start.copy()
    for a in actions:
        state = a.apply(state)
    return Plan(case=case.name, planner="pmmr", params=asdict(params), actions=actions,
                solved=case.is_solved(state), plan_time_s=time.monotonic() - t0,
                max_step_time_s=max(step_times, default=0.0),
                extra={"lower_bound": search.start_bound, **search.stats,
                       "worker_pids": len(search.worker_pids)})
