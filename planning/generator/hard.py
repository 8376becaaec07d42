"""The witness schedule of hard cases: planned dependency cycles, each closed by a buffer move.

``GeneratorParams(difficulty="hard")`` builds the goal from the start like the normal
generator, by valid moves recorded as the witness. The random schedule is replaced by
planned rotations. Lengths are in metres, angles in radians.

Cycles (:func:`plan_cycles`)
    About ``cycle_share`` of the objects are split into groups ``c0, c1, ..., c(k-1)`` of
    ``k`` in ``cycle_sizes`` (weights ``cycle_size_weights``). A group grows from a seed
    object, drawn at random with the push-only objects first. Each next member ``j`` after
    ``last`` is drawn with probability proportional to ``exp(-cost / pick_temperature)``,
    where ``cost = |ln(area_j / area_last)| + dist(start_j, start_last) / pair_distance``
    (distance in m). Members are therefore of similar size and close to each other. Only
    objects wide enough for a robust overlap (below) may join: those whose footprint eroded
    by the reach of the goal tolerance is not empty. When ``j`` or ``last`` is
    push-only, ``push_pair_distance`` replaces ``pair_distance``, and the two must lie within
    ``push_reach`` of each other. A group seeded by a push-only object is, with probability
    ``push_swap_share``, a swap with another push-only object. The group is then turned (cyclically, which keeps its
    cycle) so that its head ``c0`` is a liftable object when it has one. The head's buffer
    move is then a jump, and a push-only member makes one push instead of two.

Rotation (:meth:`HardSchedule.rotate`)
    ``c0`` moves to a *buffer* pose. A liftable ``c0`` takes the free pose farthest from
    the group's start poses. A push-only ``c0`` takes a pose within ``push_reach`` of its
    start and of ``c(k-1)``'s start. Among those it prefers poses whose distance to every
    start of the group is at least ``buffer_gap`` times its diameter, and among these the
    one nearest ``c(k-1)``'s start, so that its last push is short. Then each ``c(m)`` moves
    into the hole ``c(m-1)`` left. Its target is drawn around ``c(m-1)``'s start with a
    normal law per axis. The standard deviation is ``hole_spread * diameter(c(m-1))``, or,
    for a share ``wide_share`` of the targets, ``wide_spread`` times the mean diameter of
    the two objects; such a target lies partly beside the hole. The yaw is either that
    start's yaw plus a multiple of 90 degrees (share ``aligned_yaw_share``, noise
    ``aligned_yaw_noise_deg``) or uniform. The new footprint must overlap the hole's
    *robustly*: at every pose the goal test accepts (1.5 cm per axis, 10 degrees, modulo
    symmetry; :class:`planning.robust_dependency.RobustOverlap`). So a plan cannot dodge
    the edge by placing the object within tolerance of its goal.
    Last, ``c0`` moves from its buffer into ``c(k-1)``'s hole. Each goal overlaps the
    previous member's start, so the dependency graph (``i -> j`` when goal_i overlaps
    start_j) gets the cycle ``c0 -> c(k-1) -> ... -> c1 -> c0``, and any plan must move one
    of its objects twice. If ``c(m)`` finds no pose, the rotation closes early with ``c0``
    into ``c(m-1)``'s hole, and the rest of the group move as single objects.

Single objects and leftovers
    These take the normal generator's final-move targets (``planning.generator.random_cases``, anchored
    near the vacated starts), so they add chains of dependencies; push-only ones push along
    the push motion's paths (below). Groups and single objects run in
    random order. An object that found no pose is retried at the end, up to
    ``2 n`` times.

Pushes
    Push-only objects move with the planners' own push motion
    (:class:`planning.motion.push_planner.PushMotion`, margin ``push_margin``, no OMPL). Its
    C-space grid of the current scene tells which candidate targets are connected to the
    object's pose. Then :meth:`~planning.motion.push_planner.PushMotion.plan_path` tries, for
    up to ``push_targets`` of them in order, a straight push, rotate-translate,
    translate-rotate and a grid path through the crowd, so pushes can wind between the other
    objects. The push motion keeps a round margin (no other footprint within
    ``push_margin``). The witness keeps the normal generator's contract on top of that: the
    path must also pass :func:`planning.motion.sweep.path_is_free` with the footprint
    inflated by ``push_margin`` with mitred corners (up to twice the margin at sharp
    corners), on 1 mm steps.

Filter (:func:`judge`)
    After the normal non-triviality filter, the *robust* dependency graph of a hard case
    (:func:`planning.robust_dependency.robust_dependency_graph`: only the edges that no
    placement within the goal tolerance avoids) needs a minimum feedback vertex set of at
    least ``max(1, floor(min_mfvs_share * n))`` (:meth:`HardParams.min_mfvs`), and (with
    ``push_cycle``) a push-only object in one of its cycles.
"""
from __future__ import annotations

