"""Random rearrangement cases that are feasible by construction.

``generate_case(n_objects, seed)`` returns a :class:`~planning.case.Case` whose
goal was *reached* from its start by a recorded sequence of valid actions (the
witness), so every generated case is solvable. The distribution (all lengths in
metres, angles in radians, defaults of :class:`GeneratorParams`):

Objects
    - Shape family, drawn with weights ``family_weights``: rectangles 0.25,
      ellipses (16-24-gons) 0.20, random convex hulls 0.20, L-shapes 0.10,
      T-shapes 0.10, random star-shaped polygons 0.15 (so 35 % non-convex).
      See :mod:`planning.generator.shapes`.
    - Largest dimension (diameter: largest vertex-to-vertex distance)
      ``0.05 + 0.25 * Beta(1.5, 2.5)``: 5-30 cm, median about 14 cm; every
      footprint is at least 3 cm wide (minimum-area bounding rectangle).
    - Object-frame origin (suction point): the area centroid, or the pole of
      inaccessibility when the centroid is less than 12 mm inside the polygon.
    - Height uniform in [0.03, 0.08].
    - Push-only rule (heavy or long objects): an object is push-only when its
      estimated mass ``density * area * height`` (600 kg/m^3) exceeds the
      suction payload 0.30 kg, or its largest dimension exceeds 0.22 m. This
      makes about 42 % of objects push-only (the paper: 2.75 of 6.0 per case,
      46 %). Push-only objects get ``primitives: [push]``; the others
      ``[pick_place]`` as in the paper (``[pick_place, push]`` with
      ``light_can_push``).
    - Symmetry order 2 for rectangles and ellipses, 1 otherwise; a random
      muted colour per object.
    - If the footprints' total area exceeds ``max_fill`` (35 %) of the
      workspace, the object set is drawn again.

Models (``models``, default ``"prism"``)
    ``"prism"`` draws the families above, written without a ``model`` key (the output
    for a seed is what it was before models existed). ``"mixed"`` draws cylinders,
    boxes and bowls instead (:mod:`planning.generator.models`, ``model_mix``: cylinder
    radius 3-6 cm, height 4-12 cm; box long side 5-16 cm, side ratio 0.4-1, height
    3-10 cm; bowl rim radius 6-9 cm, height 5-8 cm; weights 0.4 / 0.3 / 0.3 and, with
    three objects or more, each type at least once), with matching polygons (a 32-gon
    for round ones, symmetry 32; rectangles, symmetry 2) and the push-only rule on the
    solid's volume (a bowl's shell, not its footprint times its height). Everything
    below is the same for both.

Start
    Objects are placed largest first at uniform random poses (yaw uniform), by
    rejection sampling on the true footprints: inside the workspace shrunk by
    ``wall_clearance`` (5 mm) and at least ``clearance`` (1 cm) from every other
    footprint, so a planner's 4 mm inflation never starts in collision.

Goal (the witness)
    Every object gets a *final* move; a share ``buffer_share`` (35 %) of them
    first gets an extra *buffer* move to a random free pose, early in the
    sequence, so that the others can take its start place and cycles appear
    in the dependency graph. The moves run in random order against the
    current state:

    - Target poses: for final moves, with probability ``anchor_prob`` (0.8),
      around the start pose of an object that has already moved away (normal
      offsets of ``anchor_spread`` = 3 cm per axis); otherwise uniform. Anchors
      are weighted: ``cycle_anchor_weight`` (6) for the start of an object now in
      its buffer, or of an object whose goal overlaps the mover's start (either
      makes a dependency cycle), 1 for the others. Yaw uniform. Every target keeps
      ``clearance`` from the other footprints and ``wall_clearance`` from the
      walls, and is at least ``min_move`` (4 cm) or ``min_turn`` (25 deg, modulo
      symmetry) away from the object's current pose and, for the final move,
      from its start (so no object starts at its goal).
    - Pick-n-place objects jump to the target. Push-only objects are pushed
      along a straight path (position and yaw interpolated together) or a
      rotate-in-place-then-translate path, to a target within ``push_reach``
      (35 cm); the path must pass :func:`planning.motion.sweep.path_is_free`
      with margin ``push_margin`` (4 mm, the planners' inflation).
    - A move that finds no valid target is retried later in the sequence
      (buffer moves are dropped instead); a candidate where some object never
      moves is rejected.

    The goal is the state after the last move. ``meta.witness`` holds the
    moves (``object``, ``kind``, ``path`` ``(k, 3)``), ``meta.witness_actions``
    their number, an upper bound on the optimal plan length.

Non-triviality filter (``n >= 2``)
    A candidate is rejected, and the next sub-seed tried, when the dependency
    graph on the start (:func:`planning.lower_bound.dependency_graph`: ``i -> j``
    when goal_i overlaps start_j) has fewer than ``max(1, n // 3)`` edges, or
    when fewer than half of the objects have a goal overlapping another
    object's start.

Difficulty (``difficulty``, default ``"normal"``)
    ``"normal"`` is everything above. ``"hard"`` (``hard``, :class:`HardParams`) changes
    three things and keeps the rest (start placement, clearances, witness, filter):

    - objects: drawn as above (either model set; the ``max_fill`` redraw is skipped), then
      scaled to a fill drawn uniformly from ``hard.fill_range`` (0.21-0.35, the paper's
      real-robot cases), each at least ``hard.min_width`` (5 cm) wide and at most
      ``hard.max_diameter`` (0.32 m) long. The ``hard.push_share`` (40 %) heaviest are
      push-only (:mod:`planning.generator.density`);
    - goal: planned dependency cycles, each closed by a buffer move, with push-only
      objects swapped by the planners' push motion through the crowd
      (:mod:`planning.generator.hard`);
    - filter: also a minimum feedback vertex set of at least ``max(1, floor(0.15 n))`` in
      the *robust* dependency graph (the edges no placement within the goal tolerance
      avoids, :mod:`planning.robust_dependency`), with a push-only object on one of its
      cycles; hard cases need ``n >= 2``. That graph's bound is recorded as
      ``meta.robust_lower_bound_actions``.

Workspace
    ``workspace`` is a rectangle ``(x_min, x_max, y_min, y_max)`` (default the paper's) or
    ``"mixed"``. ``"mixed"`` draws one table of :data:`planning.generator.workspaces.WORKSPACES` per
    case, uniformly among those large enough for ``n`` objects
    (:func:`planning.generator.workspaces.eligible_workspaces`), from ``default_rng(SeedSequence(seed, spawn_key=(2,)))``. The table is
    recorded in ``meta.generator.workspace`` and ``workspace_name``.

Determinism
    Attempt ``a`` of ``generate_case(n, seed)`` draws from
    ``numpy.random.default_rng(SeedSequence(seed, spawn_key=(0, a)))``; case ``k``
    of ``generate_cases(n, count, seed)`` is ``generate_case(n, seed_k)`` with
    ``seed_k`` the first 63-bit word of ``SeedSequence(seed, spawn_key=(1, k))``.
    ``meta.generator`` records ``seed``, ``attempt`` and every parameter, so a
    case can be regenerated from its own file. ``meta.difficulty`` is ``normal`` or
    ``hard``; hard cases also record ``meta.generator.target_fill``, the drawn fill.
"""
from __future__ import annotations

