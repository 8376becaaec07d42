"""A*: optimal search over action sequences, with a certificate (``--planner astar``).

Search space. A node is a state; an edge moves one object, either to its goal
(the exact goal pose, else the first free pose inside the goal tolerance; the
safety margin is waived at goals, as in the other planners) or to a buffer
pose. Buffer poses come from a grid over the workspace (``BUFFER_GRID_STEP``)
at the object's current and goal yaw, kept when free, ranked by how many goals
of other off-goal objects they block, then by whether they sit in a push-only
object's straight corridor, then by travel; the ``pool`` best are used. Buffer
poses of push-only objects must also be reachable by a push according to a
coarse C-space grid (``filter_resolution``). Only objects that are in the way
get buffer moves: those on the goal of an object off its goal, and those in the
corridor of an off-goal push-only object (overlapping the convex hull of its
current and goal footprints), whether its goal is free yet or not.

Costs and heuristic. ``g`` counts actions; ``h`` is the action lower bound for
this move set: objects off goal + MFVS of the dependency graph whose edge
``i -> j`` means *every* goal pose of ``i`` in the move set overlaps ``j`` (so
``j`` must move first) + 2 for each object at its goal that some goal needs
cleared (it must leave and come back). ``h`` never overestimates the actions
left in this move set, so A* with weight 1 is optimal for the move set. It is *not* a
lower bound on every plan: a plan outside the move set may leave an object anywhere its
goal test accepts, not only at the five goal poses, and so dodge a thin overlap. What the
certificate calls proven rests on the case's sound bound instead,
:func:`planning.robust_dependency.robust_lower_bound` (edges that hold at every pose the
goal tolerance accepts; it never exceeds ``h`` at the start). Ties
go to the lower ``h`` (the deeper node), then to the lower secondary objective
(``secondary``: the paper's action cost by default, or robot time).

Laziness. Push feasibility is decided when a node is expanded (popped), not
when it is generated: straight sweep, rotate-translate, the C-space grid path,
OMPL last (:class:`~planning.motion.push_planner.PushMotion`); a push with no
valid path drops the node. Every executed path is validated exactly.

Anytime schedule. Rounds of weighted A* with decreasing weights and growing
buffer pools (``weights``, ``pools``) until the plan meets the move-set bound at
the start (``h`` there, which no round of any pool can beat, since every pool's move
set has the same goal poses; nor, then, can the sound bound, which is at most ``h``) or
the budget ends; each round prunes with the incumbent (``g + h`` must
beat it, with the admissible ``h``). Rounds of weight > 1 are *guided*: their
priority also counts :meth:`AStarSearch.corridor_penalty` (objects at their
goal inside a push-only object's corridor), which finds first plans where the
admissible heuristic's plateaus stall; weight-1 rounds never are. The plan's
certificate: its actions, the sound lower bound, the move-set bound, whether it is
proven optimal (actions <= the sound bound: no plan at all is shorter) and whether it
is optimal for the move set (a weight-1 round finished, or actions <= the move-set
bound). On hard cases, runs of the targeted rollout policy
(:mod:`planning.pmmr.targeted_rollout`, validated exactly) may supply a shorter
incumbent (:meth:`AStarSearch.rollout_incumbent`, which stops at the first run that
validates at the bound the rounds stop at); the search that follows prunes
with it, and the certificate's claims still hold for the plan returned. Weighted
rounds only serve to find a first plan, so once the rollout phase has supplied one the
weighted round in progress ends and the schedule goes on with its weight-1 rounds,
which grow the pool (4, 5, then 8 buffer poses per object by default). With ``workers = 2`` two schedules run in parallel processes
(a portfolio: the guided schedule of the params and ``PORTFOLIO_SCHEDULE``
unguided) and the better plan wins; a proven-optimal plan stops the other.

Node budget. With ``budget_nodes`` (``--budget-nodes N``) the budget is counted in node
units instead of seconds and nothing the search decides depends on the clock: every
deadline and share above is on the node count (:meth:`AStarSearch.now`), OMPL checks end
on their check count, the shortening runs to completion, and the portfolio runs both
members to their own node budget and keeps the better plan (the first member's on a tie)
instead of letting the first proven plan stop the other. Same case, params and seed: the
same plan on any machine (``AStarParams.budget_nodes``).

Shortening. The last ``SHORTEN_SHARE`` of the budget goes to
:func:`planning.plan_shortening.shorten` (merge or drop repeated moves of one
object); a shorter plan is kept only if it validates in exact geometry, and the
certificate records ``shortened_by``.
"""
from __future__ import annotations

import heapq
import itertools
import queue as queue_mod
import time
from dataclasses import asdict, dataclass, field, replace

import numpy as np
import shapely

from planning.actions import Action
from planning.case import Case
from planning.cost import RobotTimeModel, action_cost
from planning.errors import BadInputError
from planning.geometry import inside_workspace, overlaps_elementwise, within_reach
from planning.lower_bound import minimum_feedback_vertex_set_size
from planning.motion.push_planner import PushMotion
from planning.moves import DEFAULT_MARGIN, MoveChecker
from planning.ordering_bound import ordering_lower_bound
from planning.plan_io import Plan
from planning.plan_shortening import shorten
from planning.pmmr.targeted_rollout import targeted_checker, targeted_plan
from planning.process_context import worker_context
from planning.robust_dependency import robust_lower_bound
from planning.sampling import AXIS_GOAL_VARIANT_ROWS, goal_variants
from planning.validator import validate_actions

