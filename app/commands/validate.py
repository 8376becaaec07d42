"""``remp-app validate CASE PLAN``: replay a ``remp-plan/1`` plan on its case with the true
footprints (:func:`planning.validator.validate_plan_document`: the configured cup's seal
check and the tool stack with the cell's camera mount, :func:`app.cell_check.tool_stack_of`),
after checking that the arm reaches every pose of it.

Exit codes: 0 valid and solved, 1 invalid or not solved, 2 bad input.
"""
from __future__ import annotations

import argparse
import sys

from app.cell_check import checked_case, tool_stack_of
from app.commands.common_options import CELL_HELP, add_config_option, add_robot_option
from app.options import config_from
from planning.case_io import resolve_case
from planning.plan_io import actions_from_dict, read_plan_document
from planning.validator import validate_plan_document
from robot.reach import check_plan_reach


def add_parser(subparsers) -> argparse.ArgumentParser:
    """Register ``validate`` on the CLI's subparsers."""
    p = subparsers.add_parser("validate", help="replay a remp-plan/1 plan with true footprints")
    p.add_argument("case")
    p.add_argument("plan")
    add_robot_option(p, CELL_HELP)
    add_config_option(p)
    return p


def cmd_validate(args: argparse.Namespace) -> int:
    config = config_from(args)
    case = checked_case(resolve_case(args.case), args.robot, config, args.case)
    doc = read_plan_document(args.plan)
    actions = actions_from_dict(doc, case, source=args.plan)
    check_plan_reach(case, actions, case.workspace.reach, source=args.plan)
    report = validate_plan_document(case, doc, actions, seal=config.suction.seal_check(),
                                    stack=tool_stack_of(args.robot, config))
    if report.valid:
        print(f"{args.plan}: valid, {len(actions)} actions, "
              f"{'solved' if report.solved else 'NOT solved'}")
        return 0 if report.solved else 1
    for err in report.errors:
        print(f"{args.plan}: {err}", file=sys.stderr)
    return 1
