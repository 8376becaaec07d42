"""How many of the planners' programs the default safety envelope refuses, and why.

Usage::

    python benchmarks/envelope_refusals.py --objects 6 --count 60

Generates ``count`` cases of ``objects`` objects (seeds 0..count-1, the paper's
workspace), plans each with A\\* (one worker, 10 s), turns every action into the URScript
program the UR5e driver would send (from home, :func:`robot.ur.script.action_program`) and
checks it against the default :class:`robot.ur.envelope.SafetyEnvelope`. Prints the
number refused and the limits they hit. No controller is involved.
"""
from __future__ import annotations

import argparse
from collections import Counter

from planning.arm.mounts import T_flange_tool
from planning.arm.phases import plan_action
from planning.cost import RobotTimeModel
from planning.generator.random_cases import generate_case
from planning.planners import PlannerOptions, run_planner
from robot.errors import RobotFault
from robot.ur.envelope import SafetyEnvelope, check_program
from robot.ur.script import action_program


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--objects", type=int, default=6)
    parser.add_argument("--count", type=int, default=60)
    args = parser.parse_args()
    model, envelope = RobotTimeModel(), SafetyEnvelope()
    total, reasons = 0, Counter()
    for seed in range(args.count):
        case = generate_case(args.objects, seed)
        plan = run_planner("astar", case, PlannerOptions(seed=0, workers=1, budget_s=10.0))
        q_home = model.home_joints_for(case.workspace)
        for action in plan.actions:
            total += 1
            try:
                text = action_program("remp_action", plan_action(action, case, model),
                                      T_flange_tool(), q_start=q_home)
                check_program(text, envelope, q_home, model.table_z)
            except RobotFault as fault:
                what = str(fault).split(": ", 1)[-1]
                reasons[" ".join(what.split()[:2])] += 1
                print(f"{case.name}: {action.kind} of {case.objects[action.obj].name}: {what}")
    refused = sum(reasons.values())
    print(f"{args.objects} objects, {args.count} cases: {refused} of {total} programs refused"
          + (f" ({', '.join(f'{k}: {v}' for k, v in reasons.items())})" if refused else ""))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