#: Spacing (m) of the buffer grid over the workspace.
BUFFER_GRID_STEP = 0.03
#: Cached candidate relations (:meth:`AStarSearch._candidate_relation`, about 1 kB each)
#: before the cache is cleared.
RELATION_CACHE_SIZE = 100_000
#: Quantisation (m and rad) of the closed-set state keys.
STATE_KEY_STEP = 0.002
#: OMPL's budget in the lazy push checks, in state-validity checks (0.5-1 s on an idle
#: core; a failed check costs all of it), so that the search does not depend on the
#: machine's load; and the wall-clock cap (s) that backs it.
OMPL_MAX_CHECKS = 30000
OMPL_TIMEOUT_S = 3.0
#: The wall-clock cap (s) of an OMPL check under a node budget (``budget_nodes``): only a
#: guard against a hang, far above what ``OMPL_MAX_CHECKS`` checks take, so that each check
#: ends on its check count and the search does not depend on the clock.
OMPL_TIMEOUT_NODES_S = 120.0
#: Under a node budget, how often (s) the portfolio looks whether a member died while it
#: waits for both members' results.
PORTFOLIO_POLL_S = 1.0
#: Share of the budget kept for shortening the plan found (merging repeated moves).
SHORTEN_SHARE = 0.1
#: Runs of the targeted rollout policy tried for an incumbent, and the largest share of
#: the remaining budget they may take.
INCUMBENT_ROLLOUTS = 200
INCUMBENT_SHARE = 0.4
#: Expansions after which a case counts as hard enough for the rollout phase (the
#: cases solved in about a second need fewer than 30).
INCUMBENT_AFTER_EXPANSIONS = 40
#: The second portfolio member's seed offset (its rollouts and OMPL differ from the first's).
PORTFOLIO_SEED_OFFSET = 1
#: The second portfolio member's schedule (weights, pools), run unguided; the first member
#: runs the params' own schedule, guided. The corridor guidance finds first plans where
#: the plain heuristic's plateaus stall (large push-only objects), and misleads on some
#: small cases, so the two members are diverse where it matters.
PORTFOLIO_SCHEDULE = ((3.0, 1.5, 1.0, 1.0, 1.0), (2, 3, 4, 5, 8))
#: Proof mode (``AStarParams.prove``, ``--prove``): the default budget (s) when none is
#: given, and the buffer pools of the weight-1 rounds over the dense move set that follow
#: the schedule (:data:`DENSE_GOAL_SET`).
PROVE_BUDGET_S = 120.0
PROVE_POOLS = (4, 8)
#: The goal-pose sets of a move set: ``AXIS_GOAL_SET``, the exact goal and four shifts by
#: 0.8 of the tolerance (rows ``AXIS_GOAL_VARIANT_ROWS`` of
#: :func:`~planning.sampling.goal_variants`); ``DENSE_GOAL_SET``, a grid over the whole
#: tolerance (``DENSE_POSITION_FRACTIONS`` per axis x ``DENSE_YAW_FRACTIONS``, 245 poses,
#: nearest the exact goal first), which finds the poses that dodge a thin overlap.
AXIS_GOAL_SET = "axis"
DENSE_GOAL_SET = "dense"
DENSE_POSITION_FRACTIONS = (0.0, 0.4, -0.4, 0.8, -0.8, 0.995, -0.995)
DENSE_YAW_FRACTIONS = (0.0, 0.5, -0.5, 0.995, -0.995)
#: Proof mode: the share of the budget kept for the strengthened sound bound
#: (:func:`planning.ordering_bound.ordering_lower_bound`), computed after the search when
#: the plan is above the robust bound (it gets whatever is left, at least
#: ``PROVE_BOUND_MIN_S``).
PROVE_BOUND_SHARE = 0.25
PROVE_BOUND_MIN_S = 5.0


@dataclass(frozen=True)
class AStarParams:
    """A* settings.

    Attributes:
        seed: seed of the push planner's randomness (OMPL); the search itself is
            deterministic.
        workers: 1 = one schedule in this process; 2 = a portfolio of two schedules.
        budget_s: total wall-clock budget (s); unused with ``budget_nodes``.
        budget_nodes: ``None`` (default): the budget is ``budget_s`` seconds. Else a
            deterministic budget in node units instead of seconds, and no decision of the
            search reads the clock: each node popped by a round counts 1, each rollout run of
            the incumbent phase counts the moves it made (a failed run: its action limit);
            every share of the time budget becomes the same share of the nodes left (the
            rollout phase's ``INCUMBENT_SHARE``), the rounds share the one node budget, the
            shortening runs to completion (no share kept for it: it pops no node), OMPL
            checks end on ``OMPL_MAX_CHECKS`` (cap ``OMPL_TIMEOUT_NODES_S``), and the
            two-worker portfolio runs both members to their own budget and keeps the better
            plan, the first member's on a tie. The same case, params and seed give the same
            plan on any machine, loaded or not.
        max_actions: plans longer than this are not searched.
        margin: safety margin (m) of buffer placements and pushes.
        weights: heuristic weight of each round.
        pools: buffer poses per object in each round.
        grid_resolution: cell size (m) of the push C-space grids.
        yaw_bins: yaw slices of the push C-space grids.
        filter_resolution, filter_yaw_bins: cell size (m) and yaw slices of the coarser
            C-space grids that filter buffer poses of push-only objects by reachability
            (``None``: the fine grids); the fine grids still decide every executed push.
        guided: rounds of weight > 1 are steered by
            :meth:`AStarSearch.corridor_penalty` as well (weight-1 rounds never are).
        rollout_incumbent: on hard cases (``INCUMBENT_AFTER_EXPANSIONS``), runs of the
            targeted rollout policy may give a shorter incumbent
            (:meth:`AStarSearch.rollout_incumbent`).
        secondary: one of :data:`SECONDARY_OBJECTIVES`: what breaks ties after the action
            count ("cost": the paper's action cost; "robot_time": seconds of
            ``time_model``, pushes estimated by their straight line until their path is
            planned). A tie-break, not a second optimisation: the plan is optimal in
            actions as certified, and usually but not provably the cheapest of that length.
        time_model: the robot-time model of ``secondary="robot_time"`` (the
            configuration's ``robot_time``).
        prove: proof mode (``--prove``): the strengthened sound bound
            (:func:`planning.ordering_bound.ordering_lower_bound`) is computed, the rounds
            stop only when the plan meets it (not at the move-set bound), and the schedule
            goes on with weight-1 rounds over the dense move set (``DENSE_GOAL_SET``, pools
            ``PROVE_POOLS``) until the plan is proven, those rounds finish, or the budget
            ends.
    """

    seed: int = 0
    workers: int = 1
    budget_s: float = 30.0
    budget_nodes: int | None = None
    max_actions: int = 20
    margin: float = DEFAULT_MARGIN
    weights: tuple[float, ...] = (3.0, 2.0, 1.5, 1.0, 1.0, 1.0)
    pools: tuple[int, ...] = (2, 3, 3, 4, 5, 8)
    grid_resolution: float = 0.005
    yaw_bins: int = 36
    guided: bool = True
    filter_resolution: float | None = 0.01
    filter_yaw_bins: int = 24
    rollout_incumbent: bool = True
    secondary: str = "cost"
    time_model: RobotTimeModel = field(default_factory=RobotTimeModel)
    prove: bool = False


