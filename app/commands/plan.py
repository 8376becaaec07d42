"""``remp-app plan CASE``: plan one case, print the plan, check it and optionally write its
``remp-plan/1`` JSON (``--json``) and a picture (``--out``).

Exit codes: 0 solved with a valid plan, 1 not solved or an invalid plan, 2 bad input.
With ``--prove`` (A*'s proof mode): 0 only when the valid plan is proven optimal (its
length equals a sound lower bound), 4 when it is solved and valid but not proven (optimal
for the move set, or a gap; the output says which and the gap), 1 and 2 as without it.
"""
from __future__ import annotations

import argparse
import sys

from rich.console import Console

from app.cell_check import checked_case
from app.commands.common_options import (CELL_HELP, add_json_option, add_out_option,
                                         add_planner_options, add_robot_option)
from app.options import check_action_limit, config_from, planner_options
from app.plan_report import print_plan
from planning.case_io import resolve_case
from planning.plan_io import write_plan
from planning.planners import run_planner
from planning.validator import validate_actions


def add_parser(subparsers) -> argparse.ArgumentParser:
    """Register ``plan`` on the CLI's subparsers."""
    p = subparsers.add_parser("plan", help="plan one case and print the plan")
    p.add_argument("case", help="case file (.yaml or the paper's .txt) or packaged name (demo)")
    add_planner_options(p)
    add_robot_option(p, CELL_HELP)
    add_json_option(p, "write the remp-plan/1 JSON here")
    add_out_option(p, "write a picture of the plan (PNG)")
    return p


def cmd_plan(args: argparse.Namespace) -> int:
    config = config_from(args)
    case = checked_case(resolve_case(args.case), args.robot, config, args.case)
    options = planner_options(args, config)
    check_action_limit(options, [case], args)  # a limit below the sound bound: exit 2
    console = Console(stderr=True)
    with console.status(f"planning {case.name} with {args.planner}..."):
        plan = run_planner(args.planner, case, options)
    print_plan(plan, case, config.robot_time, Console())
    cert = (plan.extra or {}).get("certificate")
    if cert is not None:
        Console().print(certificate_line(cert))
    report = validate_actions(case, plan.actions)
    if not report.valid:
        print(f"remp-app: error: planner produced an invalid plan: {report.errors[0]}",
              file=sys.stderr)
    if args.json_out:
        write_plan(plan, case, config.robot_time, args.json_out)
        console.print(f"wrote {args.json_out}")
    if args.out:
        from app.render import render_plan  # matplotlib: only when a picture is asked for
        render_plan(case, plan.actions, args.out)
        console.print(f"wrote {args.out}")
    if not (plan.solved and report.valid):
        return 1
    if getattr(args, "prove", False) and not (cert or {}).get("proven_optimal", False):
        return PROVE_NOT_PROVEN_EXIT
    return 0


#: ``plan --prove``'s exit code for a solved, valid plan that is not proven optimal.
PROVE_NOT_PROVEN_EXIT = 4


def certificate_line(cert: dict) -> str:
    """One line on what an A* plan is known to be (its :class:`planning.astar.Certificate`
    as a dict): proven (= a sound bound), optimal for a stated move set, or the gap."""
    n, b = cert["actions"], cert["best_bound"]
    which = "" if cert.get("bound_argument") in (None, "robust_mfvs") else " (ordering)"
    result = cert.get("result")
    if result == "proven":
        return f"proven optimal: {n} actions = the sound lower bound{which} {b}"
    if result == "unsolved":
        return f"no plan found; best sound lower bound{which} {b}"
    text = f"not proven: {n} actions, best sound lower bound{which} {b}, gap {n - b}"
    ms = cert.get("move_set")
    if result == "optimal_for_move_set" and ms:
        pool = ("any pool" if ms["buffer_pool"] == "any"
                else f"{ms['buffer_pool']} buffer poses per object")
        text += (f"; optimal for the move set ({ms['goal_poses']} goal poses per object, "
                 f"{ms.get('goal_set', 'axis')} set, "
                 f"{pool} on a {ms['buffer_grid_step_m'] * 1000:g} mm grid, the push checks' "
                 f"answers)")
    return text
