"""The targeted rollout policy (beyond the paper): cheap, goal-directed rearrangement moves.

Used by PMMR's rollouts (``action_set="targeted"``) and by A* for first
incumbents. Pushes are decided on a C-space grid (``ROLLOUT_GRID_RESOLUTION``,
cached per state and object by the checker's push motion), goal poses are those
of the A* move set, and :func:`targeted_move` takes the first of:

1. a goal move of an off-goal object: push-only objects first, then objects whose
   goal lies outside every off-goal push-only object's corridor (the convex hull
   of its current and goal footprints); random within each class. Objects whose
   goal lies in a corridor come last, or, when ``defer`` (a share
   ``TARGETED_DEFER_SHARE`` of PMMR's rollouts), wait until step 2 finds nothing;
2. a move of an object in the way (on the goal of an off-goal object or in a
   corridor; chosen with probability proportional to how many it obstructs) to a
   buffer drawn from a random subset of a grid over the workspace, ranked by the
   goals it would block, then the corridors it would enter, then travel; one of
   the best ``TARGETED_BUFFER_CHOICES`` at random;
3. the deferred goal moves.

Free tests use :class:`~planning.pmmr.rollout_scene.RolloutScene` (goal poses keep the
margin when one of them can, else need only not overlap; buffers keep the margin by
distance). Costs are the
straight-line estimates of :meth:`~planning.moves.MoveChecker.cost_estimate`.
"""
from __future__ import annotations

import numpy as np
import shapely

from planning.case import Case
from planning.motion.push_planner import PushMotion
from planning.moves import MoveChecker
from planning.pmmr.rollout_scene import RolloutScene
from planning.sampling import AXIS_GOAL_VARIANT_ROWS, goal_variants

#: Cell size (m) and yaw slices of the push C-space grid the targeted policy decides
#: pushes with (the planners' fine grid: a coarser one is faster per new state but
#: accepts pushes that have no exact path, so more rollout plans are rejected).
ROLLOUT_GRID_RESOLUTION = 0.005
ROLLOUT_GRID_YAW_BINS = 36
#: Spacing (m) of the targeted policy's buffer grid, and how many of its points a step draws.
TARGETED_BUFFER_STEP = 0.03
TARGETED_BUFFER_SAMPLES = 120
#: The targeted policy picks its buffer at random among this many best-ranked ones.
TARGETED_BUFFER_CHOICES = 3
#: Share of targeted rollouts that defer goal moves into push corridors (the others try
#: them in turn with the rest): each variant finds the shorter plans on some cases.
TARGETED_DEFER_SHARE = 0.5


def targeted_checker(case: Case, margin: float, seed: int) -> MoveChecker:
    """The policy's checker: the push C-space grid only, no OMPL."""
    push = PushMotion(case, margin=margin, seed=seed, use_ompl=False,
                      grid_resolution=ROLLOUT_GRID_RESOLUTION, yaw_bins=ROLLOUT_GRID_YAW_BINS)
    return MoveChecker(case, margin=margin, push_motion=push)


def targeted_move(case: Case, checker: MoveChecker, scene: RolloutScene, at: np.ndarray,
                  rng: np.random.Generator, defer: bool = False):
    """One step of the policy (module docstring) from ``scene``: ``(obj, pose, cost)`` or
    ``None`` when it finds no move; ``at`` are the scene's goal flags."""
    first, deferred = _goal_move_classes(case, scene, at, rng)
    if not defer:
        first, deferred = first + deferred, []
    move = _goal_move(case, checker, scene, first)
    if move is None:
        move = _unblocking_move(case, checker, scene, at, rng)
    if move is None:
        move = _goal_move(case, checker, scene, deferred)
    return move


def targeted_plan(case: Case, checker: MoveChecker, state: np.ndarray, rng: np.random.Generator,
                  max_moves: int, defer: bool = False) -> list | None:
    """Moves ``[(obj, pose), ...]`` of one policy run from ``state`` that reach the goal in at
    most ``max_moves``, or ``None``. Pushes are only grid-checked: validate before use."""
    scene = RolloutScene(case, state, checker.margin)
    at = case.at_goal(scene.state)
    moves = []
    while not at.all():
        if len(moves) >= max_moves:
            return None
        move = targeted_move(case, checker, scene, at, rng, defer)
        if move is None:
            return None
        obj, pose, _ = move
        moves.append((obj, pose.copy()))
        scene.move(obj, pose)
        at = case.at_goal(scene.state)
    return moves


def _goal_move(case, checker, scene, order):
    """A move of the first object of ``order`` that has a free, reachable goal pose: one
    that keeps the margin to its neighbours if there is one (as A*'s goal moves), else
    one that only does not overlap them."""
    s = scene.state
    for i in order:
        poses = goal_variants(case.goal[i], case.tolerance.position, case.objects[i].symmetry,
                              float(s[i, 2]))[list(AXIS_GOAL_VARIANT_ROWS)]
        free = scene.free(i, poses, margin=0.0)
        if checker.uses_push(i) and free.any():
            free &= _push_reachable(checker, scene, i, poses, free)
        hits = np.flatnonzero(free)
        if len(hits):
            roomy = hits[scene.free(i, poses[hits])]
            pose = poses[roomy[0] if len(roomy) else hits[0]]
            return i, pose, float(checker.cost_estimate(s, i, pose[None])[0])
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