import colorsys
from dataclasses import asdict, dataclass, field, replace
from typing import Sequence

import numpy as np
import shapely

from planning.actions import Action
from planning.arm.tool_stack import with_wrist_yaw
from planning.case import PAPER_WORKSPACE, PICK_PLACE, PUSH, Case, ObjectModel, ObjectSpec
from planning.case_io import FORMAT, case_from_dict
from planning.errors import BadInputError
from planning.generator.density import density_scales, heaviest
from planning.generator.hard import DIFFICULTIES, HardParams, HardSchedule, judge
from planning.generator.models import ModelMix, draw_model_objects
from planning.generator.scene import Scene, far_enough, round_poses
from planning.generator.shapes import (FAMILIES, SYMMETRY, VERTEX_DECIMALS, area, diameter,
                                       min_width, sample_footprint)
from planning.generator.workspaces import (HARD_AREA_PER_OBJECT, MIXED, NORMAL_AREA_PER_OBJECT,
                                           draw_workspace)
from planning.lower_bound import action_lower_bound, dependency_graph
from planning.motion.sweep import path_is_free
from planning.object_models import solid_volume

GENERATOR_VERSION = 1
#: Values of ``GeneratorParams.models``.
MODEL_SETS = ("prism", "mixed")


@dataclass(frozen=True)
class GeneratorParams:
    """Parameters of the case distribution (see the module docstring).

    Attributes:
        family_weights: relative weight of each shape family in ``planning.generator.shapes.FAMILIES``.
        diameter_range: ``(min, max)`` largest dimension, metres.
        diameter_beta: ``(a, b)`` of the Beta law that spreads diameters over the range.
        min_side: smallest allowed width of a footprint, metres.
        height_range: ``(min, max)`` object height, metres.
        density: assumed density, kg/m^3, for the mass estimate ``density * area * height``.
        payload: largest mass, kg, that may be lifted; heavier objects are push-only.
        max_lift_dimension: objects whose largest dimension exceeds this (m) are push-only.
        light_can_push: whether liftable objects may also be pushed (paper: no).
        max_fill: largest total footprint area as a fraction of the workspace area.
        clearance: smallest gap, metres, between footprints at every placement.
        wall_clearance: smallest gap, metres, between a placed footprint and the workspace edge.
        push_margin: inflation, metres, of a pushed footprint along its path.
        push_reach: largest push displacement, metres.
        min_move: smallest displacement, metres, that counts as a move ...
        min_turn_deg: ... unless the yaw changes by at least this many degrees.
        buffer_share: expected fraction of objects that get an extra buffer move.
        anchor_prob: probability that a final move targets a vacated start pose.
        anchor_spread: standard deviation, metres, of targets around an anchor, per axis.
        cycle_anchor_weight: anchor weight (others: 1) of the start of an object in its
            buffer, or of one whose goal overlaps the mover's start (both make cycles).
        batch: candidate poses drawn per sampling round.
        rounds: sampling rounds per move (and per start placement) before giving up.
        path_checks: swept-path checks per push move and round.
        max_attempts: candidates tried before :func:`generate_case` gives up.
        difficulty: ``"normal"`` or ``"hard"`` (module docstring).
        hard: the parameters of hard cases (:class:`planning.generator.hard.HardParams`).
        models: ``"prism"`` (the shape families above, extruded; no ``model`` key) or
            ``"mixed"`` (cylinders, boxes and bowls with their ``model``, drawn by
            ``model_mix`` instead of the families, diameters and heights above).
        model_mix: the distribution of ``mixed`` objects
            (:class:`planning.generator.models.ModelMix`).
    """

    family_weights: tuple[float, ...] = (0.25, 0.20, 0.20, 0.10, 0.10, 0.15)
    diameter_range: tuple[float, float] = (0.05, 0.30)
    diameter_beta: tuple[float, float] = (1.5, 2.5)
    min_side: float = 0.03
    height_range: tuple[float, float] = (0.03, 0.08)
    density: float = 600.0
    payload: float = 0.30
    max_lift_dimension: float = 0.22
    light_can_push: bool = False
    max_fill: float = 0.35
    clearance: float = 0.01
    wall_clearance: float = 0.005
    push_margin: float = 0.004
    push_reach: float = 0.35
    min_move: float = 0.04
    min_turn_deg: float = 25.0
    buffer_share: float = 0.35
    anchor_prob: float = 0.8
    anchor_spread: float = 0.03
    cycle_anchor_weight: float = 6.0
    batch: int = 48
    rounds: int = 6
    path_checks: int = 6
    max_attempts: int = 200
    models: str = "prism"
    model_mix: ModelMix = ModelMix()
    difficulty: str = "normal"
    hard: HardParams = HardParams()

    def __post_init__(self):
        if self.difficulty not in DIFFICULTIES:
            raise BadInputError(f"needs one of {', '.join(DIFFICULTIES)}, got {self.difficulty!r}",
                                field="difficulty")
        if self.models not in MODEL_SETS:
            raise BadInputError(f"needs one of {', '.join(MODEL_SETS)}, got {self.models!r}",
                                field="models")
        if len(self.family_weights) != len(FAMILIES) or min(self.family_weights) < 0 \
                or sum(self.family_weights) <= 0:
            raise BadInputError(f"needs {len(FAMILIES)} non-negative weights",
                                field="family_weights")
        lo, hi = self.diameter_range
        if not 0.0 < lo <= hi:
            raise BadInputError(f"needs 0 < min <= max, got {self.diameter_range}",
                                field="diameter_range")


