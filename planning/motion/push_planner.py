"""Push feasibility and push paths for one case (SE(2), one moved object).

A push moves one object along a piecewise-linear path of poses ``[x, y, yaw]``
(metres, radians, case frame; position and yaw interpolated linearly, yaw along
the shorter arc) while the other objects stay at ``state``.

Margin policy (what the planner accepts; the validator only needs true footprints):

- Everywhere: the moved object's *true* footprint stays inside the workspace and
  does not overlap any other object's true footprint (overlap = intersection area
  above ``geometry.OVERLAP_AREA_TOL``). This is the validator's check.
- Safety margin: the moved footprint grown by ``margin`` (round buffer, i.e. no
  obstacle within distance ``margin``; evaluated with GEOS ``dwithin``, no
  buffering) must not touch another object's true footprint ...
- ... except near an end that already violates it. An obstacle within ``margin``
  of the footprint at the start pose (resp. the target pose) is "end-near". Against
  an end-near obstacle the margin is waived (true footprint only) at poses within
  ``END_ZONE`` metres of that end, distance measured as vertex travel
  ``|dxy| + radius * |dyaw|``. So an
  object may leave a tight start, or enter a tight target (a goal closer than the
  margin to a neighbour), but it may not graze anything on the way.

A target is acceptable when its true footprint is free and inside the workspace
(targets within ``margin`` of a neighbour are allowed: the paper's goal
arrangements need them); a start that fails that test is ``start_invalid``.

Feasibility (:meth:`PushMotion.reachable`) comes from the C-space grid of
``(state, obj)`` (:mod:`planning.motion.cspace_grid`), built with obstacles grown by
``margin``, cached by the obstacle poses; a grid is composed from per-obstacle
C-obstacle layers (:func:`~planning.motion.cspace_grid.obstacle_layer`), cached by
(moved object, obstacle, obstacle pose), so a state that moves one object costs one
new layer per grid and a labelling. The start and the targets attach to grid
components: the pose's own cell when it is free, otherwise (tight ends, or cells
blocked by discretisation) the nearest free cells within ``END_ZONE`` whose
straight connection to the pose passes the exact swept check under the policy
above. Grid answers for free target cells are not verified (centre sampling is
slightly optimistic); :meth:`PushMotion.plan_path` verifies everything.

Paths (:meth:`PushMotion.plan_path`), in order: straight sweep; rotate then
translate; translate then rotate; grid path (BFS in the shared component,
shortcut on the grid, refined where the exact check fails, then exact shortcuts);
OMPL RRT-Connect + ``simplifyMax`` with the policy as its validity checker. Every
candidate is checked with the swept check (1 mm vertex steps) under the policy,
and the answer again with ``sweep.first_collision(..., margin=0.0)`` on true
footprints. Nothing unvalidated is returned. Before the checks, a segment that turns by
``sweep.SPLIT_SEGMENT_TURN`` (178 degrees) or more is cut in two
(:func:`~planning.motion.sweep.split_large_turns`), so no returned path has a segment
whose shorter arc is ambiguous (``outputs.md``: never 179 degrees or more).
"""
from __future__ import annotations

import math
from collections import OrderedDict
from dataclasses import dataclass
from typing import Sequence

import numpy as np
import shapely

from planning.actions import translation_length
from planning.geometry import (OVERLAP_AREA_TOL, any_collision, footprints_batch, inside_workspace,
                               within_reach, wrap_angle)
from planning.motion.cspace_grid import (CSpaceGrid, FootprintKernels, GridSpec, ObstacleLayer,
                                         bfs_cells, border_occupancy, compose_cspace, erode_wrapped,
                                         obstacle_layer, segment_in_mask)
from planning.motion.ompl_path import plan_rrt_connect
from planning.motion.sweep import SWEEP_STEP, first_collision, interpolate_path, split_large_turns

#: Vertex travel (m) from an end pose within which the margin to end-near obstacles
#: is waived, and within which tight ends look for a free grid cell.
END_ZONE = 0.03

#: Per end, at most this many grid components are tried, and this many cells per
#: component, when attaching a pose to the grid by exact local connections.
ATTACH_MAX_COMPONENTS = 4
ATTACH_CELLS_PER_COMPONENT = 3