import itertools
import math
from dataclasses import dataclass

import numpy as np

from planning.actions import Action
from planning.case import PICK_PLACE, PUSH, Case, ObjectSpec, Workspace
from planning.errors import BadInputError
from planning.generator.scene import far_enough, round_poses
from planning.generator.shapes import area
from planning.geometry import footprints_batch, overlaps_elementwise
from planning.lower_bound import (LowerBound, minimum_feedback_vertex_set_size,
                                  strongly_connected_components)
from planning.motion.push_planner import PushMotion
from planning.motion.sweep import path_is_free
from planning.robust_dependency import RobustOverlap, robust_dependency_graph

#: Values of ``GeneratorParams.difficulty``.
DIFFICULTIES = ("normal", "hard")


@dataclass(frozen=True)
class HardParams:
    """Parameters of hard cases (module docstring; :mod:`planning.generator.density`).

    Attributes:
        fill_range: ``(min, max)`` of the fill (total footprint area / workspace area),
            drawn uniformly per case; the paper's real cases span 0.21-0.35 (one at 0.11).
        max_diameter: largest object diameter after scaling, m (the real cases' largest,
            0.32 m).
        min_width: smallest object width after scaling, m (the short side of the
            minimum-area bounding rectangle; at least ``GeneratorParams.min_side``). An
            object narrower than about 4.7 cm can dodge any overlap within the goal tolerance
            (:mod:`planning.robust_dependency`), so it could not be part of a cycle.
        push_share: share of objects that are push-only: the heaviest ones.
        cycle_share: share of objects put in planned cycles.
        cycle_sizes: group sizes that may be drawn.
        cycle_size_weights: relative weights of ``cycle_sizes``.
        pair_distance: m; a distance between starts that costs as much as a factor e in area.
        push_pair_distance: the same when one of the two objects is push-only.
        push_swap_share: share of the groups seeded by a push-only object that are swaps of
            two push-only objects.
        pick_temperature: softness of the choice of the next member (cost units).
        hole_spread: standard deviation of a target around a hole's pose, per axis, as a
            fraction of the diameter of the object that left the hole.
        wide_share: share of hole targets drawn wider, half in the hole and half beside it:
            standard deviation ``wide_spread`` times the mean diameter of the two objects.
        wide_spread: see ``wide_share``.
        hole_batch: hole targets drawn per sampling round.
        aligned_yaw_share: share of hole targets whose yaw follows the hole's.
        aligned_yaw_noise_deg: standard deviation of those yaws around the hole's, degrees.
        push_targets: connected targets whose path is planned per push move and sampling
            round.
        buffer_gap: a push-only buffer pose counts as clear of the group's holes when its
            distance to each start is at least this fraction of the object's diameter.
        min_mfvs_share: a hard case needs a minimum feedback vertex set of at least
            ``max(1, floor(min_mfvs_share * n))`` in its robust dependency graph.
        push_cycle: whether a hard case needs a push-only object on a robust cycle (when it
            has push-only objects).
    """

    fill_range: tuple[float, float] = (0.21, 0.35)
    max_diameter: float = 0.32
    min_width: float = 0.05
    push_share: float = 0.4
    cycle_share: float = 0.85
    cycle_sizes: tuple[int, ...] = (2, 3, 4)
    cycle_size_weights: tuple[float, ...] = (0.55, 0.30, 0.15)
    pair_distance: float = 0.20
    push_pair_distance: float = 0.10
    push_swap_share: float = 0.5
    pick_temperature: float = 0.5
    hole_spread: float = 0.15
    wide_share: float = 0.5
    wide_spread: float = 0.5
    hole_batch: int = 96
    aligned_yaw_share: float = 0.5
    aligned_yaw_noise_deg: float = 8.0
    push_targets: int = 4
    buffer_gap: float = 0.6
    min_mfvs_share: float = 0.15
    push_cycle: bool = True

    def __post_init__(self):
        lo, hi = self.fill_range
        if not 0.0 < lo <= hi < 1.0:
            raise BadInputError(f"needs 0 < min <= max < 1, got {self.fill_range}",
                                field="hard.fill_range")
        if not 0.0 <= self.push_share <= 1.0:
            raise BadInputError(f"needs a share in 0..1, got {self.push_share}",
                                field="hard.push_share")
        if len(self.cycle_sizes) != len(self.cycle_size_weights) or min(self.cycle_sizes) < 2 \
                or min(self.cycle_size_weights) < 0 or sum(self.cycle_size_weights) <= 0:
            raise BadInputError("needs sizes >= 2 with as many non-negative weights",
                                field="hard.cycle_sizes")

    def min_mfvs(self, n: int) -> int:
        """Smallest minimum feedback vertex set a hard case of ``n`` objects may have."""
        return max(1, int(math.floor(self.min_mfvs_share * n)))