@dataclass
class _Objects:
    """The drawn object set: families (or model types), ``(m, 2)`` polygons, heights,
    push-only flags, colours, diameters, goal-test symmetry orders and ``model`` mappings
    (``None`` for prisms)."""

    families: list[str]
    polygons: list[np.ndarray]
    heights: np.ndarray
    push_only: np.ndarray
    colors: list[tuple[float, float, float]]
    diameters: np.ndarray = field(default_factory=lambda: np.zeros(0))
    symmetries: list[int] = field(default_factory=list)
    models: list[dict | None] = field(default_factory=list)
    target_fill: float | None = None


def is_push_only(poly_area: float, height: float, largest_dimension: float,
                 params: GeneratorParams = GeneratorParams(),
                 volume: float | None = None) -> bool:
    """The push-only rule: mass estimate above the payload, or too long to lift.

    Args:
        poly_area: footprint area, m^2.
        height: object height, m.
        largest_dimension: diameter of the footprint, m.
        volume: the solid's volume, m^3, when it is not the prism's ``poly_area * height``
            (a cylinder, a bowl's shell).
    """
    if volume is None:
        mass = params.density * poly_area * height
    else:
        mass = params.density * volume
    return bool(mass > params.payload or largest_dimension > params.max_lift_dimension)


def _random_colors(rng: np.random.Generator, n: int) -> list[tuple[float, float, float]]:
    colors = []
    for _ in range(n):
        r, g, bl = colorsys.hsv_to_rgb(rng.uniform(), rng.uniform(0.35, 0.7), rng.uniform(0.75, 0.95))
        colors.append((round(r, 3), round(g, 3), round(bl, 3)))
    return colors