#: Rounding (m, rad) of obstacle poses in the grid cache key.
GRID_KEY_DECIMALS = 6

#: Bytes of per-obstacle C-obstacle layers (:func:`~planning.motion.cspace_grid.obstacle_layer`)
#: kept per instance, least recently used first out. A search revisits few poses per
#: object, so most grids are composed from cached layers.
LAYER_CACHE_BYTES = 192 * 2 ** 20

#: Extra obstacle growth (cells) of the conservative path grid.
PATH_GRID_EXTRA = 0.5

#: Clearance (cells) that grid paths keep from the C-obstacle where the space allows.
PATH_CLEARANCE_CELLS = 1

#: Waypoints closer than this (m of vertex travel) are merged.
DUPLICATE_TOL = 1e-9

REASONS = ("ok", "start_invalid", "goal_invalid", "disconnected", "timeout")
METHODS = ("straight", "rotate_translate", "grid", "ompl", "")


@dataclass(frozen=True)
class PushResult:
    """Outcome of :meth:`PushMotion.plan_path`.

    Attributes:
        path: ``(k, 3)`` waypoints; ``path[0]`` is the start pose and ``path[-1]`` the
            target exactly as given; ``None`` when no path was found.
        reason: one of :data:`REASONS`.
        method: one of :data:`METHODS` (``""`` when ``path`` is None).
        length: translation length (m) of ``path``, 0 if None.
    """

    path: np.ndarray | None
    reason: str
    method: str
    length: float


def vertex_travel(a: np.ndarray, b: np.ndarray, radius: float) -> np.ndarray:
    """Vertex-travel distance (m) ``|dxy| + radius |dyaw|`` between poses ``(..., 3)``."""
    a = np.asarray(a, dtype=float)
    b = np.asarray(b, dtype=float)
    dyaw = np.abs(wrap_angle(b[..., 2] - a[..., 2]))
    return np.hypot(b[..., 0] - a[..., 0], b[..., 1] - a[..., 1]) + radius * dyaw


class MarginPolicy:
    """Pose validity of one moved object under the margin policy of this module.

    Args:
        vertices: ``(m, 2)`` moved polygon, object frame.
        obstacles: true footprints (shapely, case frame) of the fixed objects.
        bounds: workspace ``(x_min, x_max, y_min, y_max)``.
        margin: safety margin (m).
        start, target: end poses ``[x, y, yaw]`` whose end-near obstacles get the
            margin waived within ``zone``; ``None`` for no waiver at that end.
        zone: vertex travel (m) of the waiver.
        reach: ``(r_min, r_max)`` (m) the pose's position must keep from the base axis
            (the arm's reach annulus, ``Workspace.reach``), or ``None``.
    """

    def __init__(self, vertices: np.ndarray, obstacles: Sequence, bounds: Sequence[float],
                 margin: float, start=None, target=None, zone: float = END_ZONE,
                 reach: tuple[float, float] | None = None):
        self.vertices = np.asarray(vertices, dtype=float)
        self.radius = float(np.max(np.linalg.norm(self.vertices, axis=1)))
        self.obstacles = np.asarray(list(obstacles), dtype=object)
        self.bounds = tuple(float(b) for b in bounds)
        self.margin = float(margin)
        self.zone = float(zone)
        self.reach = reach
        self.tree = shapely.STRtree(self.obstacles) if len(self.obstacles) else None
        self.ends = []  # (pose, end-near obstacle mask)
        for end in (start, target):
            if end is None or len(self.obstacles) == 0 or self.margin <= 0:
                continue
            pose = np.asarray(end, dtype=float)
            fp = footprints_batch(self.vertices, pose[None])[0]
            near = shapely.dwithin(fp, self.obstacles, self.margin)
            if near.any():
                self.ends.append((pose, near))

    def valid(self, poses: np.ndarray) -> np.ndarray:
        """``(k,)`` bool: whether each pose ``(k, 3)`` is acceptable.

        One STRtree ``dwithin`` query (obstacles within ``margin`` of the footprint): a
        hit on an obstacle whose margin is not waived at that pose fails; waived hits
        fail only if the true footprints overlap by more than ``OVERLAP_AREA_TOL``.
        """
        poses = np.asarray(poses, dtype=float).reshape(-1, 3)
        polys = footprints_batch(self.vertices, poses)
        ok = inside_workspace(polys, self.bounds) & within_reach(poses, self.reach)
        if self.tree is None:
            return ok
        if self.margin > 0:
            ci, oi = self.tree.query(polys, predicate="dwithin", distance=self.margin)
        else:
            ci, oi = self.tree.query(polys, predicate="intersects")
        if len(ci) == 0:
            return ok
        waived = np.zeros(len(ci), dtype=bool) if self.margin > 0 else np.ones(len(ci), bool)
        for pose, near in self.ends:
            close = vertex_travel(poses[ci], pose, self.radius) <= self.zone
            waived |= close & near[oi]
        ok[ci[~waived]] = False
        if waived.any():
            cw, ow = ci[waived], oi[waived]
            area = shapely.area(shapely.intersection(polys[cw], self.obstacles[ow]))
            ok[cw[area > OVERLAP_AREA_TOL]] = False
        return ok

    def valid_pose(self, x: float, y: float, yaw: float) -> bool:
        """Scalar :meth:`valid` (for OMPL's validity callback)."""
        return bool(self.valid(np.array([[x, y, yaw]]))[0])

    def first_bad(self, path: np.ndarray, max_step: float = SWEEP_STEP) -> int | None:
        """Index of the first unacceptable sample of the swept ``path`` ``(k, 3)``, or None."""
        poses = interpolate_path(path, self.radius, max_step)
        bad = np.flatnonzero(~self.valid(poses))
        return int(bad[0]) if len(bad) else None

    def path_ok(self, path: np.ndarray) -> bool:
        """Whether the swept ``path`` is acceptable under the policy."""
        return self.first_bad(path) is None


