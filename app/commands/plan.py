"""``remp-app plan`` and ``remp-app validate``."""
from __future__ import annotations

import argparse
import sys

from rich.console import Console

from app.cell_check import checked_case
from app.options import config_from, planner_options
from app.plan_report import print_plan
from planning.case_io import resolve_case
from planning.plan_io import actions_from_dict, read_plan_document, write_plan
from planning.planners import run_planner
from planning.validator import validate_actions, validate_plan_document
from robot.reach import check_plan_reach


def cmd_plan(args: argparse.Namespace) -> int:
    config = config_from(args)
    case = checked_case(resolve_case(args.case), args.robot, config, args.case)
    options = planner_options(args, config)
    console = Console(stderr=True)
    with console.status(f"planning {case.name} with {args.planner}..."):
        plan = run_planner(args.planner, case, options)
    print_plan(plan, case, config.robot_time, Console())
    report = validate_actions(case, plan.actions)
    if not report.valid:
        print(f"remp-app: error: planner produced an invalid plan: {report.errors[0]}",
              file=sys.stderr)
    if args.json_out:
        write_plan(plan, case, config.robot_time, args.json_out)
        console.print(f"wrote {args.json_out}")
    if args.out:
        from app.render import render_plan
        render_plan(case, plan.actions, args.out)
        console.print(f"wrote {args.out}")
    return 0 if (plan.solved and report.valid) else 1


def cmd_validate(args: argparse.Namespace) -> int:
    config = config_from(args)
    case = checked_case(resolve_case(args.case), args.robot, config, args.case)
    doc = read_plan_document(args.plan)
    actions = actions_from_dict(doc, case, source=args.plan)
    check_plan_reach(case, actions, case.workspace.reach, source=args.plan)
    report = validate_plan_document(case, doc, actions)
    if report.valid:
        print(f"{args.plan}: valid, {len(actions)} actions, "
              f"{'solved' if report.solved else 'NOT solved'}")
        return 0 if report.solved else 1
    for err in report.errors:
        print(f"{args.plan}: {err}", file=sys.stderr)
    return 1