#: Secondary objectives (tie-breaks among nodes of equal priority and ``h``, and the
#: choice between portfolio plans of equal length): the paper's action cost, or robot
#: seconds of :class:`~planning.cost.RobotTimeModel`.
SECONDARY_OBJECTIVES = ("cost", "robot_time")


@dataclass(eq=False)
class _Node:
    state: np.ndarray
    g: int
    cost: float
    parent: "_Node | None" = None
    move: tuple[int, np.ndarray] | None = None
    action: Action | None = None


#: The kinds of :attr:`Certificate.result`, strongest first.
RESULTS = ("proven", "optimal_for_move_set", "gap", "unsolved")


@dataclass
class Certificate:
    """What the plan is known to be: the one certificate of A* (plan ``extra["certificate"]``).

    Two kinds of claim, kept apart. **Proven** is a claim about the problem: the plan's
    length equals a sound lower bound, so no valid plan of any kind is shorter.
    **Optimal for the move set** is a claim about our search: an admissible search over the
    stated move set (:attr:`move_set`: goal poses, buffer grid and pool, the lazy push
    checks' answers) finished, so no shorter plan exists *in that move set*.

    Attributes:
        actions: the plan's length.
        lower_bound: the case's sound lower bound of ``outputs.md``
            (:func:`planning.robust_dependency.robust_lower_bound`: objects off goal + MFVS
            of the tolerance-robust dependency graph); no valid solving plan is shorter.
        best_bound: the best sound lower bound found, at least ``lower_bound``: in proof
            mode the strengthened bound of :func:`planning.ordering_bound.ordering_lower_bound`
            when higher (``docs/lower-bound.md``), else ``lower_bound``.
        bound_argument: which argument gave ``best_bound`` ("robust_mfvs" or "ordering").
        moveset_bound: the heuristic at the start: a bound for plans of the 5-goal-pose
            move set only (not for every plan: see the module docstring); at least
            ``lower_bound``.
        proven_optimal: ``actions <= best_bound``: no plan of any kind is shorter.
        optimal_for_move_set: a weight-1 round finished, or ``actions`` is at most the
            move-set bound of a move set searched (:attr:`move_set` says which).
        result: one of :data:`RESULTS`: "proven" (``proven_optimal``), else
            "optimal_for_move_set", else "gap" (a solved plan with neither), else
            "unsolved".
        gap: ``actions - best_bound`` for a solved plan (0 when proven), else ``None``.
        move_set: the largest move set the plan is optimal for (``None`` when none):
            ``goal_poses`` per object, ``buffer_pool`` (buffer poses per object; "any" when
            the plan meets that goal-pose set's move-set bound, which no pool beats),
            ``buffer_grid_step_m``, ``push_checks``.
        prove: whether the plan came from proof mode.
        rounds: per round: weight, pool, goal poses, guided, complete, found, seconds.
        shortened_by: actions removed after the search by :func:`planning.plan_shortening.shorten`.
    """

    actions: int
    lower_bound: int
    moveset_bound: int
    proven_optimal: bool
    optimal_for_move_set: bool
    rounds: list = field(default_factory=list)
    shortened_by: int = 0
    best_bound: int | None = None
    bound_argument: str = "robust_mfvs"
    result: str = "unsolved"
    gap: int | None = None
    move_set: dict | None = None
    prove: bool = False

    def __post_init__(self):
        if self.best_bound is None:
            self.best_bound = self.lower_bound


def settle_certificate(cert: dict, solved: bool) -> dict:
    """``cert`` (a :class:`Certificate` as a dict) with ``result``, ``gap`` and the two
    claims made consistent with whether the plan is ``solved``: an unsolved plan claims
    nothing."""
    cert = dict(cert)
    if not solved:
        cert.update(proven_optimal=False, optimal_for_move_set=False, result="unsolved",
                    gap=None, move_set=None)
        return cert
    cert["proven_optimal"] = cert["actions"] <= cert["best_bound"]
    cert["gap"] = max(0, cert["actions"] - cert["best_bound"])
    cert["result"] = ("proven" if cert["proven_optimal"] else "optimal_for_move_set"
                      if cert["optimal_for_move_set"] else "gap")
    return cert


