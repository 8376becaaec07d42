"""A stronger sound lower bound: which objects can move only once, and in what order.

The argument (stated in full, with why it holds under the goal tolerance, in
``docs/lower-bound.md``). Take any valid solving plan. Every object off its goal moves at
least once. Call an object a *once-mover* when it moves exactly once; its one action takes
it from its start pose straight to a pose the goal test accepts. Let ``X`` be the objects
that are not once-movers and not left alone: objects off goal that move twice or more, and
objects at their goal that move at all. The plan has at least ``n_off + |X|`` actions.

Order the once-movers by the time of their one action. When once-mover ``i`` moves, every
once-mover after it, and every object at its goal that never moves, still stands at its
start pose. So ``i``'s one action ends at an accepted pose that overlaps none of those
start footprints (pick-and-place), or, for an object that can only be pushed, follows a
path all of whose sampled poses are free of them and inside the workspace, from ``i``'s
start to an accepted pose. Relax everything else away (objects in ``X`` and once-movers
already placed are ignored). If no order of ``O \\ X`` passes that test, ``X`` cannot be the
plan's, so ``actions >= n_off + min |X|`` over the sets ``X`` that pass.

Each test "``i`` has no way past the set ``U``" must be *certified*, never guessed:

* the tolerance-robust edges of :mod:`planning.robust_dependency` (every accepted pose of
  ``i`` overlaps one member of ``U``) certify it directly;
* otherwise :class:`ObjectCSpace` covers ``i``'s configuration space ``(x, y, yaw)`` over
  the workspace with closed cells of ``CELL_SIZE`` x ``CELL_SIZE`` x ``2 pi / n_yaw`` and
  marks a cell only when *every* configuration in it overlaps a member of ``U`` by a disc of
  radius ``DISC_RADIUS`` (area above ``geometry.OVERLAP_AREA_TOL``), or leaves the workspace.
  Pick-and-place: blocked when every cell that meets the accepted set is marked.
  Push only: blocked when no chain of unmarked cells, 26-connected with yaw wrapping,
  joins the cell of the start pose to a cell that meets the accepted set. The validator
  samples a push every ``sweep.SWEEP_STEP`` of travel, so consecutive samples lie in the
  same or neighbouring cells (cells at least that large in x, y and yaw times the radius);
  every sample of a valid path lies in an unmarked cell.

A cell is marked for obstacle footprint ``G`` when the footprint at the cell's centre,
eroded by ``D + rho``, meets ``G`` eroded by ``rho``; ``D = s + 2 (R + s) sin(h / 2)`` bounds
how far any point of the footprint moves between the centre and any configuration of the
cell (``s`` the half diagonal of the cell's square, ``h`` its half yaw width, ``R`` the
object's radius), so the common disc stays inside both. Erosions are shapely negative
buffers (chords at reflex corners), grown by ``EROSION_SLACK``; marked regions are built as
Minkowski sums of convex pieces *inside* the eroded shapes, so they can only be smaller than
the true ones (sound).

The search tries ``|X| = e`` for ``e`` from the robust bound's MFVS upwards (smaller sets
fail already: they leave a robust cycle) and stops at the first ``e`` for which some ``X``
passes, or when its effort runs out (``max_tests``, ``max_queries``, ``time_limit_s``): the
bound is then
``n_off + e`` for the first ``e`` not fully refuted, still sound.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass
from itertools import combinations

import numpy as np
import shapely
import shapely.affinity
from scipy import ndimage
from shapely.geometry import Polygon

from planning.case import Case
from planning.geometry import CONTAINMENT_TOL, OVERLAP_AREA_TOL
from planning.lower_bound import is_acyclic
from planning.motion.sweep import SWEEP_STEP
from planning.robust_dependency import robust_dependency_graph, robust_lower_bound

#: Side (m) of the cells' squares in x and y.
CELL_SIZE = 0.004
#: Radius (m) of the disc both footprints keep covering in a marked cell (area 2e-7 m^2,
#: above ``geometry.OVERLAP_AREA_TOL``).
DISC_RADIUS = 0.00025
#: Factor on every erosion depth: shapely's negative buffers cut reflex-corner arcs by
#: chords (0.5 % of the radius at 8 segments per quarter circle).
EROSION_SLACK = 1.02
#: Yaw cells per turn, at least and at most (chosen per object so that the yaw part of
#: ``D`` is about the translation part).
MIN_YAW_CELLS = 36
MAX_YAW_CELLS = 240
#: Convex pieces kept per eroded shape (the largest; fewer pieces mark less: still sound).
MAX_PIECES = 6
#: Widening (m, rad) of the accepted set when finding the cells that meet it (the goal
#: test's own round-off slack is 1e-9).
GOAL_SLACK = 1e-6
#: The refinement of the accepted set (:func:`accepted_set_blocked`): deepest halving of a
#: cell, and most cells looked at per test (then it claims nothing).
REFINE_DEPTH = 9
REFINE_MAX_CELLS = 6000
#: Default effort: candidate sets ``X`` looked at, over all sizes, and C-space tests made
#: (deterministic caps, whatever the clock).
MAX_TESTS = 20000
MAX_QUERIES = 400


@dataclass(frozen=True)
class OrderingBound:
    """The ordering bound of a case.

    Attributes:
        actions: the bound (actions), at least the robust bound's.
        off_goal: objects off goal.
        extra: ``actions - off_goal``: the fewest objects that move twice (off goal) or at
            all (at goal).
        exact: whether the search settled ``extra`` (False: its effort ran out; the
            value is the first size not refuted, still a bound).
        robust: the robust bound (:func:`planning.robust_dependency.robust_lower_bound`).
        tests: candidate sets tried; ``seconds``: time taken.
    """

    actions: int
    off_goal: int
    extra: int
    exact: bool
    robust: int
    tests: int
    seconds: float


def _convex_pieces(geom, limit: int = MAX_PIECES) -> list[np.ndarray]:
    """Up to ``limit`` convex polygons inside ``geom`` (largest first), as vertex arrays
    ``(k, 2)``: the parts themselves when convex, else a constrained Delaunay triangulation
    merged greedily into convex polygons."""
    pieces = []
    for part in shapely.get_parts(geom):
        if part.is_empty or part.area <= 0:
            continue
        if part.convex_hull.area - part.area <= 1e-12:
            pieces.append(part)
            continue
        tris = [t for t in shapely.get_parts(shapely.constrained_delaunay_triangles(part))
                if t.area > 0]
        merged = True
        while merged and len(tris) > 1:
            merged = False
            for a in range(len(tris)):
                for b in range(a + 1, len(tris)):
                    if tris[a].intersection(tris[b]).length <= 1e-12:
                        continue
                    u = shapely.union(tris[a], tris[b])
                    if u.geom_type == "Polygon" and u.convex_hull.area - u.area <= 1e-12:
                        tris[a] = shapely.convex_hull(u)
                        del tris[b]
                        merged = True
                        break
                if merged:
                    break
        pieces += tris
    pieces.sort(key=lambda p: -p.area)
    return [np.asarray(p.exterior.coords)[:-1] for p in pieces[:limit]]


class ObjectCSpace:
    """Certified cells of one object's configuration space over the workspace.

    Args:
        case: the case.
        i: the object's index.
        cell: side (m) of a cell's square.

    Attributes:
        shape: ``(n_yaw, n_x, n_y)`` cells; cell ``(k, a, b)`` is ``yaw in [-pi + k dyaw,
            -pi + (k + 1) dyaw]``, ``x in [x_min + a cell, ...]``, ``y`` likewise.
        walls: ``shape`` bool: every configuration of the cell leaves the workspace.
    """

    def __init__(self, case: Case, i: int, cell: float = CELL_SIZE):
        obj = case.objects[i]
        self.case, self.i, self.cell = case, i, float(cell)
        poly = np.asarray(obj.polygon, dtype=float)
        radius = float(np.max(np.hypot(poly[:, 0], poly[:, 1])))
        s = self.cell / math.sqrt(2.0)
        n_yaw = int(np.clip(math.ceil(2 * math.pi * (radius + s) / (2 * s)), MIN_YAW_CELLS,
                            MAX_YAW_CELLS))
        # consecutive validator samples differ by at most SWEEP_STEP / radius in yaw and
        # SWEEP_STEP in x and y: a cell must be at least that wide (a small object gets
        # fewer yaw cells, a cell below SWEEP_STEP is refused)
        n_yaw = max(1, min(n_yaw, int(math.floor(2 * math.pi * radius / SWEEP_STEP))))
        if self.cell < SWEEP_STEP:
            raise ValueError(f"cell {self.cell} m is below the validator's step {SWEEP_STEP} m")
        self.dyaw = 2 * math.pi / n_yaw
        half = self.dyaw / 2
        self.reach = s + 2 * (radius + s) * math.sin(half / 2)
        self.core = _convex_pieces(Polygon(poly).buffer(
            -(self.reach + DISC_RADIUS) * EROSION_SLACK))
        x0, x1, y0, y1 = case.workspace.bounds
        nx, ny = math.ceil((x1 - x0) / self.cell), math.ceil((y1 - y0) / self.cell)
        self.origin = (x0, y0)
        self.shape = (n_yaw, nx, ny)
        self.xc = x0 + (np.arange(nx) + 0.5) * self.cell
        self.yc = y0 + (np.arange(ny) + 0.5) * self.cell
        self.yaws = -math.pi + (np.arange(n_yaw) + 0.5) * self.dyaw
        self.walls = self._walls(poly, s, half)
        self._masks: dict[int, list] = {}

    def _walls(self, poly: np.ndarray, s: float, half: float) -> np.ndarray:
        x0, x1, y0, y1 = self.case.workspace.bounds
        move = s + 2 * np.hypot(poly[:, 0], poly[:, 1]) * math.sin(half / 2)
        walls = np.zeros(self.shape, dtype=bool)
        for k, yaw in enumerate(self.yaws):
            c, sn = math.cos(yaw), math.sin(yaw)
            vx = c * poly[:, 0] - sn * poly[:, 1]
            vy = sn * poly[:, 0] + c * poly[:, 1]
            out_x = ((self.xc + np.max(vx - move) > x1 + CONTAINMENT_TOL)
                     | (self.xc + np.min(vx + move) < x0 - CONTAINMENT_TOL))
            out_y = ((self.yc + np.max(vy - move) > y1 + CONTAINMENT_TOL)
                     | (self.yc + np.min(vy + move) < y0 - CONTAINMENT_TOL))
            walls[k] = out_x[:, None] | out_y[None, :]
        return walls

    def mask(self, j, shape=None) -> list:
        """The cells marked for object ``j`` at its start pose (or for the obstacle
        ``shape``, a shapely polygon in the case frame, cached under the key ``j``): a list
        of ``(k, a0, b0, block)`` with ``block`` a bool array of cells ``[k, a0:, b0:]``."""
        hit = self._masks.get(j)
        if hit is not None:
            return hit
        other = self.case.objects[j].footprint(self.case.start[j]) if shape is None else shape
        target = _convex_pieces(other.buffer(-DISC_RADIUS * EROSION_SLACK))
        out = []
        if self.core and target:
            x0, y0 = self.origin
            for k, yaw in enumerate(self.yaws):
                c, sn = math.cos(yaw), math.sin(yaw)
                rot = np.array([[c, -sn], [sn, c]])
                hulls = [shapely.convex_hull(shapely.multipoints(
                    (q[:, None, :] - (p @ rot.T)[None, :, :]).reshape(-1, 2)))
                    for p in self.core for q in target]
                bx0, by0, bx1, by1 = shapely.total_bounds(hulls)
                a0 = max(0, int(math.floor((bx0 - x0) / self.cell)))
                a1 = min(self.shape[1], int(math.ceil((bx1 - x0) / self.cell)) + 1)
                b0 = max(0, int(math.floor((by0 - y0) / self.cell)))
                b1 = min(self.shape[2], int(math.ceil((by1 - y0) / self.cell)) + 1)
                if a1 <= a0 or b1 <= b0:
                    continue
                gx, gy = np.meshgrid(self.xc[a0:a1], self.yc[b0:b1], indexing="ij")
                block = np.zeros(gx.shape, dtype=bool)
                for h in hulls:
                    block |= shapely.contains_xy(h, gx, gy)
                if block.any():
                    out.append((k, a0, b0, block))
        self._masks[j] = out
        return out

    def blocked_cells(self, others) -> np.ndarray:
        """``shape`` bool: walls plus the cells marked for every object of ``others``."""
        grid = self.walls.copy()
        for j in others:
            for k, a0, b0, block in self.mask(j):
                grid[k, a0:a0 + block.shape[0], b0:b0 + block.shape[1]] |= block
        return grid

    def goal_cells(self) -> tuple[np.ndarray, slice, slice]:
        """The yaw indices and the x and y index ranges of the cells that meet the object's
        accepted set (position within the tolerance per axis, yaw within the angle of the
        goal yaw plus a multiple of ``2 pi / symmetry``)."""
        case, i = self.case, self.i
        g, tol = case.goal[i], case.tolerance
        x0, y0 = self.origin
        p = tol.position + GOAL_SLACK

        def index_range(lo, hi, o, n):
            return slice(max(0, int(math.floor((lo - o) / self.cell))),
                         min(n, int(math.floor((hi - o) / self.cell)) + 1))

        xs = index_range(g[0] - p, g[0] + p, x0, self.shape[1])
        ys = index_range(g[1] - p, g[1] + p, y0, self.shape[2])
        sym = max(1, int(case.objects[i].symmetry))
        n_yaw = self.shape[0]
        ks = set()
        for m in range(sym):
            centre = g[2] + 2 * math.pi * m / sym
            lo = centre - tol.angle - GOAL_SLACK
            hi = centre + tol.angle + GOAL_SLACK
            k_lo = int(math.floor((lo + math.pi) / self.dyaw))
            k_hi = int(math.floor((hi + math.pi) / self.dyaw))
            ks.update(k % n_yaw for k in range(k_lo, k_hi + 1))
        return np.array(sorted(ks)), xs, ys

    def start_cell(self) -> tuple[int, int, int]:
        """The cell ``(k, a, b)`` that holds the object's start pose."""
        s = self.case.start[self.i]
        x0, y0 = self.origin
        yaw = (float(s[2]) + math.pi) % (2 * math.pi)
        k = min(self.shape[0] - 1, int(yaw // self.dyaw))
        a = min(self.shape[1] - 1, max(0, int((s[0] - x0) // self.cell)))
        b = min(self.shape[2] - 1, max(0, int((s[1] - y0) // self.cell)))
        return k, a, b

    def can_place(self, others, push: bool) -> bool:
        """False only when it is certain that the object's one action cannot end at an
        accepted pose with ``others`` at their start poses: every cell meeting the accepted
        set is marked (``push`` False), or none of the unmarked ones is joined to the start
        cell by unmarked cells (``push`` True)."""
        blocked = self.blocked_cells(others)
        ks, xs, ys = self.goal_cells()
        goal_free = ~blocked[ks, xs, ys]
        if not goal_free.any():
            return False
        if not push:
            return True
        free = ~blocked
        labels, _ = ndimage.label(free, structure=np.ones((3, 3, 3), dtype=bool))
        parent: dict[int, int] = {}

        def find(u: int) -> int:
            while parent.get(u, u) != u:
                u = parent[u]
            return u

        first, last = labels[0], labels[-1]  # the yaw seam: -pi and pi are one angle
        for da in (-1, 0, 1):
            for db in (-1, 0, 1):
                a = np.roll(np.roll(first, da, axis=0), db, axis=1)
                sl_a = slice(max(0, da), first.shape[0] + min(0, da))
                sl_b = slice(max(0, db), first.shape[1] + min(0, db))
                u, v = a[sl_a, sl_b], last[sl_a, sl_b]
                both = (u > 0) & (v > 0)
                for p, q in set(zip(u[both].tolist(), v[both].tolist())):
                    rp, rq = find(p), find(q)
                    if rp != rq:
                        parent[max(rp, rq)] = min(rp, rq)
        start = labels[self.start_cell()]
        if start == 0:
            return True  # cannot happen for a valid start; claim nothing
        root = find(int(start))
        goal_labels = np.unique(labels[ks, xs, ys][goal_free])
        return any(find(int(g)) == root for g in goal_labels if g > 0)


def accepted_set_blocked(case: Case, i: int, obstacles: list,
                         max_depth: int = REFINE_DEPTH, max_cells: int = REFINE_MAX_CELLS) -> bool:
    """Whether *every* pose the goal test accepts for object ``i`` overlaps one of
    ``obstacles`` (shapely polygons, case frame) by more than ``OVERLAP_AREA_TOL``, by
    adaptive refinement: the accepted set (per symmetry turn, ``[x +- p] x [y +- p] x
    [yaw +- angle]``) is a cell; a cell is certified when the footprint at its centre,
    eroded by ``D + rho`` (``D`` for the cell's half sizes, as in :class:`ObjectCSpace`),
    meets an obstacle eroded by ``rho``; a cell whose centre pose is free ends the test
    (False: a free accepted pose exists); other cells are halved in x, y and yaw down to
    ``max_depth`` halvings. False also when a cell at the deepest level is neither, or
    after ``max_cells`` cells: it claims a block only when it is certain."""
    obstacles = [o for o in obstacles if o is not None]
    if not obstacles:
        return False
    obj = case.objects[i]
    poly = np.asarray(obj.polygon, dtype=float)
    local = Polygon(poly)
    radius = float(np.max(np.hypot(poly[:, 0], poly[:, 1])))
    eroded_obstacles = shapely.union_all([o.buffer(-DISC_RADIUS * EROSION_SLACK)
                                          for o in obstacles])
    shapely.prepare(eroded_obstacles)
    union = shapely.union_all(obstacles)
    shapely.prepare(union)
    tol = case.tolerance
    g = case.goal[i]
    sym = max(1, int(obj.symmetry))
    cores: dict[int, Polygon] = {}
    stack = [(float(g[0]), float(g[1]), float(g[2]) + 2 * math.pi * m / sym, 0)
             for m in range(sym)]
    p0, a0 = tol.position + GOAL_SLACK, tol.angle + GOAL_SLACK
    cells = 0
    while stack:
        x, y, yaw, depth = stack.pop()
        cells += 1
        if cells > max_cells:
            return False
        hp, ha = p0 / 2 ** depth, a0 / 2 ** depth
        centre = obj.footprint(np.array([x, y, yaw]))
        if shapely.intersection(centre, union).area <= OVERLAP_AREA_TOL:
            return False  # a free accepted pose
        core = cores.get(depth)
        if core is None:
            s = math.sqrt(2.0) * hp
            reach = s + 2 * (radius + s) * math.sin(ha / 2)
            core = cores[depth] = local.buffer(-(reach + DISC_RADIUS) * EROSION_SLACK)
        if not core.is_empty:
            c, sn = math.cos(yaw), math.sin(yaw)
            placed = shapely.affinity.affine_transform(core, [c, -sn, sn, c, x, y])
            if shapely.intersects(placed, eroded_obstacles):
                continue  # every pose of the cell overlaps
        if depth >= max_depth:
            return False
        for dx in (-hp / 2, hp / 2):
            for dy in (-hp / 2, hp / 2):
                for da in (-ha / 2, ha / 2):
                    stack.append((x + dx, y + dy, yaw + da, depth + 1))
    return True


class _OutOfTime(Exception):
    """The ordering bound's time or effort limit passed in the middle of a test."""


class OrderingTest:
    """The certified test "object ``i`` can make its one action with ``U`` at their starts"
    of one case, with the robust edges, the C-spaces and the answers cached (a set that
    passes makes every subset pass; one that fails makes every superset fail). Past
    ``deadline`` (``time.monotonic()`` s; ``None``: none), or beyond ``max_queries``
    C-space tests, a test raises ``_OutOfTime``."""

    def __init__(self, case: Case, deadline: float | None = None,
                 max_queries: int = MAX_QUERIES):
        self.case = case
        self.deadline = deadline
        self.max_queries = max_queries
        self.robust = robust_dependency_graph(case)
        self._near: dict[int, frozenset] = {}
        self._spaces: dict[int, ObjectCSpace] = {}
        self._passed: dict[int, list[frozenset]] = {}
        self._failed: dict[int, list[frozenset]] = {}
        self.queries = 0

    def space(self, i: int) -> ObjectCSpace:
        if i not in self._spaces:
            self._spaces[i] = ObjectCSpace(self.case, i)
        return self._spaces[i]

    def near(self, i: int) -> frozenset:
        """The objects that can hinder ``i`` at all, cheaply: every other object when ``i``
        can only be pushed (a path may pass anywhere), else those with a robust edge from
        ``i`` or within reach of its accepted poses (its goal footprints, every symmetry
        turn, grown by how far a point moves inside the tolerance)."""
        hit = self._near.get(i)
        if hit is not None:
            return hit
        case, obj = self.case, self.case.objects[i]
        others = [j for j in range(case.n) if j != i]
        if not obj.can_pick:
            hit = frozenset(others)
        else:
            tol, g = case.tolerance, case.goal[i]
            s = math.sqrt(2.0) * tol.position
            grow = s + 2 * (obj.radius + s) * math.sin(tol.angle / 2) + 1e-6
            sym = max(1, int(obj.symmetry))
            turns = shapely.union_all([obj.footprint(np.array(
                [g[0], g[1], g[2] + 2 * math.pi * m / sym])) for m in range(sym)])
            hit = frozenset(j for j in others if self.robust[i, j] or shapely.distance(
                turns, case.objects[j].footprint(case.start[j])) <= grow)
        self._near[i] = hit
        return hit

    def relevant(self, i: int) -> frozenset:
        """The objects whose start poses can hinder ``i``: :meth:`near` ones with a robust
        edge from ``i`` or a marked cell in its C-space."""
        sp = self.space(i)
        return frozenset(j for j in self.near(i) if self.robust[i, j] or sp.mask(j))

    def can_place(self, i: int, others) -> bool:
        if self.deadline is not None and time.monotonic() > self.deadline:
            raise _OutOfTime
        others = frozenset(others) & self.relevant(i)
        if any(self.robust[i, j] for j in others):
            return False
        if any(others <= p for p in self._passed.get(i, [])):
            return True
        if any(f <= others for f in self._failed.get(i, [])):
            return False
        self.queries += 1
        if self.queries > self.max_queries:
            raise _OutOfTime
        obj = self.case.objects[i]
        starts = [self.case.objects[j].footprint(self.case.start[j]) for j in sorted(others)]
        ok = (not accepted_set_blocked(self.case, i, starts)
              and self.space(i).can_place(others, push=not obj.can_pick))
        (self._passed if ok else self._failed).setdefault(i, []).append(others)
        return ok


def _feasible(test: OrderingTest, once: list[int], fixed: list[int]) -> bool:
    """Whether the once-movers ``once`` can be ordered with ``fixed`` never moving (module
    docstring); greedy removal is complete because the test is monotone in the set."""
    waiting = list(once)
    while waiting:
        for i in waiting:
            if test.can_place(i, [j for j in waiting if j != i] + fixed):
                waiting.remove(i)
                break
        else:
            return False
    return True


def ordering_lower_bound(case: Case, time_limit_s: float | None = None,
                         max_tests: int = MAX_TESTS, stop_at: int | None = None,
                         max_queries: int = MAX_QUERIES) -> OrderingBound:
    """The ordering bound of ``case`` from its start (module docstring): objects off goal
    plus the fewest objects that must move twice (off goal) or at all (at goal). Never
    below :func:`~planning.robust_dependency.robust_lower_bound`, and never above the
    length of a valid solving plan.

    Args:
        case: the case.
        time_limit_s: stop after this many seconds (``None``: no clock; only
            ``max_tests`` limits it, so the answer is the same on any machine).
        max_tests: stop after this many candidate sets.
        max_queries: stop after this many C-space tests (``OrderingTest``).
        stop_at: stop once the bound reaches this many actions (a known plan's length:
            no search can go past it).
    """
    t0 = time.monotonic()
    robust = robust_lower_bound(case)
    at = case.at_goal(case.start)
    off = [int(i) for i in np.flatnonzero(~at)]
    test = OrderingTest(case, None if time_limit_s is None else t0 + time_limit_s,
                        max_queries)
    adj = test.robust
    # at-goal objects matter only when they can hinder someone
    at_goal = [int(j) for j in np.flatnonzero(at) if any(j in test.near(i) for i in off)]
    candidates = off + at_goal
    e = robust.mfvs
    tests = 0
    exact = True
    cap = len(candidates) if stop_at is None else max(0, stop_at - len(off))
    while e < cap:
        found = False
        for chosen in combinations(candidates, e):
            tests += 1
            if tests > max_tests or (time_limit_s is not None
                                      and time.monotonic() - t0 > time_limit_s):
                exact = False
                break
            chosen_set = set(chosen)
            once = [i for i in off if i not in chosen_set]
            fixed = [j for j in at_goal if j not in chosen_set]
            # a robust cycle among the once-movers, or a robust edge into a fixed
            # object, refutes the set without a C-space test
            if not is_acyclic(adj, once) or any(adj[i, j] for i in once for j in fixed):
                continue
            try:
                feasible = _feasible(test, once, fixed)
            except _OutOfTime:
                exact = False
                break
            if feasible:
                found = True
                break
        if found or not exact:
            break
        e += 1
    actions = max(robust.actions, len(off) + e)
    return OrderingBound(actions=actions, off_goal=len(off), extra=actions - len(off),
                         exact=exact, robust=robust.actions, tests=tests,
                         seconds=time.monotonic() - t0)