def _draw_model_objects(rng: np.random.Generator, n: int, ws_area: float,
                        params: GeneratorParams) -> _Objects | None:
    drawn = draw_model_objects(rng, n, params.model_mix, params.min_side)
    areas = np.array([area(d.polygon) for d in drawn])
    if params.difficulty == "normal" and areas.sum() > params.max_fill * ws_area:
        return None
    push_only = np.array([is_push_only(ar, d.height, d.diameter, params, d.volume)
                          for ar, d in zip(areas, drawn)])
    return _Objects([d.kind for d in drawn], [d.polygon for d in drawn],
                    np.array([d.height for d in drawn]), push_only, _random_colors(rng, n),
                    np.array([d.diameter for d in drawn]), [d.symmetry for d in drawn],
                    [d.model for d in drawn])


def _draw_objects(rng: np.random.Generator, n: int, ws_area: float,
                  params: GeneratorParams) -> _Objects | None:
    if params.models == "mixed":
        return _draw_model_objects(rng, n, ws_area, params)
    weights = np.asarray(params.family_weights, dtype=float)
    weights = weights / weights.sum()
    lo, hi = params.diameter_range
    a, b = params.diameter_beta
    families = [str(f) for f in rng.choice(FAMILIES, size=n, p=weights)]
    diameters = lo + (hi - lo) * rng.beta(a, b, size=n)
    polygons = [sample_footprint(rng, f, d, params.min_side) for f, d in zip(families, diameters)]
    heights = np.round(rng.uniform(*params.height_range, size=n), 4)
    areas = np.array([area(p) for p in polygons])
    if params.difficulty == "normal" and areas.sum() > params.max_fill * ws_area:
        return None
    push_only = np.array([is_push_only(ar, h, d, params)
                          for ar, h, d in zip(areas, heights, diameters)])
    colors = _random_colors(rng, n)
    return _Objects(families, polygons, heights, push_only, colors, diameters,
                    [SYMMETRY[f] for f in families], [None] * n)


def _mass(objs: _Objects, k: int, params: GeneratorParams) -> float:
    """Mass estimate (kg) of object ``k``: ``density`` times the solid's volume."""
    poly, height, model = objs.polygons[k], float(objs.heights[k]), objs.models[k]
    if model is None:
        return params.density * area(poly) * height
    spec = ObjectSpec(objs.families[k], (PICK_PLACE,), poly, height,
                      model=ObjectModel(model["type"]))
    return params.density * solid_volume(spec)