class AStarSearch:
    """One case's A* machinery: move generation, heuristic, lazy push checks."""

    def __init__(self, case: Case, params: AStarParams):
        if params.secondary not in SECONDARY_OBJECTIVES:
            raise BadInputError(f"unknown secondary objective {params.secondary!r} (known: "
                                f"{', '.join(SECONDARY_OBJECTIVES)})", field="--secondary")
        if params.budget_nodes is not None and params.budget_nodes <= 0:
            raise BadInputError(f"must be positive, got {params.budget_nodes}",
                                field="--budget-nodes")
        self.case = case
        self.params = params
        ompl_cap = OMPL_TIMEOUT_S if params.budget_nodes is None else OMPL_TIMEOUT_NODES_S
        push = PushMotion(case, margin=params.margin, seed=params.seed + 1,
                          ompl_timeout_s=ompl_cap, ompl_max_checks=OMPL_MAX_CHECKS,
                          grid_resolution=params.grid_resolution, yaw_bins=params.yaw_bins)
        self.checker = MoveChecker(case, margin=params.margin, push_motion=push)
        #: a coarser push C-space, only to filter buffer poses by reachability (cheap)
        self.filter_push = push if params.filter_resolution is None else PushMotion(
            case, margin=params.margin, seed=params.seed + 2, use_ompl=False,
            grid_resolution=params.filter_resolution, yaw_bins=params.filter_yaw_bins)
        self.goal_polys = np.asarray(case.footprints(case.goal), dtype=object)
        self._h_cache: dict[bytes, int] = {}
        self._adj_cache: dict[bytes, np.ndarray] = {}
        self._variant_cache: dict[tuple, np.ndarray] = {}
        self._succ_cache: dict[tuple, list] = {}
        #: the move set's goal-pose set (:meth:`use_goal_set`): ``AXIS_GOAL_SET`` or
        #: ``DENSE_GOAL_SET``
        self.goal_set: str = AXIS_GOAL_SET
        self._dense_offsets = _dense_offsets(case.tolerance.position, case.tolerance.angle)
        self._grid_cache: dict[int, np.ndarray] = {}
        self._candidate_cache: dict[tuple, tuple[np.ndarray, np.ndarray]] = {}
        self._relation_cache: dict[tuple, np.ndarray] = {}
        self._rollout_checker: MoveChecker | None = None
        #: the rollout phase, set by :meth:`plan` and run once by :meth:`round`
        self._rollout_hook = None
        self.expanded = 0
        #: node units spent (``AStarParams.budget_nodes``): nodes popped, rollout moves
        self.spent = 0

    # -- the budget's clock ----------------------------------------------------
    @property
    def by_nodes(self) -> bool:
        """Whether the budget is in node units (``params.budget_nodes``), not seconds."""
        return self.params.budget_nodes is not None

    def now(self) -> float:
        """The budget's clock: node units spent (:attr:`spent`) under a node budget, else
        ``time.monotonic()`` (s). Deadlines and shares are in its unit."""
        return float(self.spent) if self.by_nodes else time.monotonic()

    def budget_end(self, t0: float | None = None) -> float:
        """The deadline of the whole budget on :meth:`now`'s clock: ``budget_nodes`` node
        units, or ``budget_s`` seconds after ``t0`` (default: now)."""
        if self.by_nodes:
            return float(self.params.budget_nodes)
        return (time.monotonic() if t0 is None else t0) + self.params.budget_s

    # -- secondary objective ---------------------------------------------------
    def step_cost(self, action: Action) -> float:
        """The secondary objective of one action (paper cost, or robot seconds)."""
        return plan_secondary([action], self.case, self.params)

    def estimated_step_cost(self, state: np.ndarray, obj: int, pose: np.ndarray) -> float:
        """The secondary objective of moving ``obj`` to ``pose`` before its push path is
        planned (a push is estimated by its straight line)."""
        if self.params.secondary == "cost":
            return float(self.checker.cost_estimate(state, obj, pose[None])[0])
        if self.checker.uses_push(obj):
            return self.step_cost(Action.push(obj, np.stack([state[obj], pose])))
        return self.step_cost(Action.pick_place(obj, state[obj], pose))

    # -- keys and goal poses ---------------------------------------------------
    @staticmethod
    def key(state: np.ndarray) -> bytes:
        return np.round(state / STATE_KEY_STEP).astype(np.int64).tobytes()

    def goal_poses(self, state: np.ndarray, i: int) -> np.ndarray:
        """The goal poses of the move set (:attr:`goal_set`): by default the exact goal and
        four shifted by 0.8 of the tolerance along +-x, +-y; with ``DENSE_GOAL_SET`` the
        245 poses of a grid over the tolerance, nearest first. The heuristic tests the same
        set. A symmetric object's goal yaw is the equivalent one nearest its yaw."""
        poses = goal_variants(self.case.goal[i], self.case.tolerance.position,
                              self.case.objects[i].symmetry, float(state[i, 2]))
        if self.goal_set == DENSE_GOAL_SET:
            return poses[0] + self._dense_offsets
        return poses[list(AXIS_GOAL_VARIANT_ROWS)]

    def use_goal_set(self, goal_set: str) -> None:
        """Switch the move set's goal poses (``AXIS_GOAL_SET`` or ``DENSE_GOAL_SET``; the
        heuristic follows: its edges need every goal pose of the set to overlap); the caches
        that depend on them are cleared."""
        if goal_set == self.goal_set:
            return
        self.goal_set = goal_set
        for cache in (self._h_cache, self._adj_cache, self._variant_cache, self._succ_cache):
            cache.clear()

    def goal_move(self, state: np.ndarray, i: int) -> np.ndarray | None:
        """The goal pose ``i`` would move to: exact goal first, margin kept if possible."""
        poses = self.goal_poses(state, i)
        for margin in (None, 0.0):
            ok = np.flatnonzero(self.checker.free_mask(state, i, poses, margin=margin))
            if len(ok):
                return poses[ok[0]]
        return None

    # -- heuristic -------------------------------------------------------------
    def heuristic(self, state: np.ndarray, parent: np.ndarray | None = None,
                  moved: int | None = None) -> int:
        """Admissible lower bound on the actions left in this move set (module docstring).

        With the ``parent`` state and the ``moved`` object that leads from it to ``state``,
        the dependency graph is updated from the parent's (only the moved object's row and
        column change) instead of being rebuilt."""
        k = self.key(state)
        h = self._h_cache.get(k)
        if h is not None:
            return h
        case = self.case
        at = case.at_goal(state)
        adj = self._dependencies(state, at, parent, moved)
        self._adj_cache[k] = adj
        mfvs, _ = minimum_feedback_vertex_set_size(adj)
        cleared_at_goal = int(np.count_nonzero(adj.any(axis=0) & at))
        h = int(np.count_nonzero(~at)) + mfvs + 2 * cleared_at_goal
        self._h_cache[k] = h
        return h

    def _goal_variant_footprints(self, state: np.ndarray, i: int) -> np.ndarray:
        """Footprints of object ``i``'s goal poses (they depend on its yaw: symmetry)."""
        k = (i, round(float(state[i, 2]) / STATE_KEY_STEP))
        polys = self._variant_cache.get(k)
        if polys is None:
            polys = self.case.objects[i].footprints(self.goal_poses(state, i))
            self._variant_cache[k] = polys
        return polys

    def _dependencies(self, state: np.ndarray, at: np.ndarray, parent: np.ndarray | None,
                      moved: int | None) -> np.ndarray:
        """``(n, n)`` bool: ``adj[i, j]`` when every goal pose of off-goal ``i`` overlaps ``j``."""
        case = self.case
        base = None if parent is None else self._adj_cache.get(self.key(parent))
        if base is None:
            polys = np.asarray(case.footprints(state), dtype=object)
            adj = np.zeros((case.n, case.n), dtype=bool)
            rows = np.flatnonzero(~at)
        else:
            adj = base.copy()
            moved_poly = case.objects[moved].footprint(state[moved])
            for i in np.flatnonzero(~at):
                if i != moved:
                    adj[i, moved] = bool(overlaps_elementwise(
                        self._goal_variant_footprints(state, int(i)), moved_poly).all())
            adj[moved] = False
            rows = [moved] if not at[moved] else []
            polys = np.asarray(case.footprints(state), dtype=object) if len(rows) else None
        for i in rows:
            variants = self._goal_variant_footprints(state, int(i))
            hit = overlaps_elementwise(variants[:, None], polys[None, :]).all(axis=0)
            hit[i] = False
            adj[i] = hit
        return adj

    def corridor_penalty(self, state: np.ndarray) -> int:
        """Inadmissible guidance for first-plan rounds: 2 for every object at its goal that
        lies in the corridor (the convex hull of the current and goal footprints) of an
        off-goal push-only object, since it will probably have to leave and come back."""
        case = self.case
        at = case.at_goal(state)
        polys = np.asarray(case.footprints(state), dtype=object)
        in_corridor = np.zeros(case.n, dtype=bool)
        for i in np.flatnonzero(~at):
            if not self.checker.uses_push(int(i)):
                continue
            hull = shapely.convex_hull(shapely.union(polys[i], self.goal_polys[i]))
            hit = overlaps_elementwise(hull, polys)
            hit[i] = False
            in_corridor |= hit
        return 2 * int(np.count_nonzero(in_corridor & at))

    # -- move generation -------------------------------------------------------
    def _buffer_grid(self, obj: int) -> np.ndarray:
        """Grid positions ``(m, 2)`` over the workspace for object ``obj``."""
        g = self._grid_cache.get(obj)
        if g is None:
            x0, x1, y0, y1 = self.case.workspace.bounds
            xs = np.arange(x0 + BUFFER_GRID_STEP / 2, x1, BUFFER_GRID_STEP)
            ys = np.arange(y0 + BUFFER_GRID_STEP / 2, y1, BUFFER_GRID_STEP)
            gx, gy = np.meshgrid(xs, ys, indexing="ij")
            g = np.column_stack([gx.ravel(), gy.ravel()])
            self._grid_cache[obj] = g
        return g

    def buffer_moves(self, state: np.ndarray, j: int, pool: int, off: np.ndarray) -> list:
        """The ``pool`` best free buffer poses of ``j`` (module docstring's ranking).

        Buffer poses of push-only objects are filtered by the coarse optimistic C-space
        grid (:attr:`filter_push`), which keeps most unreachable buffers from failing one
        by one in lazy checks; the conservative grid is not used because its false
        negatives removed buffers that optimal plans need."""
        yaws = sorted({round(float(state[j, 2]), 6), round(float(self.case.goal[j, 2]), 6)})
        parts = []
        for yaw in yaws:
            cand, polys = self._buffer_candidates(j, yaw)
            ok = self._candidate_relation(("inside", j, yaw), lambda: inside_workspace(
                polys, self.case.workspace.bounds)
                & within_reach(cand, self.case.workspace.reach)).copy()
            for k in range(self.case.n):
                if k != j:
                    ok &= ~self._candidate_relation(
                        ("near", j, yaw, k, state[k].tobytes()), lambda k=k: shapely.dwithin(
                            polys, self.case.objects[k].footprint(state[k]),
                            self.params.margin))
            blocked = np.zeros(len(cand))
            corridor = np.zeros(len(cand))
            for i in np.flatnonzero(off):
                if i == j:
                    continue
                blocked += self._candidate_relation(
                    ("goal", j, yaw, int(i)),
                    lambda i=i: shapely.intersects(polys, self.goal_polys[i]))
                if self.case.objects[i].push_only:
                    blocked_hull = self._candidate_relation(
                        ("corridor", j, yaw, int(i), state[i].tobytes()),
                        lambda i=i: shapely.intersects(polys, shapely.convex_hull(
                            shapely.union(self.case.objects[i].footprint(state[i]),
                                          self.goal_polys[i]))))
                    corridor += blocked_hull
            parts.append((cand[ok], blocked[ok], corridor[ok]))
        poses = np.concatenate([p for p, _, _ in parts])
        blocked = np.concatenate([b for _, b, _ in parts])
        corridor = np.concatenate([c for _, _, c in parts])
        if len(poses) and self.checker.uses_push(j):
            reach = self.filter_push.reachable(state, j, poses, conservative=False)
            poses, blocked, corridor = poses[reach], blocked[reach], corridor[reach]
        if len(poses) == 0:
            return []
        travel = np.linalg.norm(poses[:, :2] - state[j, :2], axis=1)
        order = np.lexsort((travel, corridor, blocked))
        return [(j, poses[k]) for k in order[:pool]]

    def _candidate_relation(self, key: tuple, compute) -> np.ndarray:
        """A cached ``(m,)`` bool relation of a buffer candidate set with one static or
        posed shape (inside the workspace, within the margin of object ``k`` at its
        pose, overlapping a goal or a push corridor): ``key`` names it, ``compute()``
        evaluates it on a miss. States share most of their object poses, so most
        relations are hits."""
        hit = self._relation_cache.get(key)
        if hit is None:
            if len(self._relation_cache) >= RELATION_CACHE_SIZE:
                self._relation_cache.clear()
            hit = self._relation_cache[key] = np.asarray(compute(), dtype=bool)
        return hit

    def _buffer_candidates(self, j: int, yaw: float) -> tuple[np.ndarray, np.ndarray]:
        """The buffer grid's poses ``(m, 3)`` of object ``j`` at ``yaw`` and their
        footprints ``(m,)``, cached: they do not depend on the state."""
        key = (j, yaw)
        hit = self._candidate_cache.get(key)
        if hit is None:
            grid = self._buffer_grid(j)
            poses = np.column_stack([grid, np.full(len(grid), yaw)])
            hit = (poses, np.asarray(self.case.objects[j].footprints(poses), dtype=object))
            self._candidate_cache[key] = hit
        return hit

    def _corridor_blockers(self, state: np.ndarray, i: int, pose: np.ndarray) -> list[int]:
        """Objects in push-only object ``i``'s way to ``pose``: those that overlap the convex
        hull of its current and goal footprints (a cheap stand-in for removal tests)."""
        hull = shapely.convex_hull(shapely.union(self.case.objects[i].footprint(state[i]),
                                                 self.case.objects[i].footprint(pose)))
        polys = np.asarray(self.case.footprints(state), dtype=object)
        hit = shapely.intersects(polys, hull)
        hit[i] = False
        return [int(j) for j in np.flatnonzero(hit)]

    def successors(self, state: np.ndarray, pool: int) -> list[tuple[int, np.ndarray]]:
        """The move set at ``state``: goal moves, then buffer moves of objects in the way."""
        k = (self.key(state), pool)
        cached = self._succ_cache.get(k)
        if cached is not None:
            return cached
        case = self.case
        at = case.at_goal(state)
        off = ~at
        polys = np.asarray(case.footprints(state), dtype=object)
        moves, in_way = [], set()
        for i in np.flatnonzero(off):
            i = int(i)
            pose = self.goal_move(state, i)
            if self.checker.uses_push(i):
                # the corridor may be blocked even when the grid says yes (the lazy path
                # check can still fail), and it matters before the goal is free too, so
                # its blockers always get buffer moves
                in_way.update(self._corridor_blockers(
                    state, i, pose if pose is not None else case.goal[i]))
            if pose is not None:
                if self.checker.uses_push(i):
                    if self.checker.push.reachable(state, i, pose[None])[0]:
                        moves.append((i, pose))
                else:
                    moves.append((i, pose))
            on_goal = overlaps_elementwise(self.goal_polys[i], polys)
            on_goal[i] = False
            in_way.update(int(j) for j in np.flatnonzero(on_goal))
        for j in sorted(in_way):
            moves += self.buffer_moves(state, j, pool, off)
        self._succ_cache[k] = moves
        return moves

    # -- one round -------------------------------------------------------------
    def round(self, weight: float, pool: int, deadline: float,
              incumbent: int, guided: bool = False) -> tuple[_Node | None, bool]:
        """Weighted A*; returns the best goal node found (or None) and whether the
        round ran to completion (its open list emptied or its solution was popped).
        ``guided`` adds :meth:`corridor_penalty` to the priority (not to the pruning
        bound), for a first plan fast; such a round proves nothing."""
        case = self.case
        start = _Node(case.start.copy(), 0, 0.0)
        counter = itertools.count()
        h0 = self.heuristic(start.state)
        open_list = [(weight * h0, h0, 0.0, next(counter), start)]
        best_g = {self.key(start.state): 0}
        while open_list:
            if self.now() > deadline:
                return None, False
            if self._rollout_hook is not None and self.expanded >= INCUMBENT_AFTER_EXPANSIONS:
                hook, self._rollout_hook = self._rollout_hook, None
                supplied = hook(incumbent, deadline)
                if supplied < incumbent and weight > 1.0:
                    return None, False  # weighted rounds are for a first plan: hand over
                incumbent = min(incumbent, supplied)
            node = heapq.heappop(open_list)[-1]
            self.spent += 1
            if node.move is not None and node.action is None:
                obj, pose = node.move
                node.action = self.checker.make_action(node.parent.state, obj, pose)
                if node.action is None:
                    continue  # lazy push check failed
                node.cost = node.parent.cost + self.step_cost(node.action)
            if case.is_solved(node.state):
                return node, True
            self.expanded += 1
            if node.g + 1 > self.params.max_actions:
                continue
            for obj, pose in self.successors(node.state, pool):
                child_state = node.state.copy()
                child_state[obj] = pose
                ck = self.key(child_state)
                g = node.g + 1
                if best_g.get(ck, 1 << 30) <= g:
                    continue
                h = self.heuristic(child_state, node.state, obj)
                if g + h >= incumbent:
                    continue
                best_g[ck] = g
                est = self.estimated_step_cost(node.state, obj, pose)
                child = _Node(child_state, g, node.cost + est, node, (obj, pose))
                if not self.checker.uses_push(obj) and not self.checker.needs_stack_check(obj):
                    # (a pick near a tall object is made lazily: its wrist yaw is chosen)
                    child.action = Action.pick_place(obj, node.state[obj], pose)
                hp = h + (self.corridor_penalty(child_state) if guided else 0)
                heapq.heappush(open_list, (g + weight * hp, hp, child.cost, next(counter), child))
        return None, True

    def rollout_incumbent(self, deadline: float, incumbent: int,
                          enough: int = 0) -> list[Action] | None:
        """The shortest of up to ``INCUMBENT_ROLLOUTS`` runs of the targeted rollout policy
        (:mod:`planning.pmmr.targeted_rollout`) that beats ``incumbent`` actions and passes the
        validator, or ``None``; stops at ``deadline``, or as soon as a plan of at most
        ``enough`` actions (the lower bound the rounds stop at) validates. Seeded by
        ``params.seed``."""
        if self._rollout_checker is None:
            self._rollout_checker = targeted_checker(self.case, self.params.margin,
                                                     self.params.seed + 3)
        rng = np.random.default_rng(np.random.SeedSequence([self.params.seed, 11]))
        best = None
        for k in range(INCUMBENT_ROLLOUTS):
            if self.now() > deadline:
                break
            limit = min(incumbent, self.params.max_actions + 1) - 1
            if best is not None:
                limit = min(limit, len(best) - 1)
            moves = targeted_plan(self.case, self._rollout_checker, self.case.start, rng,
                                  limit, defer=bool(k % 2))
            self.spent += max(1, limit) if moves is None else len(moves)
            if moves is None:
                continue
            actions = self.checker.actions_for(self.case.start, moves)
            if actions is not None:
                report = validate_actions(self.case, actions)
                if report.valid and report.solved:
                    best = actions
                    if len(best) <= enough:
                        break  # no run can beat the bound the rounds would stop at
        return best

    def plan(self, weights, pools, deadline: float) -> tuple[list[Action], Certificate]:
        """Run the rounds until ``deadline`` (on :meth:`now`'s clock: ``time.monotonic()`` s,
        or node units under a node budget) less the share kept for shortening the plan
        found (:mod:`planning.plan_shortening`; none under a node budget, where the
        shortening runs to completion), then shorten it.

        On hard cases (once ``INCUMBENT_AFTER_EXPANSIONS`` expansions are spent without
        a plan at the bound, inside whichever round; easy cases never pay for it) the
        targeted rollout policy gets up to ``INCUMBENT_SHARE`` of the remaining budget
        for a shorter incumbent (:meth:`rollout_incumbent`), which prunes the rest.

        In proof mode (``params.prove``) the rounds stop only at the sound bound, a
        goal-pose set's rounds are skipped once the plan meets that set's move-set bound
        (no pool of it can beat that), weight-1 rounds over the dense goal-pose set
        (``DENSE_GOAL_SET``, pools ``PROVE_POOLS``) follow the schedule. After them, when the
        plan is above the robust bound, the strengthened bound
        (:func:`planning.ordering_bound.ordering_lower_bound`, up to the plan's length) gets
        what is left of the budget (``PROVE_BOUND_SHARE`` is kept for it; at least
        ``PROVE_BOUND_MIN_S``; under a node budget only its own effort cap)."""
        if self.by_nodes:
            final_deadline = float("inf")  # the shortening pops no node: it runs to the end
        else:
            final_deadline = deadline
            deadline -= SHORTEN_SHARE * max(0.0, deadline - time.monotonic())
        prove = self.params.prove
        bound = robust_lower_bound(self.case).actions
        best_bound, argument = bound, "robust_mfvs"
        if prove and not self.by_nodes:
            # the share kept for the strengthened bound, computed after the search when the
            # plan is not at the robust bound already
            deadline -= PROVE_BOUND_SHARE * max(0.0, deadline - time.monotonic())
        narrow = self.goal_set
        moveset_bound = self.heuristic(self.case.start)
        # Outside proof mode the rounds stop at the move-set bound: no round of any pool can
        # beat it (nor the sound bound, which is at most it); ``max`` keeps the rule sound
        # either way. In proof mode only a sound bound stops them.
        stop_at = best_bound if prove else max(best_bound, moveset_bound)
        schedule = [(w, p, narrow) for w, p in zip(weights, pools)]
        if prove:
            schedule += [(1.0, p, DENSE_GOAL_SET) for p in PROVE_POOLS]
        set_bounds = {narrow: moveset_bound}
        complete_sets: list[tuple[str, int]] = []
        best: _Node | None = None
        rollout_plan: list[Action] | None = None
        rounds = []

        def best_len() -> int | None:
            lengths = ([best.g] if best is not None else []) + (
                [len(rollout_plan)] if rollout_plan is not None else [])
            return min(lengths) if lengths else None

        def rollout_hook(incumbent: int, round_deadline: float) -> int:
            """Called once by :meth:`round` on a hard case: the rollout phase."""
            nonlocal rollout_plan
            t0, n0 = time.monotonic(), self.now()
            share = INCUMBENT_SHARE * max(0.0, round_deadline - n0)
            plan = self.rollout_incumbent(n0 + share, incumbent, stop_at)
            rounds.append({"rollouts": True, "found": None if plan is None else len(plan),
                           "seconds": round(time.monotonic() - t0, 3)})
            if plan is None:
                return incumbent
            rollout_plan = plan
            return len(plan)

        self._rollout_hook = rollout_hook if self.params.rollout_incumbent else None
        for weight, pool, rows in schedule:
            if self.now() > deadline:
                break
            if weight > 1.0 and rollout_plan is not None:
                continue  # the rollout phase supplied the first plan
            self.use_goal_set(rows)
            if rows not in set_bounds:
                set_bounds[rows] = self.heuristic(self.case.start)
            current = best_len()
            if prove and current is not None and current <= set_bounds[rows]:
                continue  # no round of this goal-pose set can beat the plan
            incumbent = current if current is not None else self.params.max_actions + 1
            guided = self.params.guided and weight > 1.0
            t0 = time.monotonic()
            found, complete = self.round(weight, pool, deadline, incumbent, guided)
            rounds.append({"weight": weight, "pool": pool, "goal_poses": rows,
                           "guided": guided, "complete": complete,
                           "found": None if found is None else found.g,
                           "seconds": round(time.monotonic() - t0, 3)})
            if found is not None and (best is None or found.g < best.g):
                best = found
            if complete and weight <= 1.0:
                complete_sets.append((rows, pool))
            current = best_len()
            if current is not None and current <= stop_at:
                break
        self.use_goal_set(narrow)
        actions = []
        n = best
        while n is not None and n.parent is not None:
            actions.append(n.action)
            n = n.parent
        actions.reverse()
        if rollout_plan is not None and (best is None or len(rollout_plan) < len(actions)):
            actions = rollout_plan
        shortened = 0
        found_any = best is not None or rollout_plan is not None
        if found_any and len(actions) > stop_at:
            shorter = shorten(self.case, self.checker, actions, final_deadline)
            if len(shorter) < len(actions) and validate_actions(self.case, shorter).valid:
                shortened = len(actions) - len(shorter)
                actions = shorter
        if prove and found_any and len(actions) > best_bound:
            limit = None if self.by_nodes else max(PROVE_BOUND_MIN_S,
                                                   final_deadline - time.monotonic())
            strong = ordering_lower_bound(self.case, time_limit_s=limit,
                                          stop_at=len(actions))
            rounds.append({"ordering_bound": strong.actions, "exact": strong.exact,
                           "seconds": round(strong.seconds, 3)})
            if strong.actions > best_bound:
                best_bound, argument = strong.actions, "ordering"
        move_sets = [self.move_set(rows, "any") for rows, b in set_bounds.items()
                     if found_any and len(actions) <= b]
        move_sets += [self.move_set(rows, pool) for rows, pool in complete_sets
                      if found_any and set_bounds[rows] < len(actions)]
        cert = Certificate(actions=len(actions), lower_bound=bound, moveset_bound=moveset_bound,
                           proven_optimal=found_any and len(actions) <= best_bound,
                           optimal_for_move_set=bool(move_sets),
                           rounds=rounds, shortened_by=shortened, best_bound=best_bound,
                           bound_argument=argument, move_set=move_sets[-1] if move_sets else None,
                           prove=prove)
        return actions, Certificate(**settle_certificate(asdict(cert), found_any))

    def move_set(self, goal_set: str, pool) -> dict:
        """The move set of a certificate's "optimal for the move set" claim: the goal-pose
        set (the first free pose of it, safety margin kept if possible, is the goal move;
        ``goal_poses`` counts its poses per object), ``pool`` buffer poses per object ("any":
        every pool), the buffer grid, and the lazy push checks whose answers it takes."""
        count = len(self._dense_offsets) if goal_set == DENSE_GOAL_SET else len(
            AXIS_GOAL_VARIANT_ROWS)
        return {"goal_set": goal_set, "goal_poses": count, "buffer_pool": pool,
                "buffer_grid_step_m": BUFFER_GRID_STEP,
                "push_checks": f"lazy (straight, rotate-translate, C-space grid, then OMPL "
                               f"within {OMPL_MAX_CHECKS} validity checks); a push not found "
                               f"counts as infeasible"}


