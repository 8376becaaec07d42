"""The planner registry: one entry point for every planner, by name.

Each planner takes a :class:`~planning.case.Case` and :class:`PlannerOptions`
and returns a :class:`~planning.plan_io.Plan`. Planner modules are imported
lazily, so naming one planner never loads the others.
"""
from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from importlib import import_module
from typing import Any, Callable

from planning.case import Case
from planning.errors import BadInputError
from planning.arm.tool_stack import choose_wrist_yaw
from planning.moves import DEFAULT_MARGIN
from planning.plan_io import Plan
from planning.robust_dependency import robust_lower_bound
from planning.seal import default_seal_point


@dataclass(frozen=True)
class PlannerOptions:
    """Options common to every planner (planner-specific ones go in ``extra``).

    Attributes:
        seed: base seed of all randomness.
        workers: worker processes.
        budget_s: wall-clock budget in seconds (its meaning is the planner's: total for
            HBFS; per step for PMMR, "PMMR-X"), ``None`` for the planner's default.
        max_actions: a plan stops unsolved after this many actions; ``None`` (the
            default): derived from the case, :func:`default_max_actions`.
        margin: safety margin (m) of collision checks.
        extra: planner-specific settings, e.g. ``{"restarts": 8}`` (``PLANNER_OPTIONS``);
            each planner takes its own and ignores the others'.
    """

    seed: int = 0
    workers: int = 1
    budget_s: float | None = None
    max_actions: int | None = None
    margin: float = DEFAULT_MARGIN
    extra: dict[str, Any] = field(default_factory=dict)


#: The smallest derived action limit: the release's fixed cap, which every paper case's
#: plans fit (their sound bounds are at most 10 actions).
MIN_MAX_ACTIONS = 20
#: The derived limit is this many times the case's sound lower bound (when above
#: ``MIN_MAX_ACTIONS``): room for every move the bound counts plus one buffer detour each.
MAX_ACTIONS_PER_BOUND = 2


def default_max_actions(case: Case) -> int:
    """The action limit of ``case`` when none is set: ``max(MIN_MAX_ACTIONS,
    MAX_ACTIONS_PER_BOUND x`` the sound lower bound
    (:func:`planning.robust_dependency.robust_lower_bound`)``)``, in actions. 20 on the
    paper's cases (as the release); 50 on a hard 22-object case whose bound is 25."""
    return max(MIN_MAX_ACTIONS, MAX_ACTIONS_PER_BOUND * robust_lower_bound(case).actions)


def check_max_actions(limit: int, case: Case, field: str = "--max-actions",
                      source: str | None = None) -> None:
    """Refuse an action limit the user set that is below ``case``'s sound lower bound (no
    plan within it can solve the case): a :class:`BadInputError` naming ``field`` (the
    flag or the configuration field) and the bound."""
    bound = robust_lower_bound(case).actions
    if limit < bound:
        raise BadInputError(f"{limit} actions is below the sound lower bound of case "
                            f"{case.name}, {bound} actions: no plan within it solves the case "
                            f"(unset, the limit is max({MIN_MAX_ACTIONS}, "
                            f"{MAX_ACTIONS_PER_BOUND} x the bound) = "
                            f"{default_max_actions(case)})", source=source, field=field)


def with_max_actions(options: PlannerOptions, case: Case) -> PlannerOptions:
    """``options`` with an action limit: its own, or (``None``) :func:`default_max_actions`."""
    if options.max_actions is not None:
        return options
    return dataclasses.replace(options, max_actions=default_max_actions(case))


#: Planner-specific options (keys of ``PlannerOptions.extra``) each planner accepts.
PLANNER_OPTIONS: dict[str, set[str]] = {
    "hbfs": {"restarts", "step_budget_s", "published"},
    "astar": {"secondary", "time_model", "budget_nodes", "prove"},
    "pmmr": {"iterations", "depth", "base_reward", "c", "top_k", "rollouts_per_task",
             "reuse_subtree", "widen_k", "widen_alpha", "incumbent", "action_set",
             "follow_incumbent", "plan_limit", "anytime", "plan_wait"},
    "greedy": set(),
}

#: ``pmmr:paper``: the release's sampled action set and theta_sim-biased random rollouts,
#: the highest-Q child executed after a fixed step (no search past the budget), a new tree
#: each step, the release's first-play expansion rule, one rollout per selected leaf, and
#: the executed steps as the plan (no anytime plan).
PMMR_PAPER: dict[str, Any] = {"action_set": "paper", "follow_incumbent": False,
                              "anytime": False, "plan_wait": 1.0, "reuse_subtree": False,
                              "widen_k": 0.0, "rollouts_per_task": 1}

#: The variants of each planner (``PLANNER:VARIANT``; the first is the default) and the
#: options each sets. ``pmmr:paper`` is the paper's PMMR as the release runs it: its
#: sampled action set and random rollouts, the highest-Q child executed. ``hbfs:paper`` is
#: Alg. 1 as the paper publishes it (:mod:`planning.hbfs.paper`). ``greedy`` is the
#: release's greedy baseline, which has only that variant.
VARIANTS: dict[str, dict[str, dict[str, Any]]] = {
    "hbfs": {"ours": {}, "paper": {"published": True}},
    "astar": {"ours": {}},
    "pmmr": {"ours": {}, "paper": PMMR_PAPER},
    "greedy": {"release": {}},
}


