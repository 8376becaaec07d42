"""The planner registry: one entry point for every planner, by name.

Each planner takes a :class:`~planning.case.Case` and :class:`PlannerOptions`
and returns a :class:`~planning.plan_io.Plan`. Planner modules are imported
lazily, so naming one planner never loads the others.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from importlib import import_module
from typing import Any, Callable

from planning.case import Case
from planning.errors import BadInputError
from planning.moves import DEFAULT_MARGIN
from planning.plan_io import Plan


@dataclass(frozen=True)
class PlannerOptions:
    """Options common to every planner (planner-specific ones go in ``extra``).

    Attributes:
        seed: base seed of all randomness.
        workers: worker processes.
        budget_s: wall-clock budget in seconds (its meaning is the planner's: total for
            HBFS; per step for PMMR), ``None`` for the planner's default.
        max_actions: a plan stops unsolved after this many actions.
        margin: safety margin (m) of collision checks.
        extra: planner-specific settings, e.g. ``{"restarts": 8}``.
    """

    seed: int = 0
    workers: int = 1
    budget_s: float | None = None
    max_actions: int = 20
    margin: float = DEFAULT_MARGIN
    extra: dict[str, Any] = field(default_factory=dict)


def _hbfs(case: Case, opts: PlannerOptions, progress) -> Plan:
    hbfs = import_module("planning.hbfs")
    kwargs = dict(seed=opts.seed, workers=opts.workers, max_actions=opts.max_actions,
                  margin=opts.margin)
    if opts.budget_s is not None:
        kwargs["budget_s"] = opts.budget_s
    known = {"restarts", "step_budget_s"}
    for key, value in opts.extra.items():
        if key not in known:
            raise BadInputError(f"unknown HBFS option (known: {', '.join(sorted(known))})",
                                field=key)
        kwargs[key] = value
    return hbfs.plan_hbfs(case, hbfs.HBFSParams(**kwargs), progress=progress)


PLANNERS: dict[str, Callable[[Case, PlannerOptions, Any], Plan]] = {
    "hbfs": _hbfs,
}


def run_planner(name: str, case: Case, options: PlannerOptions, progress=None) -> Plan:
    """Plan ``case`` with planner ``name``; raises :class:`BadInputError` for an unknown name."""
    if name not in PLANNERS:
        raise BadInputError(f"unknown planner {name!r} (known: {', '.join(sorted(PLANNERS))})",
                            field="--planner")
    return PLANNERS[name](case, options, progress)