@dataclass(frozen=True)
class HardVerdict:
    """The hard filter's verdict on a candidate case.

    Attributes:
        ok: whether the case passes.
        robust_bound: :func:`planning.robust_dependency.robust_lower_bound` of the start.
        push_on_cycle: push-only objects in a strongly connected component of the robust
            dependency graph that holds a cycle.
    """

    ok: bool
    robust_bound: LowerBound
    push_on_cycle: int


def judge(case: Case, hard: HardParams) -> HardVerdict:
    """The hard filter (module docstring) on ``case``'s start."""
    adj = robust_dependency_graph(case)
    mfvs, exact = minimum_feedback_vertex_set_size(adj)
    off = int(np.count_nonzero(~case.at_goal(case.start)))
    push = sum(case.objects[v].push_only for comp in strongly_connected_components(adj)
               if len(comp) > 1 for v in comp)
    ok = mfvs >= hard.min_mfvs(case.n) and (push >= 1 or not hard.push_cycle
                                            or not any(o.push_only for o in case.objects))
    return HardVerdict(ok, LowerBound(off + mfvs, off, mfvs, exact), int(push))


def plan_cycles(rng: np.random.Generator, start: np.ndarray, areas: np.ndarray,
                push_only: np.ndarray, hard: HardParams, push_reach: float,
                eligible: np.ndarray | None = None) -> list[list[int]]:
    """Groups ``[c0, ..., c(k-1)]`` of object indices to rotate (module docstring).

    Args:
        start: ``(n, 3)`` start poses.
        areas: ``(n,)`` footprint areas, m^2.
        push_only: ``(n,)`` bool.
        push_reach: largest push displacement, m.
        eligible: ``(n,)`` bool, the objects that may join a group (default: all).
    """
    n = len(areas)
    eligible = np.ones(n, dtype=bool) if eligible is None else np.asarray(eligible, dtype=bool)
    free = {i for i in range(n) if eligible[i]}
    sizes = np.asarray(hard.cycle_sizes)
    weights = np.asarray(hard.cycle_size_weights, dtype=float)
    budget = int(round(hard.cycle_share * n))
    groups: list[list[int]] = []
    order = rng.permutation(n)
    for seed in order[np.argsort(~push_only[order], kind="stable")]:   # push-only seeds first
        seed = int(seed)
        if budget < 2 or len(free) < 2:
            break
        if seed not in free:
            continue
        size = int(min(rng.choice(sizes, p=weights / weights.sum()), budget, len(free)))
        members = [seed]
        free.discard(seed)
        push_swap = bool(push_only[seed]) and rng.uniform() < hard.push_swap_share
        if push_swap:
            size = 2     # a swap of two push-only objects
        while len(members) < size:
            last = members[-1]
            cands = np.array(sorted(free))
            dist = np.hypot(*(start[cands, :2] - start[last, :2]).T)
            pushed = push_only[cands] | push_only[last]
            scale = np.where(pushed, hard.push_pair_distance, hard.pair_distance)
            cost = np.abs(np.log(areas[cands] / areas[last])) + dist / scale
            reachable = ~(pushed & (dist > push_reach))
            if push_swap:
                reachable &= push_only[cands]
            if not reachable.any():
                break
            w = np.where(reachable, np.exp(-(cost - cost[reachable].min()) / hard.pick_temperature),
                         0.0)
            j = int(cands[rng.choice(len(cands), p=w / w.sum())])
            members.append(j)
            free.discard(j)
        if len(members) < 2:
            free.add(seed)
            continue
        lifted = [k for k, v in enumerate(members) if not push_only[v]]
        if lifted:   # a liftable head: its buffer move is a jump, and one push fewer
            members = members[lifted[0]:] + members[:lifted[0]]
        groups.append(members)
        budget -= len(members)
    return groups