def split_planner(spec: str) -> tuple[str, str]:
    """``"pmmr:paper"`` -> ``("pmmr", "paper")``; a bare name gets its default variant.
    Raises :class:`BadInputError` naming ``--planner`` for an unknown planner or variant."""
    name, _, variant = spec.strip().partition(":")
    if name not in PLANNERS:
        raise BadInputError(f"unknown planner {name!r} (known: {', '.join(sorted(PLANNERS))})",
                            field="--planner")
    known = VARIANTS[name]
    variant = variant or next(iter(known))
    if variant not in known:
        raise BadInputError(f"unknown variant {variant!r} of {name} (known: "
                            f"{', '.join(known)})", field="--planner")
    return name, variant


def variant_options(spec: str, options: PlannerOptions) -> tuple[str, PlannerOptions]:
    """The planner of ``spec`` (``PLANNER[:VARIANT]``) and ``options`` with its variant's
    settings; a setting the user gave that the variant contradicts is a BadInputError."""

    name, variant = split_planner(spec)
    fixed = VARIANTS[name][variant]
    for key, value in fixed.items():
        if key in options.extra and options.extra[key] != value:
            raise BadInputError(f"{name}:{variant} sets {key} to {value!r}",
                                field="--" + key.replace("_", "-"))
    if not fixed:
        return name, options
    return name, dataclasses.replace(options, extra={**options.extra, **fixed})


def _common(opts: PlannerOptions, planner: str) -> dict[str, Any]:
    kwargs: dict[str, Any] = dict(seed=opts.seed, workers=opts.workers,
                                  max_actions=opts.max_actions, margin=opts.margin)
    if opts.budget_s is not None:
        kwargs["budget_s"] = opts.budget_s
    kwargs.update({k: v for k, v in opts.extra.items() if k in PLANNER_OPTIONS[planner]})
    return kwargs


def _hbfs(case: Case, opts: PlannerOptions, progress) -> Plan:
    hbfs = import_module("planning.hbfs.search")
    return hbfs.plan_hbfs(case, hbfs.HBFSParams(**_common(opts, "hbfs")), progress=progress)


def _pmmr(case: Case, opts: PlannerOptions, progress) -> Plan:
    pmmr = import_module("planning.pmmr.search")
    return pmmr.plan_pmmr(case, pmmr.PMMRParams(**_common(opts, "pmmr")), progress=progress)


def _astar(case: Case, opts: PlannerOptions, progress) -> Plan:
    astar = import_module("planning.astar")
    kwargs = _common(opts, "astar")
    if kwargs.get("prove") and opts.budget_s is None:
        kwargs["budget_s"] = astar.PROVE_BUDGET_S  # proof mode's own default budget
    return astar.plan_astar(case, astar.AStarParams(**kwargs), progress=progress)


def _greedy(case: Case, opts: PlannerOptions, progress) -> Plan:
    greedy = import_module("planning.greedy")
    return greedy.plan_greedy(case, greedy.GreedyParams(**_common(opts, "greedy")),
                              progress=progress)


PLANNERS: dict[str, Callable[[Case, PlannerOptions, Any], Plan]] = {
    "hbfs": _hbfs,
    "pmmr": _pmmr,
    "astar": _astar,
    "greedy": _greedy,
}


def check_options(planners: list[str], extra: dict[str, Any]) -> None:
    """Reject a planner-specific option that none of ``planners`` (``PLANNER[:VARIANT]``)
    takes (names the option), and an unknown planner or variant."""
    planners = [split_planner(p)[0] for p in planners]
    for key in extra:
        if not any(key in PLANNER_OPTIONS[p] for p in planners):
            takers = sorted(p for p, keys in PLANNER_OPTIONS.items() if key in keys)
            raise BadInputError(f"option is for planner {', '.join(takers)}, not "
                                f"{', '.join(planners)}", field="--" + key.replace("_", "-"))


def _with_wrist_yaws(case: Case, actions: list) -> list:
    """``actions`` (from ``case.start``) each with a ``wrist_yaw``: its own, else the first
    candidate that clears the tool stack (an action none clears keeps the default's: the
    validator refuses it)."""
    state = case.start.copy()
    out = []
    for a in actions:
        if a.wrist_yaw is None:
            choice = choose_wrist_yaw(a, case, state)
            yaw = choice.yaw if choice.ok else None
            if yaw is not None:
                a = dataclasses.replace(a, wrist_yaw=yaw)
        out.append(a)
        state = a.apply(state)
    return out


def run_planner(name: str, case: Case, options: PlannerOptions, progress=None) -> Plan:
    """Plan ``case`` with planner ``name`` (``PLANNER[:VARIANT]``, e.g. ``pmmr:paper``);
    raises :class:`BadInputError` for an unknown planner or variant. A variant other than
    the default is recorded in the plan (``planner`` ``"pmmr:paper"``, ``params.variant``).
    An unset ``max_actions`` is the case's :func:`default_max_actions`. Every action of
    the plan carries its object's seal point (:func:`planning.seal.default_seal_point`)
    and its wrist yaw at the seal (``wrist_yaw``: the planner's choice where the tool stack
    came near a tall object, :class:`planning.moves.MoveChecker`; else the first one that
    clears, the default when it does, :func:`planning.arm.tool_stack.choose_wrist_yaw`)."""
    planner, options = variant_options(name, options)
    options = with_max_actions(options, case)
    _, variant = split_planner(name)
    plan = PLANNERS[planner](case, options, progress)
    # every action records where the cup holds its object (planning.seal)
    plan.actions = [a if a.seal_point is not None
                    else dataclasses.replace(a, seal_point=default_seal_point(case.objects[a.obj]))
                    for a in plan.actions]
    plan.actions = _with_wrist_yaws(case, plan.actions)
    if variant != next(iter(VARIANTS[planner])):
        plan.planner = f"{planner}:{variant}"
        plan.params = {**plan.params, "variant": variant}
    return plan