@dataclass(frozen=True, eq=False)
class _ObjectStatic:
    """Static per-object data: polygon, radius and (lazily) grid kernels."""

    vertices: np.ndarray
    radius: float
    spec: GridSpec


class PushMotion:
    """Push feasibility and paths for one case. Holds the case's static geometry; no global state.

    Args:
        case: the :class:`~planning.case.Case` (objects, workspace).
        margin: planning safety margin (m); see the module docstring.
        grid_resolution: C-space cell size (m).
        yaw_bins: C-space yaw slices over a full turn.
        seed: OMPL seed (each OMPL call is seeded with it).
        ompl_timeout_s: RRT-Connect time limit per :meth:`plan_path` call (s); with
            ``ompl_max_checks`` only a safety cap.
        ompl_max_checks: end RRT-Connect after this many validity checks instead of on
            the clock (load-independent, deterministic for a seed); ``None``: the clock.
        use_ompl: whether OMPL is the last resort of :meth:`plan_path`.
        cache_size: entries of the path-result LRU cache; the grid LRU holds
            ``max(8, cache_size // 8)`` C-spaces (about 1.2 MB each).
        use_grid: whether :meth:`plan_path` uses the grid (off: straight,
            rotate-translate, then OMPL; for tests and comparisons).
        ompl_when_disconnected: whether OMPL still runs when the grid says the
            target is in another component (off by default: the grid is trusted).
    """

    def __init__(self, case, margin=0.004, grid_resolution=0.005, yaw_bins=36, seed=0,
                 ompl_timeout_s=0.5, use_ompl=True, cache_size=256, use_grid=True,
                 ompl_when_disconnected=False, ompl_max_checks=None):
        self.case = case
        self.margin = float(margin)
        self.grid_resolution = float(grid_resolution)
        self.yaw_bins = int(yaw_bins)
        self.seed = int(seed)
        self.ompl_timeout_s = float(ompl_timeout_s)
        self.ompl_max_checks = None if ompl_max_checks is None else int(ompl_max_checks)
        self.use_ompl = bool(use_ompl)
        self.use_grid = bool(use_grid)
        self.ompl_when_disconnected = bool(ompl_when_disconnected)
        self.cache_size = int(cache_size)
        self.grid_cache_size = max(8, self.cache_size // 8)
        self.bounds = tuple(float(b) for b in case.workspace.bounds)
        self._static = []
        for o in case.objects:
            v = np.asarray(o.polygon, dtype=float)
            r = float(np.max(np.linalg.norm(v, axis=1)))
            spec = GridSpec.for_workspace(self.bounds, self.grid_resolution, self.yaw_bins, r)
            self._static.append(_ObjectStatic(v, r, spec))
        self._kernels: dict[tuple[int, bool], FootprintKernels] = {}
        self._grids: OrderedDict = OrderedDict()
        self._path_grids: OrderedDict = OrderedDict()
        self._attach_cache: OrderedDict = OrderedDict()
        self._results: OrderedDict = OrderedDict()
        self._layers: OrderedDict = OrderedDict()
        self._layer_bytes = 0
        self._borders: dict[tuple[int, bool], np.ndarray] = {}
        self.stats = {"grid_builds": 0, "grid_hits": 0, "path_hits": 0, "layer_builds": 0,
                      "layer_hits": 0}

    # ----------------------------------------------------------------- helpers
    def _obstacles(self, state: np.ndarray, obj: int) -> list:
        return [self.case.objects[j].footprint(state[j]) for j in range(len(state)) if j != obj]

    def _grid_key(self, state: np.ndarray, obj: int) -> tuple:
        others = np.delete(state, obj, axis=0).copy()
        others[:, 2] = wrap_angle(others[:, 2])
        return (obj, tuple(np.round(others, GRID_KEY_DECIMALS).ravel().tolist()))

    @property
    def reach(self) -> tuple[float, float] | None:
        """The case's reach annulus ``(r_min, r_max)`` (m, ``Workspace.reach``) or None."""
        return self.case.workspace.reach

    def _beyond_reach(self, spec) -> np.ndarray:
        """``(1, ny, nx)`` bool: grid cells whose reference point lies outside the reach
        annulus (a C-obstacle for every yaw); all False without one."""
        ny, nx = spec.shape[1:]
        if self.reach is None:
            return np.zeros((1, ny, nx), dtype=bool)
        xs = spec.bounds[0] + (np.arange(nx) + 0.5) * spec.resolution
        ys = spec.bounds[2] + (np.arange(ny) + 0.5) * spec.resolution
        r = np.hypot(xs[None, :], ys[:, None])
        return ((r < self.reach[0]) | (r > self.reach[1]))[None]

    def grid(self, state: np.ndarray, obj: int) -> CSpaceGrid:
        """The (cached) C-space grid of object ``obj`` among the others at ``state``
        (centre sampling, obstacles grown by ``margin``): the feasibility oracle."""
        return self._cached_grid(state, obj, conservative=False)

    def path_grid(self, state: np.ndarray, obj: int) -> CSpaceGrid:
        """The (cached) conservative C-space grid used to extract paths: yaw-swept
        kernels, obstacles grown by ``margin + PATH_GRID_EXTRA * grid_resolution`` and
        the workspace shrunk by ``PATH_GRID_EXTRA * grid_resolution``."""
        return self._cached_grid(state, obj, conservative=True)

    def _cached_grid(self, state: np.ndarray, obj: int, conservative: bool) -> CSpaceGrid:
        state = np.asarray(state, dtype=float).reshape(-1, 3)
        key = self._grid_key(state, obj)
        cache = self._path_grids if conservative else self._grids
        g = cache.get(key)
        if g is not None:
            cache.move_to_end(key)
            self.stats["grid_hits"] += 1
            return g
        kernels = self._kernels.get((obj, conservative))
        if kernels is None:
            kernels = FootprintKernels(self._static[obj].vertices, self._static[obj].spec,
                                       yaw_sweep=conservative)
            self._kernels[(obj, conservative)] = kernels
        extra = PATH_GRID_EXTRA * self.grid_resolution if conservative else 0.0
        border = self._borders.get((obj, conservative))
        if border is None:
            border = (border_occupancy(kernels, wall_inset=extra)
                      | self._beyond_reach(kernels.spec))
            self._borders[(obj, conservative)] = border
        layers = [self._layer(state, obj, j, kernels, conservative, self.margin + extra)
                  for j in range(len(state)) if j != obj]
        g = compose_cspace(kernels.spec, border, layers)
        self.stats["grid_builds"] += 1
        cache[key] = g
        limit = self.grid_cache_size if not conservative else max(4, self.grid_cache_size // 4)
        if len(cache) > limit:
            cache.popitem(last=False)
        return g

    def _layer(self, state: np.ndarray, obj: int, j: int, kernels: FootprintKernels,
               conservative: bool, growth: float) -> ObstacleLayer | None:
        """The (cached) C-obstacle that object ``j`` at ``state[j]``, grown by ``growth``
        (m), makes for object ``obj`` (``kernels``: the feasibility or the path grid's)."""
        pose = state[j].copy()
        pose[2] = wrap_angle(pose[2])
        key = (obj, j, conservative, tuple(np.round(pose, GRID_KEY_DECIMALS).tolist()))
        if key in self._layers:
            self._layers.move_to_end(key)
            self.stats["layer_hits"] += 1
            return self._layers[key]
        layer = obstacle_layer(kernels, self.case.objects[j].footprint(state[j]), growth)
        self.stats["layer_builds"] += 1
        self._layers[key] = layer
        self._layer_bytes += 0 if layer is None else layer.nbytes
        while self._layer_bytes > LAYER_CACHE_BYTES and len(self._layers) > 1:
            _, old = self._layers.popitem(last=False)
            self._layer_bytes -= 0 if old is None else old.nbytes
        return layer

    def _policy(self, state, obj, start=None, target=None) -> MarginPolicy:
        return MarginPolicy(self._static[obj].vertices, self._obstacles(state, obj), self.bounds,
                            self.margin, start=start, target=target, reach=self.reach)

    def _end_valid(self, obj: int, poses: np.ndarray, obstacles: Sequence) -> np.ndarray:
        """``(k,)`` bool: true footprint inside the workspace and overlapping nothing."""
        polys = footprints_batch(self._static[obj].vertices, poses)
        ok = inside_workspace(polys, self.bounds)
        if len(obstacles):
            ok &= ~any_collision(polys, obstacles, area_tol=OVERLAP_AREA_TOL)
        return ok

    def _attach(self, grid: CSpaceGrid, policy: MarginPolicy, pose: np.ndarray,
                radius: float) -> dict:
        """Grid components reachable from ``pose`` by a verified straight local move.

        Returns ``{component id: (cell (3,), vertex travel (m))}``. The pose's own cell
        counts without an exact check when free (grid optimism, like any free cell);
        otherwise free cells within ``END_ZONE`` (same yaw slice and its two
        neighbours) are tried nearest first, up to ``ATTACH_CELLS_PER_COMPONENT`` per
        component and ``ATTACH_MAX_COMPONENTS`` components, each accepted only if the
        straight move from ``pose`` to the cell's pose passes ``policy``'s swept check.
        """
        spec = grid.spec
        own = spec.pose_cells(pose[None])[0]
        lab = int(grid.labels[tuple(own)])
        if lab > 0:
            d = float(vertex_travel(pose, spec.cell_poses(own[None])[0], radius))
            return {lab: (own, d)}
        r = int(math.ceil(END_ZONE / spec.resolution))
        ks = np.mod(own[0] + np.arange(-1, 2), spec.yaw_bins)
        iys = np.arange(max(own[1] - r, 0), min(own[1] + r + 1, spec.ny))
        ixs = np.arange(max(own[2] - r, 0), min(own[2] + r + 1, spec.nx))
        kk, yy, xx = np.meshgrid(ks, iys, ixs, indexing="ij")
        cells = np.stack([kk.ravel(), yy.ravel(), xx.ravel()], axis=1)
        labs = grid.labels[cells[:, 0], cells[:, 1], cells[:, 2]].astype(np.int64)
        cells, labs = cells[labs > 0], labs[labs > 0]
        if len(cells) == 0:
            return {}
        poses = spec.cell_poses(cells)
        dist = vertex_travel(pose[None], poses, radius)
        keep = dist <= END_ZONE
        cells, labs, poses, dist = cells[keep], labs[keep], poses[keep], dist[keep]
        order = np.argsort(dist, kind="stable")
        found: dict = {}
        tried: dict = {}
        for i in order:
            lab = int(labs[i])
            if lab in found or tried.get(lab, 0) >= ATTACH_CELLS_PER_COMPONENT:
                continue
            if lab not in tried and len(tried) >= ATTACH_MAX_COMPONENTS:
                continue
            tried[lab] = tried.get(lab, 0) + 1
            if policy.path_ok(np.stack([pose, poses[i]])):
                found[lab] = (cells[i], float(dist[i]))
        return found

    def _start_attachments(self, state: np.ndarray, obj: int, grid: CSpaceGrid,
                           conservative: bool = False) -> dict:
        key = (self._grid_key(state, obj), state[obj].tobytes(), conservative)
        att = self._attach_cache.get(key)
        if att is None:
            start = state[obj]
            att = self._attach(grid, self._policy(state, obj, start=start), start,
                               self._static[obj].radius)
            self._attach_cache[key] = att
            if len(self._attach_cache) > self.cache_size:
                self._attach_cache.popitem(last=False)
        return att

    # --------------------------------------------------------------- reachable
    def reachable(self, state: np.ndarray, obj: int, targets: np.ndarray,
                  conservative: bool = False) -> np.ndarray:
        """(k,) bool: whether object `obj` can be pushed from state[obj] to each target (k,3),
        with the other objects fixed at `state`. Answered from the C-space grid of (state, obj),
        which is built once and cached keyed by the obstacle poses (rounded to 1e-6) + obj; MCTS
        and searches revisit states. Targets whose footprint collides are False.

        "Collides" follows the module's policy: a target's true footprint must be inside
        the workspace and overlap nothing; a target within ``margin`` of a neighbour is
        allowed and is entered with the margin waived near it (see the module docstring).
        Free target cells are answered by label lookup (slightly optimistic); targets on
        occupied cells are attached by exact local connections.

        With ``conservative=True`` the answer comes from the yaw-swept, shrunk path grid
        (:meth:`path_grid`) instead: fewer false positives, some false negatives; a yes
        there almost always yields a grid path in :meth:`plan_path`.
        """
        state = np.asarray(state, dtype=float).reshape(-1, 3)
        targets = np.asarray(targets, dtype=float).reshape(-1, 3)
        out = np.zeros(len(targets), dtype=bool)
        if len(targets) == 0:
            return out
        obstacles = self._obstacles(state, obj)
        if not self._end_valid(obj, state[obj][None], obstacles)[0]:
            return out
        valid = self._end_valid(obj, targets, obstacles)
        if not valid.any():
            return out
        grid = self.path_grid(state, obj) if conservative else self.grid(state, obj)
        comps = set(self._start_attachments(state, obj, grid, conservative))
        if not comps:
            return out
        lab = grid.component_of(targets)
        out = valid & np.isin(lab, list(comps))
        radius = self._static[obj].radius
        for i in np.flatnonzero(valid & (lab == 0)):
            policy = MarginPolicy(self._static[obj].vertices, obstacles, self.bounds,
                                  self.margin, target=targets[i], reach=self.reach)
            att = self._attach(grid, policy, targets[i], radius)
            out[i] = bool(comps.intersection(att))
        return out

    def sample_free(self, state: np.ndarray, obj: int, count: int, rng: np.random.Generator,
                    reachable_only: bool = True, conservative: bool = True) -> np.ndarray:
        """Up to ``count`` poses ``(k, 3)`` drawn uniformly from the free cells of the
        grid of ``(state, obj)`` (the conservative path grid, or with ``conservative=False``
        the feasibility grid that :meth:`reachable` uses); with ``reachable_only`` only
        from the components the start attaches to (push targets), else from every free
        cell (pick-n-place targets). Cell-centre poses: check them like any candidate."""
        state = np.asarray(state, dtype=float).reshape(-1, 3)
        grid = self.path_grid(state, obj) if conservative else self.grid(state, obj)
        if reachable_only:
            comps = list(self._start_attachments(state, obj, grid, conservative))
            if not comps:
                return np.zeros((0, 3))
            mask = np.isin(grid.labels, comps)
        else:
            mask = grid.labels > 0
        cells = np.argwhere(mask)
        if len(cells) == 0:
            return np.zeros((0, 3))
        pick = rng.choice(len(cells), size=min(count, len(cells)), replace=False)
        return grid.spec.cell_poses(cells[np.sort(pick)])

    # --------------------------------------------------------------- plan_path
    def plan_path(self, state, obj, target) -> PushResult:
        """The executed path: try, in order, a straight sweep, rotate-then-translate /
        translate-then-rotate, the grid path (BFS over the grid component, converted to
        waypoints, shortcut-simplified), then OMPL RRTConnect + PathSimplifier as last
        resort (if use_ompl). Each candidate validated with the swept check (margin policy
        of the module docstring), final answer validated with true footprints.
        Cached by (obj, poses of the others, start, target) (exact floats); a hit returns
        the same :class:`PushResult` object."""
        state = np.array(state, dtype=float).reshape(-1, 3)
        target = np.array(target, dtype=float).reshape(3)
        start = state[obj].copy()
        key = (obj, np.delete(state, obj, axis=0).tobytes(), start.tobytes(), target.tobytes())
        hit = self._results.get(key)
        if hit is not None:
            self._results.move_to_end(key)
            self.stats["path_hits"] += 1
            return hit
        result = self._plan(state, obj, start, target)
        self._results[key] = result
        if len(self._results) > self.cache_size:
            self._results.popitem(last=False)
        return result

    def _plan(self, state, obj, start, target) -> PushResult:
        static = self._static[obj]
        obstacles = self._obstacles(state, obj)
        if not self._end_valid(obj, start[None], obstacles)[0]:
            return PushResult(None, "start_invalid", "", 0.0)
        if not self._end_valid(obj, target[None], obstacles)[0]:
            return PushResult(None, "goal_invalid", "", 0.0)
        policy = MarginPolicy(static.vertices, obstacles, self.bounds, self.margin,
                              start=start, target=target, reach=self.reach)

        def accept(path, method):
            path = np.asarray(path, dtype=float)
            path[0], path[-1] = start, target
            # no segment turns by half a turn or nearly (outputs.md): at pi both arcs are
            # the shorter one; the pieces sweep the poses the segment swept
            path = split_large_turns(_dedupe(path, static.radius))
            if not policy.path_ok(path):
                return None
            # The validator's check; the policy implies it, this guards the contract.
            if first_collision(static.vertices, path, obstacles, self.bounds, margin=0.0) is not None:
                return None
            return PushResult(path, "ok", method, translation_length(path))

        r = accept(np.stack([start, target]), "straight")
        if r is not None:
            return r
        for mid in (np.array([start[0], start[1], target[2]]),
                    np.array([target[0], target[1], start[2]])):
            r = accept(np.stack([start, mid, target]), "rotate_translate")
            if r is not None:
                return r
        disconnected = False
        if self.use_grid:
            grid = self.grid(state, obj)
            path, disconnected = self._grid_path(grid, state, obj, start, target, policy)
            if path is not None:
                r = accept(path, "grid")
                if r is not None:
                    return r
        if disconnected and not self.ompl_when_disconnected:
            return PushResult(None, "disconnected", "", 0.0)
        if self.use_ompl:
            res = plan_rrt_connect(policy.valid_pose, start, target, self.bounds, static.radius,
                                   timeout_s=self.ompl_timeout_s, seed=self.seed,
                                   max_checks=self.ompl_max_checks)
            if res.path is not None:
                r = accept(res.path, "ompl")
                if r is not None:
                    return r
        return PushResult(None, "disconnected" if disconnected else "timeout", "", 0.0)

    def _grid_path(self, grid, state, obj, start, target, policy):
        """A policy-valid path through a grid, or None; and whether the oracle grid says
        the ends lie in different components. The conservative path grid is tried first
        (its paths keep clear of contacts), then the oracle grid itself."""
        radius = self._static[obj].radius
        t_policy = MarginPolicy(policy.vertices, policy.obstacles, self.bounds, self.margin,
                                target=target, reach=self.reach)
        s_att = self._start_attachments(state, obj, grid)
        t_att = self._attach(grid, t_policy, target, radius)
        if not set(s_att).intersection(t_att):
            return None, True
        pgrid = self.path_grid(state, obj)
        s_policy = MarginPolicy(policy.vertices, policy.obstacles, self.bounds, self.margin,
                                start=start, reach=self.reach)
        for g, sa, ta in ((pgrid, None, None), (grid, s_att, t_att)):
            if sa is None:
                sa = self._attach(g, s_policy, start, radius)
                ta = self._attach(g, t_policy, target, radius)
            common = set(sa).intersection(ta)
            if not common:
                continue
            comp = min(common, key=lambda c: sa[c][1] + ta[c][1])
            mask = g.labels == comp
            cells = _cells_with_clearance(mask, sa[comp][0], ta[comp][0])
            if cells is None:
                continue
            dense = np.concatenate([start[None], g.spec.cell_poses(cells), target[None]])
            keep = _grid_shortcut(g.spec, mask, dense)
            path = _refine(policy, dense, keep)
            if path is not None:
                return _exact_shortcut(policy, path), False
        return None, False


def _cells_with_clearance(mask: np.ndarray, src: np.ndarray, dst: np.ndarray) -> np.ndarray | None:
    """A cell path ``src -> dst`` in ``mask`` that keeps a cell of clearance where it can.

    Centre sampling makes cells next to the C-obstacle unreliable, so the path runs
    from ``src`` to the nearest cell of the mask eroded by ``PATH_CLEARANCE_CELLS``,
    through the eroded mask, and out to ``dst``; if the eroded mask does not connect
    them, the plain shortest path in ``mask`` is used.
    """
    inner = erode_wrapped(mask, PATH_CLEARANCE_CELLS)
    if inner.any():
        head = bfs_cells(mask, src, inner)
        tail = bfs_cells(mask, dst, inner)
        if head is not None and tail is not None:
            mid = bfs_cells(inner, head[-1], tail[-1])
            if mid is not None:
                return np.concatenate([head[:-1], mid, tail[::-1][1:]])
    return bfs_cells(mask, src, dst)


def _dedupe(path: np.ndarray, radius: float) -> np.ndarray:
    """Drop interior waypoints that repeat their predecessor (within ``DUPLICATE_TOL``)."""
    keep = [0]
    for i in range(1, len(path)):
        if i == len(path) - 1 or vertex_travel(path[keep[-1]], path[i], radius) > DUPLICATE_TOL:
            keep.append(i)
    out = path[keep]
    if len(out) > 2 and vertex_travel(out[-2], out[-1], radius) <= DUPLICATE_TOL:
        out = np.delete(out, -2, axis=0)
    return out


def _grid_shortcut(spec: GridSpec, mask: np.ndarray, dense: np.ndarray) -> list[int]:
    """Indices into ``dense`` of a greedy line-of-sight simplification on the grid.

    ``dense[0]``/``dense[-1]`` are the exact ends (their cells may be occupied), so
    they stay linked to their attach cells; in between, from each kept waypoint the
    farthest waypoint in grid line of sight is found by binary search.
    """
    n = len(dense)
    if n <= 3:
        return list(range(n))
    keep = [0, 1]
    i = 1
    last = n - 2
    while i < last:
        lo, hi = i + 1, last
        while lo < hi:
            mid = (lo + hi + 1) // 2
            if segment_in_mask(spec, mask, dense[i], dense[mid]):
                lo = mid
            else:
                hi = mid - 1
        keep.append(lo)
        i = lo
    keep.append(n - 1)
    return keep


def _refine(policy: MarginPolicy, dense: np.ndarray, keep: list[int]) -> np.ndarray | None:
    """Exact-check each kept segment; split failing ones at the middle dense waypoint.

    Returns the waypoints (a sub-sequence of ``dense``) or None when a segment between
    consecutive dense waypoints fails (the grid was optimistic there).
    """
    out = [keep[0]]
    stack = [(a, b) for a, b in zip(keep[:-1], keep[1:])][::-1]
    while stack:
        a, b = stack.pop()
        if policy.path_ok(dense[[a, b]]):
            out.append(b)
            continue
        if b - a <= 1:
            return None
        m = (a + b) // 2
        stack.append((m, b))
        stack.append((a, m))
    return dense[out]


def _exact_shortcut(policy: MarginPolicy, path: np.ndarray) -> np.ndarray:
    """Greedy exact shortcuts: from each waypoint jump to the farthest reachable one."""
    if len(path) <= 2:
        return path
    out = [0]
    i = 0
    n = len(path)
    while i < n - 1:
        for j in range(n - 1, i, -1):
            if j == i + 1 or policy.path_ok(path[[i, j]]):
                out.append(j)
                i = j
                break
    return path[out]
