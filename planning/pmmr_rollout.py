"""PMMR's reward shaping and biased rollouts (DESIGN.md, "PMMR").

Rewards: ``r_o`` = 0.7 per object at its goal (x1.1 for push-only objects);
``R_o(s)`` their sum; the goal reward ``R_g = 2 * 0.7 * N``; the base reward
``R_b = R_o(s_0)`` of the search root. A state reached with accumulated cost
``c`` (since the root) scores ``R = max(0, (R_g if solved else R_o(s)) - c - R_b)``.
A rollout of ``m`` steps below the root returns
``max(beta * max_{i<m} R_i, R_m) * gamma^m`` with beta = 0.5, gamma = 0.9.

Rollout policy: at depth ``d`` (actions below the root), with probability
``theta_sim(d) = max(-0.106 + 0.231 d - 0.013 d^2, 0.2)`` try direct-to-goal
moves of the objects off their goals in random order; otherwise (or when none
is feasible) a random object's rollout-sized sample set (7 around goal, 7
random, 5 around current) in random order. Rollout states are new almost every
step, so a C-space grid per push (~25 ms) would dominate: rollouts accept a push
only along the straight sweep (position and yaw together, sampled every
``ROLLOUT_SWEEP_STEP``), a pessimistic but cheap test, and test the margin by
distance (:class:`RolloutScene`); tree expansion uses the grid and the
planners' exact checks. Costs are the straight-line estimates.

Targeted policy (``policy="targeted"``, beyond the paper; the default of
:class:`~planning.pmmr.PMMRParams`). Pushes are decided on a C-space grid
(``ROLLOUT_GRID_RESOLUTION``, cached per state and object), goal poses are those
of the A* move set, and a rollout step takes the first of:

1. a goal move of an off-goal object: push-only objects first, then objects whose
   goal lies outside every off-goal push-only object's corridor (the convex hull
   of its current and goal footprints); random within each class. Objects whose
   goal lies in a corridor come last, or, in ``TARGETED_DEFER_SHARE`` of the
   rollouts, wait until step 2 finds nothing;
2. a move of an object in the way (on the goal of an off-goal object or in a
   corridor; chosen with probability proportional to how many it obstructs) to a
   buffer drawn from a random subset of a grid over the workspace, ranked by the
   goals it would block, then the corridors it would enter, then travel; one of
   the best ``TARGETED_BUFFER_CHOICES`` at random;
3. the deferred goal moves; 4. a paper-style random move.

These rollouts end at the goal far more often than the paper's, so they rank
nodes by the actions a plan really needs and hand the planner complete plans
(anytime).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from planning.case import Case
import shapely

from planning.geometry import any_collision, inside_workspace
from planning.motion.sweep import interpolate_path
from planning.motion.push_planner import PushMotion
from planning.moves import MoveChecker
from planning.sampling import ROLLOUT_COUNTS, buffer_candidates, goal_variants

OBJECT_REWARD = 0.7
PUSH_ONLY_FACTOR = 1.1
#: Sampling step (m of vertex travel) of the rollouts' straight push sweep.
ROLLOUT_SWEEP_STEP = 0.004
#: Cell size (m) and yaw slices of the push C-space grid the targeted policy decides
#: pushes with (the planners' fine grid: a coarser one is faster per new state but
#: accepts pushes that have no exact path, so more rollout plans are rejected).
ROLLOUT_GRID_RESOLUTION = 0.005
ROLLOUT_GRID_YAW_BINS = 36
#: How many free candidates per object a rollout tries to sweep before giving up on it.
ROLLOUT_SWEEP_TRIES = 3
#: Rows of :func:`planning.sampling.goal_variants` the targeted policy tries as goal poses
#: (the exact goal and the four axis shifts by 0.8 of the tolerance, as the A* move set).
TARGETED_GOAL_ROWS = (0, 9, 10, 11, 12)
#: Spacing (m) of the targeted policy's buffer grid, and how many of its points a step draws.
TARGETED_BUFFER_STEP = 0.03
TARGETED_BUFFER_SAMPLES = 120
#: The targeted policy picks its buffer at random among this many best-ranked ones.
TARGETED_BUFFER_CHOICES = 3
#: Share of targeted rollouts that defer goal moves into push corridors (the others try
#: them in turn with the rest): each variant finds the shorter plans on some cases.
TARGETED_DEFER_SHARE = 0.5
#: Rollout policies: the paper's (theta_sim-biased random) and the targeted one.
ROLLOUT_POLICIES = ("paper", "targeted")


@dataclass(frozen=True)
class RewardModel:
    """Reward constants of one search.

    Attributes:
        object_rewards: ``(n,)`` reward per object at goal.
        goal_reward: ``R_g``.
        base_reward: ``R_b`` (0 when disabled for the ablation).
        beta, gamma: the rollout return's max-blend and discount.
    """

    object_rewards: np.ndarray
    goal_reward: float
    base_reward: float
    beta: float = 0.5
    gamma: float = 0.9

    @classmethod
    def for_root(cls, case: Case, root_at_goal: np.ndarray, use_base: bool = True,
                 beta: float = 0.5, gamma: float = 0.9) -> "RewardModel":
        r = np.array([OBJECT_REWARD * (PUSH_ONLY_FACTOR if o.push_only else 1.0)
                      for o in case.objects])
        base = float(r[root_at_goal].sum()) if use_base else 0.0
        return cls(r, 2.0 * OBJECT_REWARD * case.n, base, beta, gamma)

    def state_reward(self, at_goal: np.ndarray, cost: float) -> float:
        """``R`` of a state with goal flags ``at_goal`` reached at ``cost`` since the root."""
        value = self.goal_reward if at_goal.all() else float(self.object_rewards[at_goal].sum())
        return max(0.0, value - cost - self.base_reward)

    def rollout_return(self, rewards: list[float], depth: int) -> float:
        """``max(beta * max_{i<m} R_i, R_m) * gamma^m``; ``rewards`` = ``R_0..R_m``."""
        if not rewards:
            return 0.0
        earlier = max(rewards[:-1], default=0.0)
        return max(self.beta * earlier, rewards[-1]) * self.gamma ** depth


def theta_sim(depth: int) -> float:
    """Probability of trying direct-to-goal moves at rollout depth ``depth``."""
    return max(-0.106 + 0.231 * depth - 0.013 * depth * depth, 0.2)


def rollout(case: Case, checker: MoveChecker, rewards: RewardModel, state: np.ndarray,
            depth: int, cost: float, max_depth: int, rng: np.random.Generator,
            moves: list | None = None, policy: str = "paper") -> float:
    """One simulation from ``state`` at ``depth`` below the root with ``cost`` so far.

    ``policy`` is ``"paper"`` or ``"targeted"`` (module docstring). If ``moves`` is a
    list, the simulated moves ``(obj, pose)`` are appended to it, so a rollout that
    reaches the goal hands the planner a complete plan (anytime).
    """
    if policy not in ROLLOUT_POLICIES:
        raise ValueError(f"unknown rollout policy {policy!r}; expected one of {ROLLOUT_POLICIES}")
    scene = RolloutScene(case, state, checker.margin)
    at = case.at_goal(scene.state)
    trace = [rewards.state_reward(at, cost)]
    d = depth
    defer = rng.random() < TARGETED_DEFER_SHARE
    while d < max_depth and not at.all():
        move = None
        if policy == "targeted":
            first, deferred = _goal_move_classes(case, scene, at, rng)
            if not defer:
                first, deferred = first + deferred, []
            move = _direct_move(case, checker, scene, at, rng, TARGETED_GOAL_ROWS, first)
            if move is None:
                move = _unblocking_move(case, checker, scene, at, rng)
            if move is None:
                move = _direct_move(case, checker, scene, at, rng, TARGETED_GOAL_ROWS, deferred)
        elif rng.random() < theta_sim(d):
            move = _direct_move(case, checker, scene, at, rng)
        if move is None:
            move = _random_move(case, checker, scene, rng)
        if move is None:
            break
        obj, pose, c = move
        if moves is not None:
            moves.append((obj, pose.copy()))
        scene.move(obj, pose)
        s = scene.state
        cost += c
        d += 1
        at = case.at_goal(s)
        trace.append(rewards.state_reward(at, cost))
    return rewards.rollout_return(trace, d)


def rollouts(case: Case, checker: MoveChecker, rewards: RewardModel, state: np.ndarray,
             depth: int, cost: float, max_depth: int, count: int,
             rng: np.random.Generator, policy: str = "paper") -> tuple[list[float], list | None]:
    """``count`` rollouts; their returns and the shortest move list that reached the goal."""
    values, best = [], None
    for _ in range(count):
        moves: list = []
        values.append(rollout(case, checker, rewards, state, depth, cost, max_depth, rng, moves,
                              policy))
        end = np.array(state, dtype=float)
        for obj, pose in moves:
            end[obj] = pose
        if case.is_solved(end) and (best is None or len(moves) < len(best)):
            best = moves
    return values, best


class RolloutScene:
    """Fast free-space tests for rollouts: footprints of the current state, margin by distance.

    A target (or a sampled pose of a straight push) is free when its true footprint is
    inside the workspace and no other object's true footprint lies within ``margin``
    (``shapely.dwithin``: a round inflation, cheaper than buffering the footprint).
    """

    def __init__(self, case: Case, state: np.ndarray, margin: float):
        self.case = case
        self.margin = margin
        self.state = np.array(state, dtype=float)
        self.polys = case.footprints(self.state)

    def move(self, obj: int, pose: np.ndarray) -> None:
        self.state[obj] = pose
        self.polys[obj] = self.case.objects[obj].footprint(pose)

    def free(self, obj: int, poses: np.ndarray, margin: float | None = None) -> np.ndarray:
        """``(k,)`` bool for target poses ``(k, 3)`` of ``obj`` (``margin`` default: the
        scene's; 0 tests true-footprint overlap only)."""
        margin = self.margin if margin is None else margin
        polys = self.case.objects[obj].footprints(poses)
        ok = inside_workspace(polys, self.case.workspace.bounds)
        others = [p for j, p in enumerate(self.polys) if j != obj]
        if others and ok.any():
            tree = shapely.STRtree(others)
            if margin > 0:
                hit, _ = tree.query(polys, predicate="dwithin", distance=margin)
                ok[np.unique(hit)] = False
            else:
                ok &= ~any_collision(polys, others)
        return ok

    def straight_push_ok(self, obj: int, pose: np.ndarray) -> bool:
        spec = self.case.objects[obj]
        poses = interpolate_path(np.stack([self.state[obj], pose]), spec.radius,
                                 ROLLOUT_SWEEP_STEP)
        return bool(self.free(obj, poses).all())


def _first_movable(scene: RolloutScene, checker, obj, poses, order, targeted=False):
    """The first pose (in ``order``) the object can move to under the rollout's rules
    (``targeted``: goal poses need only not overlap, and pushes are decided by the
    checker's C-space grid, :func:`_push_reachable`)."""
    free = scene.free(obj, poses, margin=0.0 if targeted else None)
    if targeted:
        if checker.uses_push(obj) and free.any():
            free &= _push_reachable(checker, scene, obj, poses, free)
        hits = [k for k in order if free[k]]
        return poses[hits[0]] if hits else None
    tried = 0
    for k in order:
        if not free[k]:
            continue
        if not checker.uses_push(obj) or scene.straight_push_ok(obj, poses[k]):
            return poses[k]
        tried += 1
        if tried >= ROLLOUT_SWEEP_TRIES:
            return None
    return None


def _direct_move(case, checker, scene, at, rng, rows=None, order=None):
    """A move of an off-goal object to a free goal pose (objects in ``order``, default
    random; goal poses: ``rows`` of the goal variants, default all)."""
    s = scene.state
    for i in (rng.permutation(np.flatnonzero(~at)) if order is None else order):
        i = int(i)
        poses = goal_variants(case.goal[i], case.tolerance.position, case.objects[i].symmetry,
                              float(s[i, 2]))
        if rows is not None:
            poses = poses[list(rows)]
        pose = _first_movable(scene, checker, i, poses, range(len(poses)), rows is not None)
        if pose is not None:
            return i, pose, float(checker.cost_estimate(s, i, pose[None])[0])
    return None


def _random_move(case, checker, scene, rng):
    s = scene.state
    for j in rng.permutation(case.n):
        j = int(j)
        cand = buffer_candidates(case, s, j, rng, ROLLOUT_COUNTS)
        pose = _first_movable(scene, checker, j, cand, rng.permutation(len(cand)))
        if pose is not None:
            return j, pose, float(checker.cost_estimate(s, j, pose[None])[0])
    return None


def _push_corridors(case: Case, scene: RolloutScene, at: np.ndarray) -> list:
    """Convex hulls of the current and goal footprints of the off-goal push-only objects."""
    return [shapely.convex_hull(shapely.union(scene.polys[i],
                                              case.objects[i].footprint(case.goal[i])))
            for i in np.flatnonzero(~at) if not case.objects[i].can_pick]


def _goal_move_classes(case: Case, scene: RolloutScene, at: np.ndarray,
                       rng: np.random.Generator) -> tuple[list[int], list[int]]:
    """The off-goal objects in the order the targeted policy tries their goal moves:
    push-only objects, then objects whose goal lies in no off-goal push-only object's
    corridor; and, deferred until no object in the way can be moved, the rest (they
    would probably have to leave again). Random within each class."""
    corridors = _push_corridors(case, scene, at)
    classes: list[list[int]] = [[], [], []]
    for i in rng.permutation(np.flatnonzero(~at)):
        i = int(i)
        if not case.objects[i].can_pick:
            classes[0].append(i)
            continue
        goal = case.objects[i].footprint(case.goal[i])
        in_corridor = any(shapely.intersects(goal, c) for c in corridors)
        classes[2 if in_corridor else 1].append(i)
    return classes[0] + classes[1], classes[2]


def _obstruction_counts(case: Case, scene: RolloutScene, at: np.ndarray) -> np.ndarray:
    """``(n,)``: for each object, how many off-goal objects it obstructs (it overlaps their
    goal, or the convex hull of a push-only object's current and goal footprints)."""
    counts = np.zeros(case.n)
    polys = np.asarray(scene.polys, dtype=object)
    for i in np.flatnonzero(~at):
        region = case.objects[i].footprint(case.goal[i])
        if not case.objects[i].can_pick:
            region = shapely.convex_hull(shapely.union(region, polys[i]))
        hit = shapely.intersects(polys, region)
        hit[i] = False
        counts += hit
    return counts


def _buffer_grid(case: Case) -> np.ndarray:
    """``(m, 2)`` grid positions (``TARGETED_BUFFER_STEP`` apart) over the workspace."""
    x0, x1, y0, y1 = case.workspace.bounds
    xs = np.arange(x0 + TARGETED_BUFFER_STEP / 2, x1, TARGETED_BUFFER_STEP)
    ys = np.arange(y0 + TARGETED_BUFFER_STEP / 2, y1, TARGETED_BUFFER_STEP)
    gx, gy = np.meshgrid(xs, ys, indexing="ij")
    return np.column_stack([gx.ravel(), gy.ravel()])


def _unblocking_move(case, checker, scene, at, rng):
    """Move an object that is in the way to a buffer that blocks few goals (docstring)."""
    counts = _obstruction_counts(case, scene, at)
    if not counts.any():
        return None
    s = scene.state
    grid = _buffer_grid(case)
    goal_polys = [case.objects[i].footprint(case.goal[i]) for i in range(case.n)]
    off = np.flatnonzero(~at)
    corridors = _push_corridors(case, scene, at)
    order = rng.choice(case.n, size=int(np.count_nonzero(counts)), replace=False,
                       p=counts / counts.sum())
    for j in order:
        j = int(j)
        pick = rng.choice(len(grid), size=min(TARGETED_BUFFER_SAMPLES, len(grid)), replace=False)
        yaws = rng.choice([s[j, 2], case.goal[j, 2]], size=len(pick))
        poses = np.column_stack([grid[pick], yaws])
        free = scene.free(j, poses)
        poses = poses[free]
        if len(poses) == 0:
            continue
        if checker.uses_push(j):
            poses = poses[_push_reachable(checker, scene, j, poses, np.ones(len(poses), bool))]
            if len(poses) == 0:
                continue
        moved = case.objects[j].footprints(poses)
        blocked = np.zeros(len(poses))
        for i in off:
            if i != j:
                blocked += shapely.intersects(moved, goal_polys[i])
        in_corridor = np.zeros(len(poses))
        for hull in corridors:
            in_corridor += shapely.intersects(moved, hull)
        travel = np.linalg.norm(poses[:, :2] - s[j, :2], axis=1)
        ranked = np.lexsort((travel, in_corridor, blocked))
        k = int(rng.choice(ranked[:TARGETED_BUFFER_CHOICES]))
        return j, poses[k], float(checker.cost_estimate(s, j, poses[k][None])[0])
    return None


def _push_reachable(checker, scene: RolloutScene, obj: int, poses: np.ndarray,
                    mask: np.ndarray) -> np.ndarray:
    """``(k,)`` bool: ``mask`` and reachable by a push on the checker's C-space grid (one
    grid per (state, object), cached by the push motion; the targeted policy's checker
    uses ``ROLLOUT_GRID_RESOLUTION``)."""
    out = np.zeros(len(poses), dtype=bool)
    idx = np.flatnonzero(mask)
    if len(idx):
        out[idx] = checker.push.reachable(scene.state, obj, poses[idx], conservative=False)
    return out


def targeted_rollout_checker(case: Case, margin: float, seed: int) -> MoveChecker:
    """The checker of targeted rollouts: the push C-space grid only, no OMPL."""
    push = PushMotion(case, margin=margin, seed=seed, use_ompl=False,
                      grid_resolution=ROLLOUT_GRID_RESOLUTION, yaw_bins=ROLLOUT_GRID_YAW_BINS)
    return MoveChecker(case, margin=margin, push_motion=push)