def _fit_to_table(rng: np.random.Generator, objs: _Objects, ws_area: float,
                  params: GeneratorParams) -> _Objects | None:
    """A hard case's objects: scaled to a fill drawn from ``hard.fill_range``, the heaviest
    push-only (:mod:`planning.generator.density`); ``None`` when the fill is out of reach."""
    hard = params.hard
    fill = float(rng.uniform(*hard.fill_range))
    polys = objs.polygons
    scales = density_scales(np.array([area(p) for p in polys]),
                            np.array([diameter(p) for p in polys]),
                            np.array([min_width(p) for p in polys]), fill * ws_area,
                            max(params.min_side, hard.min_width), hard.max_diameter)
    if scales is None:
        return None
    polys = [np.round(p * f, VERTEX_DECIMALS) + 0.0 for p, f in zip(polys, scales)]
    out = replace(objs, polygons=polys, diameters=np.array([diameter(p) for p in polys]),
                  target_fill=round(fill, 4))
    masses = np.array([_mass(out, k, params) for k in range(len(polys))])
    return replace(out, push_only=heaviest(masses, hard.push_share))


def _place_start(rng: np.random.Generator, scene: Scene, objs: _Objects,
                 params: GeneratorParams) -> bool:
    order = np.argsort([-area(p) for p in objs.polygons], kind="stable")
    for i in order:
        for _ in range(params.rounds * 3):
            poses = round_poses(scene.uniform_poses(rng, params.batch))
            ok = np.flatnonzero(scene.free_mask(i, poses))
            if len(ok):
                scene.set_pose(i, poses[ok[0]])
                break
        else:
            return False
    return True


