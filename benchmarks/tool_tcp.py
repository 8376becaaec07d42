"""Robot time and reach under different configured TCPs (issue #25 item 2): the same
plans timed for each cup tip, and the tool-down reach at a few heights.

Usage::

    python benchmarks/tool_tcp.py [CASE ...]

Each case (default: the packaged ``demo``) is planned once with greedy (seed 0, the
default configuration); its actions are then timed by the robot-time model of each TCP
in ``TCPS`` (``RobotTimeModel.for_tool``: home and the joint-space transits solved for
that cup tip; the straight tool lines do not depend on it). The reach is
:func:`robot.reach.ik_radius_limit` (m from the base axis, the cup tip pointing down,
reachable at every yaw for a TCP off the flange axis or tilted). Deterministic.
"""
from __future__ import annotations

import argparse

from planning.arm.tool import Tool
from planning.case_io import resolve_case
from planning.cost import RobotTimeModel, summarise
from planning.planners import PlannerOptions, run_planner
from robot.reach import ik_radius_limit

#: ``(label, tool)`` the TCPs compared.
TCPS = (("0.10 m straight (default)", Tool()),
        ("0.13 m straight", Tool(tcp_xyz_m=(0.0, 0.0, 0.13))),
        ("0.10 m, 50 mm off axis", Tool(tcp_xyz_m=(0.05, 0.0, 0.10))),
        ("0.12 m, 40 mm off, 15 deg pitch", Tool(tcp_xyz_m=(0.04, 0.0, 0.12),
                                                 tcp_rpy_deg=(0.0, 15.0, 0.0))))
#: Cup-tip heights (m, base frame) of the reach table.
HEIGHTS = (0.0, 0.1, 0.3)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("cases", nargs="*", default=["demo"], help="cases (default: demo)")
    args = parser.parse_args()
    plans = []
    for name in args.cases:
        case = resolve_case(name)
        plan = run_planner("greedy", case, PlannerOptions(seed=0))
        plans.append((case, plan.actions))
    print("| TCP | " + " | ".join(f"{c.name} robot time (s)" for c, _ in plans)
          + " | " + " | ".join(f"reach at z {z:.1f} m (m)" for z in HEIGHTS) + " |")
    print("|---" * (1 + len(plans) + len(HEIGHTS)) + "|")
    for label, tool in TCPS:
        model = RobotTimeModel().for_tool(tool)
        times = [summarise(actions, case, model).robot_time_s for case, actions in plans]
        reach = [ik_radius_limit(z, tool.T_flange_tcp()) for z in HEIGHTS]
        print(f"| {label} | " + " | ".join(f"{t:.2f}" for t in times) + " | "
              + " | ".join(f"{r:.3f}" for r in reach) + " |")
    print("actions: " + ", ".join(f"{c.name} {len(a)}" for c, a in plans))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