def _dense_offsets(position: float, angle: float) -> np.ndarray:
    """``(245, 3)`` offsets ``[dx, dy, dyaw]`` (m, rad) of ``DENSE_GOAL_SET`` inside a goal
    tolerance of ``position`` m per axis and ``angle`` rad, nearest the exact goal first."""
    out = np.array([[fx * position, fy * position, fa * angle]
                    for fx in DENSE_POSITION_FRACTIONS for fy in DENSE_POSITION_FRACTIONS
                    for fa in DENSE_YAW_FRACTIONS])
    scale = np.array([max(position, 1e-9), max(position, 1e-9), max(angle, 1e-9)])
    order = np.argsort(np.abs(out / scale).sum(axis=1), kind="stable")
    return out[order]


def _member(case: Case, params: AStarParams, weights, pools, index: int, out) -> None:
    """Portfolio member ``index`` (in its own process): plan within its own budget (from
    its start) and put the result on ``out``."""
    search = AStarSearch(case, params)
    actions, cert = search.plan(weights, pools, search.budget_end())
    out.put(([(a.kind, a.obj, a.path) for a in actions], asdict(cert), search.expanded, index))


def plan_astar(case: Case, params: AStarParams = AStarParams(), progress=None) -> Plan:
    """Plan ``case`` with anytime A*; the plan's ``extra`` carries its certificate."""
    t0 = time.monotonic()
    if params.workers <= 1:
        search = AStarSearch(case, params)
        actions, cert = search.plan(params.weights, params.pools, search.budget_end(t0))
        results = [(actions, asdict(cert), search.expanded)]
    else:
        results = _portfolio(case, params)
    actions, cert, expanded = min(results, key=lambda r: (len(r[0]) == 0 and not
                                                          case.is_solved(case.start),
                                                          len(r[0]),
                                                          plan_secondary(r[0], case, params)))
    state = case.start.copy()
    for a in actions:
        state = a.apply(state)
    solved = case.is_solved(state)
    cert = settle_certificate(cert, solved)
    recorded = asdict(params)
    if params.secondary != "robot_time":
        recorded.pop("time_model")  # unused: keep the record short
    return Plan(case=case.name, planner="astar", params=recorded, actions=actions,
                solved=solved, plan_time_s=time.monotonic() - t0,
                max_step_time_s=time.monotonic() - t0,
                extra={"lower_bound": cert["lower_bound"], "best_bound": cert["best_bound"],
                       "proven": cert["proven_optimal"], "certificate": cert,
                       "expanded": expanded,
                       "secondary": {"objective": params.secondary,
                                     "value": plan_secondary(actions, case, params)}})


