"""Every plan the test suite makes, checked against the sound lower bound.

:func:`install_bound_check` (called by ``conftest.py`` before any test module is imported)
wraps the entry point of every planner, so each plan made in the test process, whether a
test calls the planner itself or goes through ``planning.planners`` (``plan``, ``bench``,
``reproduce``, ``run``), passes :func:`check_plan_against_bound`: a solved plan is never
shorter than :func:`planning.robust_dependency.robust_lower_bound` of its case, nor than
the ``extra["best_bound"]`` it reports (A*'s proof mode: the ordering bound of
``planning/ordering_bound.py``), and a plan that reports ``extra["lower_bound"]`` reports
that bound. A plan that broke the rule fails the test that made it.
"""
from __future__ import annotations

import functools
from importlib import import_module

#: The planners' entry points (module, function) that the bound check wraps.
PLANNER_ENTRY_POINTS = (("planning.astar", "plan_astar"), ("planning.hbfs.search", "plan_hbfs"),
                        ("planning.pmmr.search", "plan_pmmr"), ("planning.greedy", "plan_greedy"))
#: How many plans the check has seen, and how many of them were solved (``plans_checked``).
BOUND_CHECKS: dict[str, int] = {"plans": 0, "solved": 0}


def check_plan_against_bound(case, plan) -> None:
    """The sound lower bound of ``case`` (``planning.robust_dependency``) is never above the
    length of a solved plan, and a plan that reports ``extra["lower_bound"]`` reports that
    bound. Raises AssertionError naming the case, the planner and both numbers."""
    from planning.robust_dependency import robust_lower_bound
    from planning.validator import validate_actions

    BOUND_CHECKS["plans"] += 1
    bound = robust_lower_bound(case).actions
    reported = (plan.extra or {}).get("lower_bound")
    assert reported is None or reported == bound, (
        f"{plan.planner} on {case.name}: the plan reports lower_bound {reported}, the sound "
        f"bound is {bound}")
    if not plan.solved:
        return
    BOUND_CHECKS["solved"] += 1
    best = (plan.extra or {}).get("best_bound")
    if best is not None and len(plan.actions) < best:
        report = validate_actions(case, plan.actions)
        assert not (report.valid and report.solved), (
            f"{plan.planner} on {case.name}: a valid solving plan of {len(plan.actions)} "
            f"actions beats the best bound {best} it reports: that bound is not one")
    if len(plan.actions) < bound:
        report = validate_actions(case, plan.actions)
        assert not (report.valid and report.solved), (
            f"{plan.planner} on {case.name}: a valid solving plan of {len(plan.actions)} "
            f"actions beats the lower bound {bound}: the bound is not one")
        raise AssertionError(f"{plan.planner} on {case.name}: a solved plan of "
                             f"{len(plan.actions)} actions below the bound {bound} does not "
                             f"validate: {report.errors[:1]}")


def _bound_checked(planner):
    @functools.wraps(planner)
    def planner_with_bound_check(case, *args, **kwargs):
        plan = planner(case, *args, **kwargs)
        check_plan_against_bound(case, plan)
        return plan

    planner_with_bound_check.bound_checked = True
    return planner_with_bound_check


def install_bound_check() -> None:
    """Wrap every planner's entry point before any test module imports it, so that every
    plan a test makes in this process, directly or through ``planning.planners`` (plan,
    bench, reproduce, run), passes :func:`check_plan_against_bound`. Plans made in other
    processes (the Ray tests' workers, ``remp-app`` subprocesses) are not seen."""
    for module_name, name in PLANNER_ENTRY_POINTS:
        module = import_module(module_name)
        planner = getattr(module, name)
        if not getattr(planner, "bound_checked", False):
            setattr(module, name, _bound_checked(planner))