def _scene_case(witness) -> Case:
    """A stand-in :class:`~planning.case.Case` of the objects being generated (for
    :class:`~planning.motion.push_planner.PushMotion`, which reads the objects' polygons
    and the workspace only)."""
    objs = witness.objs
    specs = tuple(ObjectSpec(f"o{k}", (PUSH,) if objs.push_only[k] else (PICK_PLACE,), poly)
                  for k, poly in enumerate(objs.polygons))
    return Case("generator-scene", Workspace(*witness.scene.bounds), specs, witness.start,
                witness.start)


class HardSchedule:
    """Runs the planned rotations on a ``planning.generator.random_cases`` witness builder.

    ``witness`` provides ``rng``, ``scene`` (:class:`planning.generator.scene.Scene`),
    ``objs``, ``params``, ``start`` ``(n, 3)``, ``start_polys``, ``final`` ``(n,)`` bool,
    ``commit(action, final)`` and ``candidates(i, final)`` (the normal move's targets).
    """

    def __init__(self, witness, hard: HardParams):
        self.w, self.hard = witness, hard
        self.rng = witness.rng
        self.areas = np.array([area(p) for p in witness.objs.polygons])
        self.motion = PushMotion(_scene_case(witness), margin=witness.params.push_margin,
                                 use_ompl=False)
        self.robust = [RobustOverlap(poly, sym) for poly, sym in
                       zip(witness.objs.polygons, witness.objs.symmetries)]

    def run(self) -> bool:
        """Rotate the planned groups and move the rest; False if an object never got its goal."""
        w, p = self.w, self.w.params
        objs = w.objs
        n = len(objs.polygons)
        groups = plan_cycles(self.rng, w.start, self.areas, objs.push_only, self.hard,
                             p.push_reach, [not t.core.is_empty for t in self.robust])
        grouped = {i for g in groups for i in g}
        items = groups + [[i] for i in range(n) if i not in grouped]
        retry: list[int] = []
        for k in self.rng.permutation(len(items)):
            item = items[int(k)]
            if len(item) == 1:
                if not self.settle(item[0]):
                    retry.append(item[0])
            else:
                retry += self.rotate(item)
        budget = 2 * n
        while retry and budget > 0:
            i = retry.pop(0)
            if not self.settle(i):
                retry.append(i)
                budget -= 1
        return bool(w.final.all())

    def settle(self, i: int) -> bool:
        """Final move of ``i`` to one of the normal generator's candidates (anchored near
        the vacated starts); push-only objects push along the push motion's paths."""
        for _ in range(self.w.params.rounds):
            if self._commit_first(i, self.w.candidates(i, True), True):
                return True
        return False

    def rotate(self, group: list[int]) -> list[int]:
        """Rotate ``group`` through a buffer; returns the members still without a goal."""
        head = group[0]
        if not self._buffer(head, group):
            return list(group)
        done = [head]
        for m in range(1, len(group)):
            if not self._into_hole(group[m], group[m - 1]):
                break
            done.append(group[m])
        rest = group[len(done):]
        if len(done) >= 2 and self._into_hole(head, done[-1]):
            return rest
        return ([] if self.settle(head) else [head]) + rest

    def _commit_first(self, i: int, poses: np.ndarray, final: bool, accept=None) -> bool:
        """Move ``i`` to the first of ``poses`` that ``accept(pose)`` (default: any) takes and
        that it can reach (push-only: by a free path)."""
        w = self.w
        if not len(poses):
            return False
        cur = w.scene.poses[i]
        accept = accept or (lambda pose: True)
        if not w.objs.push_only[i]:
            for pose in poses:
                if accept(pose):
                    w.commit(Action.pick_place(i, cur, pose), final)
                    return True
            return False
        state = np.array(w.scene.poses)
        connected = (pose for pose in poses[self.motion.reachable(state, i, poses)]
                     if accept(pose))
        others = w.scene.others(i)
        for target in itertools.islice(connected, self.hard.push_targets):
            path = self.motion.plan_path(state, i, target).path
            if path is not None and path_is_free(w.objs.polygons[i], path, others,
                                                 w.scene.bounds, margin=w.params.push_margin):
                w.commit(Action.push(i, path), final)
                return True
        return False

    def _reachable(self, i: int, poses: np.ndarray) -> np.ndarray:
        """Which poses a push-only ``i`` reaches from its current pose (all for the others)."""
        if not self.w.objs.push_only[i]:
            return np.ones(len(poses), dtype=bool)
        cur = self.w.scene.poses[i]
        return np.hypot(poses[:, 0] - cur[0], poses[:, 1] - cur[1]) <= self.w.params.push_reach

    def _buffer(self, head: int, group: list[int]) -> bool:
        """Move ``head`` to a free pose far from the group's starts (not its final move)."""
        w, p, hard = self.w, self.w.params, self.hard
        rng, scene = self.rng, w.scene
        cur = scene.poses[head]
        then = w.start[group[-1]]
        anchors = w.start[group, :2]
        for _ in range(p.rounds):
            if w.objs.push_only[head]:
                r = p.push_reach * np.sqrt(rng.uniform(0, 1, p.batch))
                t = rng.uniform(0, 2 * np.pi, p.batch)
                poses = np.column_stack([cur[0] + r * np.cos(t), cur[1] + r * np.sin(t),
                                         rng.uniform(-np.pi, np.pi, p.batch)])
            else:
                poses = scene.uniform_poses(rng, p.batch)
            poses = round_poses(poses)
            ok = far_enough(poses, cur, w.objs.symmetries[head], p) & self._reachable(head, poses)
            if w.objs.push_only[head]:
                ok &= np.hypot(poses[:, 0] - then[0], poses[:, 1] - then[1]) <= p.push_reach
            poses = poses[ok]
            if len(poses):
                poses = poses[scene.free_mask(head, poses)]
            if not len(poses):
                continue
            gap = np.min(np.hypot(poses[:, None, 0] - anchors[None, :, 0],
                                  poses[:, None, 1] - anchors[None, :, 1]), axis=1)
            if w.objs.push_only[head]:
                # clear of the holes, and as near as possible to the hole it will fill last
                clear = gap >= hard.buffer_gap * float(w.objs.diameters[head])
                near = np.hypot(poses[:, 0] - then[0], poses[:, 1] - then[1])
                order = np.lexsort((near, ~clear))
            else:
                order = np.argsort(-gap, kind="stable")
            if self._commit_first(head, poses[order], False):
                return True
        return False

    def _into_hole(self, i: int, owner: int) -> bool:
        """Final move of ``i`` to a pose overlapping ``owner``'s start footprint at every pose
        the goal test accepts (:class:`planning.robust_dependency.RobustOverlap`)."""
        w, p, hard = self.w, self.w.params, self.hard
        rng, scene = self.rng, w.scene
        hole = w.start[owner]
        d_hole, d_self = float(w.objs.diameters[owner]), float(w.objs.diameters[i])
        sym = w.objs.symmetries[i]
        k = hard.hole_batch

        def robust(pose: np.ndarray) -> bool:
            return self.robust[i](pose, w.start_polys[owner])

        for _ in range(p.rounds):
            aligned = rng.uniform(size=k) < hard.aligned_yaw_share
            yaw = np.where(aligned, hole[2] + rng.integers(0, 4, k) * (np.pi / 2)
                           + rng.normal(0, math.radians(hard.aligned_yaw_noise_deg), k),
                           rng.uniform(-np.pi, np.pi, k))
            wide = rng.uniform(size=k) < hard.wide_share
            spread = np.where(wide, hard.wide_spread * 0.5 * (d_hole + d_self),
                              hard.hole_spread * d_hole)
            poses = round_poses(np.column_stack([hole[0] + rng.normal(0, 1, k) * spread,
                                                 hole[1] + rng.normal(0, 1, k) * spread, yaw]))
            ok = (far_enough(poses, scene.poses[i], sym, p) & far_enough(poses, w.start[i], sym, p)
                  & self._reachable(i, poses))
            poses = poses[ok]
            if len(poses):
                poses = poses[scene.free_mask(i, poses)]
            if len(poses):
                polys = footprints_batch(w.objs.polygons[i], poses)
                poses = poses[overlaps_elementwise(polys, w.start_polys[owner])]
            if self._commit_first(i, poses, True, accept=robust):
                return True
        return False