class _Witness:
    """Builds the goal by moving objects one at a time from the start."""

    def __init__(self, rng: np.random.Generator, scene: Scene, objs: _Objects,
                 params: GeneratorParams):
        self.rng, self.scene, self.objs, self.params = rng, scene, objs, params
        n = len(objs.polygons)
        self.start = np.array([scene.poses[i] for i in range(n)])
        self.start_polys = list(scene.footprints)
        self.moved = np.zeros(n, dtype=bool)
        self.final = np.zeros(n, dtype=bool)
        self.actions: list[Action] = []

    def _anchor_weights(self, i: int) -> np.ndarray:
        w = np.where(self.moved, 1.0, 0.0)
        w[i] = 0.0
        for j in np.flatnonzero(w):
            waiting = not self.final[j]          # in its buffer: its start invites a cycle
            closes = self.final[j] and shapely.intersects(self.scene.footprints[j],
                                                          self.start_polys[i])
            if waiting or closes:
                w[j] = self.params.cycle_anchor_weight
        return w

    def candidates(self, i: int, final: bool) -> np.ndarray:
        """Free candidate target poses ``(k, 3)`` for a move of object ``i`` (placement rules
        of the module docstring), in the order drawn."""
        rng, p, scene = self.rng, self.params, self.scene
        k = p.batch
        cur = scene.poses[i]
        poses = None
        if final and rng.uniform() < p.anchor_prob:
            w = self._anchor_weights(i)
            if w.sum() > 0:
                j = rng.choice(len(w), p=w / w.sum())
                poses = np.column_stack([self.start[j, 0] + rng.normal(0, p.anchor_spread, k),
                                         self.start[j, 1] + rng.normal(0, p.anchor_spread, k),
                                         rng.uniform(-np.pi, np.pi, k)])
        if poses is None:
            if self.objs.push_only[i]:
                r = p.push_reach * np.sqrt(rng.uniform(0, 1, k))
                t = rng.uniform(0, 2 * np.pi, k)
                poses = np.column_stack([cur[0] + r * np.cos(t), cur[1] + r * np.sin(t),
                                         rng.uniform(-np.pi, np.pi, k)])
            else:
                poses = scene.uniform_poses(rng, k)
        poses = round_poses(poses)
        sym = self.objs.symmetries[i]
        ok = far_enough(poses, cur, sym, p)
        if final:
            ok &= far_enough(poses, self.start[i], sym, p)
        if self.objs.push_only[i]:
            ok &= np.hypot(poses[:, 0] - cur[0], poses[:, 1] - cur[1]) <= p.push_reach
        poses = poses[ok]
        if len(poses):
            poses = poses[scene.free_mask(i, poses)]
        return poses

    def _push_path(self, i: int, target: np.ndarray) -> np.ndarray | None:
        cur = self.scene.poses[i]
        straight = np.array([cur, target])
        turn_first = np.array([cur, [cur[0], cur[1], target[2]], target])
        paths = [straight, turn_first] if self.rng.uniform() < 0.5 else [turn_first, straight]
        others = self.scene.others(i)
        for path in paths:
            if path_is_free(self.objs.polygons[i], path, others, self.scene.bounds,
                            margin=self.params.push_margin):
                return path
        return None

    def move(self, i: int, final: bool) -> bool:
        """Try to move object ``i``; on success record the action and return True."""
        for _ in range(self.params.rounds):
            cands = self.candidates(i, final)
            if not len(cands):
                continue
            if self.objs.push_only[i]:
                for target in cands[:self.params.path_checks]:
                    path = self._push_path(i, target)
                    if path is not None:
                        self.commit(Action.push(i, path), final)
                        return True
            else:
                self.commit(Action.pick_place(i, self.scene.poses[i], cands[0]), final)
                return True
        return False

    def commit(self, action: Action, final: bool) -> None:
        self.actions.append(action)
        self.scene.set_pose(action.obj, action.to_pose)
        self.moved[action.obj] = True
        self.final[action.obj] |= final

    def run(self) -> bool:
        """Execute the random move schedule; False if some object never got its final move."""
        rng = self.rng
        n = len(self.moved)
        tasks = [(int(i), True) for i in rng.permutation(n)]
        for b in np.flatnonzero(rng.uniform(size=n) < self.params.buffer_share):
            tasks.remove((int(b), True))
            pos = int(rng.integers(len(tasks) // 2, len(tasks) + 1))
            tasks.insert(pos, (int(b), True))
            tasks.insert(int(rng.integers(0, pos + 1)), (int(b), False))
        budget = 2 * len(tasks)
        while tasks and budget > 0:
            i, final = tasks.pop(0)
            if self.move(i, final):
                continue
            if final:
                tasks.append((i, final))
                budget -= 1
        return bool(self.final.all())


def case_seed(seed: int, k: int) -> int:
    """The 63-bit seed of case ``k`` of :func:`generate_cases` with root ``seed``."""
    word = np.random.SeedSequence(seed, spawn_key=(1, k)).generate_state(1, np.uint64)[0]
    return int(word >> np.uint64(1))


def _check_args(n_objects, seed, workspace) -> tuple[float, float, float, float] | str:
    if isinstance(n_objects, bool) or not isinstance(n_objects, (int, np.integer)) \
            or not 1 <= n_objects <= 32:
        raise BadInputError(f"needs an integer in 1..32, got {n_objects!r}", field="n_objects")
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise BadInputError(f"needs a non-negative integer, got {seed!r}", field="seed")
    if isinstance(workspace, str):
        if workspace != MIXED:
            raise BadInputError(f"needs (x_min, x_max, y_min, y_max) or {MIXED!r}, got "
                                f"{workspace!r}", field="workspace")
        return MIXED
    ws = tuple(float(v) for v in workspace)
    if len(ws) != 4 or not (ws[0] < ws[1] and ws[2] < ws[3]):
        raise BadInputError(f"needs (x_min, x_max, y_min, y_max) with min < max, got {workspace!r}",
                            field="workspace")
    return ws


def nontrivial(case: Case) -> bool:
    """The non-triviality filter on the start (module docstring); always True for one object."""
    n = case.n
    if n < 2:
        return True
    adj = dependency_graph(case, case.start)
    edges = int(adj.sum())
    blocked = int(adj.any(axis=1).sum())
    return edges >= max(1, n // 3) and 2 * blocked >= n


def _build_case(name: str, ws, objs: _Objects, start: np.ndarray, goal: np.ndarray,
                witness: list[Action], meta_gen: dict, light_can_push: bool,
                difficulty: str) -> Case:
    names = [f"{f}{k}" for k, f in enumerate(objs.families)]
    objects = []
    for k, name_k in enumerate(names):
        prims = [PUSH] if objs.push_only[k] else ([PICK_PLACE, PUSH] if light_can_push
                                                   else [PICK_PLACE])
        entry = {
            "name": name_k,
            "primitives": prims,
            "polygon": objs.polygons[k].tolist(),
            "height": float(objs.heights[k]),
            "symmetry": objs.symmetries[k],
            "color": list(objs.colors[k]),
            "start": [float(v) for v in start[k]],
            "goal": [float(v) for v in goal[k]],
        }
        if objs.models[k] is not None:
            entry["model"] = dict(objs.models[k])
        objects.append(entry)
    meta = {
        "source": "planning.generator",
        "difficulty": difficulty,
        "generator": meta_gen,
        "witness_actions": len(witness),
        "witness": [{"object": names[a.obj], "kind": a.kind,
                     "path": [[float(v) for v in p] for p in a.path]} for a in witness],
    }
    data = {"format": FORMAT, "name": name,
            "workspace": {"x": [ws[0], ws[1]], "y": [ws[2], ws[3]]},
            "objects": objects, "meta": meta}
    return case_from_dict(data, source=f"<generated case {name}>")


def generate_case_with_witness(n_objects: int, seed: int,
                               workspace: Sequence[float] | str = PAPER_WORKSPACE,
                               name: str | None = None,
                               params: GeneratorParams | None = None) -> tuple[Case, list[Action]]:
    """A feasible, non-trivial random case and the witness plan that built its goal.

    Args:
        n_objects: number of objects, 1..32 (2..32 for hard cases).
        seed: non-negative integer; the result is a pure function of the arguments.
        workspace: ``(x_min, x_max, y_min, y_max)`` in metres, or ``"mixed"`` (one of
            :data:`planning.generator.workspaces.WORKSPACES`, drawn from ``seed``).
        name: case name (default ``gen_<n>_<seed>``).
        params: the distribution (default :class:`GeneratorParams`).

    Returns:
        ``(case, witness)``: the witness is a list of :class:`~planning.actions.Action`
        that turns ``case.start`` into ``case.goal`` and is valid (pick-n-place targets
        free, push paths free with ``params.push_margin``).

    Raises:
        BadInputError: bad arguments, or no candidate passed after ``params.max_attempts``
            (too many or too large objects for the workspace).
    """
    params = params or GeneratorParams()
    ws = _check_args(n_objects, seed, workspace)
    n = int(n_objects)
    hard = params.difficulty == "hard"
    if hard and n < 2:
        raise BadInputError(f"hard cases need at least 2 objects (a dependency cycle), got {n}",
                            field="n_objects")
    ws_name = None
    if ws == MIXED:
        ws_rng = np.random.default_rng(np.random.SeedSequence(int(seed), spawn_key=(2,)))
        per_object = HARD_AREA_PER_OBJECT if hard else NORMAL_AREA_PER_OBJECT[params.models]
        ws_name, ws = draw_workspace(ws_rng, n, per_object)
    ws_area = (ws[1] - ws[0]) * (ws[3] - ws[2])
    name = name or f"gen_{n}_{seed}"
    for attempt in range(params.max_attempts):
        rng = np.random.default_rng(np.random.SeedSequence(int(seed), spawn_key=(0, attempt)))
        objs = _draw_objects(rng, n, ws_area, params)
        if objs is not None and hard:
            objs = _fit_to_table(rng, objs, ws_area, params)
        if objs is None:
            continue
        scene = Scene(objs.polygons, ws, params)
        if not _place_start(rng, scene, objs, params):
            continue
        witness = _Witness(rng, scene, objs, params)
        if not (HardSchedule(witness, params.hard).run() if hard else witness.run()):
            continue
        goal = np.array(scene.poses)
        meta_gen = {"version": GENERATOR_VERSION, "n_objects": n, "seed": int(seed),
                    "attempt": attempt, "workspace": list(ws),
                    "params": _params_to_meta(params)}
        if ws_name is not None:
            meta_gen["workspace_name"] = ws_name
        if hard:
            meta_gen["target_fill"] = objs.target_fill
        case = _build_case(name, ws, objs, witness.start, goal, witness.actions, meta_gen,
                           params.light_can_push, params.difficulty)
        if not nontrivial(case):
            continue
        actions = _with_wrist_yaws(case, witness.actions)
        if actions is None:
            continue
        meta = {**case.meta, "lower_bound_actions": action_lower_bound(case).actions}
        if hard:
            verdict = judge(case, params.hard)
            if not verdict.ok:
                continue
            meta["robust_lower_bound_actions"] = verdict.robust_bound.actions
        return replace(case, meta=meta), actions
    raise BadInputError(f"no feasible non-trivial {params.difficulty} case of {n} objects after "
                        f"{params.max_attempts} attempts; use fewer objects or a larger workspace",
                        field="n_objects")


def _with_wrist_yaws(case: Case, actions: list[Action]) -> list[Action] | None:
    """The witness ``actions`` (from ``case.start``), each with the wrist yaw at its seal
    whose tool stack (flange, camera housing) clears every object
    (:func:`planning.arm.tool_stack.with_wrist_yaw`), or ``None`` when one has none: the
    case is drawn again, so that a generated case stays feasible by construction for the
    whole tool, not only the cup and the carried object."""
    state = case.start.copy()
    out = []
    for a in actions:
        held = with_wrist_yaw(a, case, state)
        if held is None:
            return None
        out.append(held)
        state = held.apply(state)
    return out


def generate_case(n_objects: int, seed: int,
                  workspace: Sequence[float] | str = PAPER_WORKSPACE,
                  name: str | None = None, params: GeneratorParams | None = None) -> Case:
    """A feasible, non-trivial random case (see :func:`generate_case_with_witness`)."""
    return generate_case_with_witness(n_objects, seed, workspace, name, params)[0]


def generate_cases(n_objects: int, count: int, seed: int,
                   workspace: Sequence[float] | str = PAPER_WORKSPACE,
                   params: GeneratorParams | None = None,
                   prefix: str | None = None) -> list[Case]:
    """``count`` cases; case ``k`` is ``generate_case(n_objects, seed_k)`` named ``<prefix>_<k>``.

    ``seed_k`` is derived from ``(seed, k)`` by ``numpy.random.SeedSequence`` (module
    docstring), so case ``k`` does not depend on ``count`` (with ``workspace="mixed"``
    neither does its table). ``prefix`` defaults to ``gen_<n>_s<seed>``.
    """
    if isinstance(count, bool) or not isinstance(count, (int, np.integer)) or count < 0:
        raise BadInputError(f"needs a non-negative integer, got {count!r}", field="count")
    _check_args(n_objects, seed, workspace)
    prefix = prefix or f"gen_{int(n_objects)}_s{int(seed)}"
    return [generate_case(n_objects, case_seed(int(seed), k), workspace,
                          name=f"{prefix}_{k:03d}", params=params) for k in range(count)]


def _lists(mapping: dict) -> dict:
    return {k: (list(v) if isinstance(v, tuple) else _lists(v) if isinstance(v, dict) else v)
            for k, v in mapping.items()}


def _params_to_meta(params: GeneratorParams) -> dict:
    """The parameters as plain YAML values; ``models`` and ``model_mix`` only when the
    objects are not prisms, ``difficulty`` and ``hard`` only for hard cases (so normal prism
    cases record the parameters they recorded before models and difficulties existed)."""
    out = _lists(asdict(params))
    if params.models == "prism":
        del out["models"], out["model_mix"]
    if params.difficulty == "normal":
        del out["difficulty"], out["hard"]
    return out


def params_from_meta(meta: dict) -> GeneratorParams:
    """The :class:`GeneratorParams` recorded in a generated case's ``meta.generator.params``."""
    raw = dict(meta["generator"]["params"])
    mix = raw.pop("model_mix", None)
    hard = raw.pop("hard", None)
    params = _tuples(raw)
    if mix is not None:
        params["model_mix"] = ModelMix(**_tuples(mix))
    if hard is not None:
        params["hard"] = HardParams(**_tuples(hard))
    return GeneratorParams(**params)


def _tuples(mapping: dict) -> dict:
    return {k: tuple(v) if isinstance(v, list) else v for k, v in mapping.items()}


def witness_from_meta(case: Case) -> list[Action]:
    """The witness plan stored in ``case.meta['witness']`` as :class:`~planning.actions.Action`."""
    if "witness" not in case.meta:
        raise BadInputError("case has no witness plan in meta", source=case.name, field="meta")
    return [Action(entry["kind"], case.index(entry["object"]), np.asarray(entry["path"]))
            for entry in case.meta["witness"]]