def plan_secondary(actions: list[Action], case: Case, params: AStarParams) -> float:
    """The secondary objective (``params.secondary``) of ``actions``: the sum of the
    paper's action costs, or the robot seconds of ``params.time_model``."""
    if params.secondary == "robot_time":
        return float(sum(params.time_model.action_time(a, case) for a in actions))
    return float(sum(action_cost(a) for a in actions))


def _portfolio(case: Case, params: AStarParams) -> list:
    ctx = worker_context()
    out = ctx.Queue()
    members = [(params, params.weights, params.pools),
               (replace(params, guided=False, seed=params.seed + PORTFOLIO_SEED_OFFSET),
                *PORTFOLIO_SCHEDULE)]
    procs = [ctx.Process(target=_member, args=(case, prm, w, p, index, out), daemon=True)
             for index, (prm, w, p) in enumerate(members)]
    for p in procs:
        p.start()
    by_nodes = params.budget_nodes is not None
    results = []
    try:
        while len(results) < len(procs):
            try:
                raw, cert, expanded, index = out.get(
                    timeout=PORTFOLIO_POLL_S if by_nodes else params.budget_s + 30.0)
            except queue_mod.Empty:
                if by_nodes and any(p.is_alive() for p in procs):
                    continue  # a node budget has no deadline: wait for both members
                break
            actions = [Action(kind, obj, path) for kind, obj, path in raw]
            results.append((actions, cert, expanded, index))
            if by_nodes:
                continue  # both members run to their own budget: no race decides
            stop = (cert["best_bound"] if params.prove
                    else max(cert["best_bound"], cert["moveset_bound"]))
            if actions and cert["actions"] <= stop:
                # each member's own stopping rule: no move set has a shorter plan (the
                # other member's rollouts or shortening might still find one, rarely); in
                # proof mode only a plan at the sound bound stops the other
                break
    finally:
        for p in procs:
            if p.is_alive():
                p.terminate()
            p.join(timeout=5)
    if by_nodes:
        results.sort(key=lambda r: r[3])  # members in order: a tie goes to the first
    return ([r[:3] for r in results]
            or [([], asdict(Certificate(0, 0, 0, False, False)), 0)])
