"""Human-readable rendering of a plan as a terminal table."""
from __future__ import annotations

import numpy as np
from rich import box
from rich.console import Console
from rich.table import Table

from planning.case import PICK_PLACE, Case
from planning.cost import RobotTimeModel, action_cost
from planning.plan_io import Plan


def _pose(p) -> str:
    """``x y yaw`` in metres and degrees, compact enough for an 80-column terminal."""
    return f"{p[0]:+.3f} {p[1]:+.3f} {np.degrees(p[2]):+4.0f}°"


def plan_table(plan: Plan, case: Case, model: RobotTimeModel) -> Table:
    """A rich table: one row per action, then totals in the caption."""
    table = Table(title=f"{plan.planner} plan for {case.name} ({case.n} objects)",
                  box=box.SIMPLE_HEAD, pad_edge=False, padding=(0, 1), collapse_padding=True)
    for col in ("#", "prim", "object", "from x y yaw", "to x y yaw", "pts", "cost", "sec"):
        table.add_column(col, justify="right" if col in ("#", "cost", "sec", "pts")
                         else "left", no_wrap=True)
    total_cost = total_time = 0.0
    for k, a in enumerate(plan.actions, 1):
        cost, t = action_cost(a), model.action_time(a, case)
        total_cost += cost
        total_time += t
        table.add_row(str(k), "pick" if a.kind == PICK_PLACE else "push",
                      case.objects[a.obj].name, _pose(a.from_pose), _pose(a.to_pose),
                      str(len(a.path)), f"{cost:.3f}", f"{t:.1f}")
    lb = plan.extra.get("lower_bound")
    table.caption = (f"{'SOLVED' if plan.solved else 'NOT SOLVED'}: {len(plan.actions)} actions"
                     + (f" (lower bound {lb})" if lb is not None else "")
                     + f", cost {total_cost:.3f}, robot time {total_time:.1f} s, "
                     f"planning {plan.plan_time_s:.2f} s\n(m, degrees; pts: path waypoints; sec: robot time)")
    return table


def print_plan(plan: Plan, case: Case, model: RobotTimeModel, console: Console | None = None):
    (console or Console()).print(plan_table(plan, case, model))
