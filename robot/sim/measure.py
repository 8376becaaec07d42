"""Measure the simulator on cases: plan with a planner, execute every action, report.

Usage: ``python -m robot.sim.measure [CASE ...] [--planner astar] [--seed 0]`` where CASE
is a packaged case name (``demo``) or a case file. Prints one line per case: actions,
solved, largest landing error of the executed objects against their commanded poses
(mm, degrees), robot time (model s), physics time (s), wall time per action (s) and the
wall time of one 848x480 capture at the observe pose (s). Wall times depend on the machine.
"""
from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np

from planning.case_io import load_case, resolve_case
from planning.geometry import wrap_angle
from planning.planners import PlannerOptions, run_planner
from robot.errors import RobotFault
from robot.sim.backend import SimRobot


def measure_case(case, planner: str = "astar", seed: int = 0) -> dict:
    """Plan ``case`` and execute the plan in a fresh :class:`SimRobot`; a dict of numbers."""
    plan = run_planner(planner, case, PlannerOptions(seed=seed))
    out = {"case": case.name, "actions": len(plan.actions), "fault": None}
    with SimRobot(case, seed=seed) as robot:
        robot.capture()                      # move to the observe pose once
        t = time.perf_counter()
        robot.capture()
        out["capture_s"] = time.perf_counter() - t
        errs, walls = [(0.0, 0.0)], []
        for action in plan.actions:
            t = time.perf_counter()
            try:
                res = robot.execute(action)
            except RobotFault as fault:
                out["fault"] = f"{type(fault).__name__}: {fault}"
                break
            walls.append(time.perf_counter() - t)
            d = res.poses_after[action.obj] - action.to_pose
            errs.append((float(np.hypot(d[0], d[1])) * 1000.0,
                         abs(np.degrees(wrap_angle(d[2])))))
        errs = np.array(errs)
        out.update(solved=bool(case.is_solved(robot.true_poses())),
                   max_err_mm=float(errs[:, 0].max()), max_err_deg=float(errs[:, 1].max()),
                   robot_time_s=robot.total_robot_time_s, sim_time_s=robot.sim_time_s,
                   wall_per_action_s=float(np.mean(walls)) if walls else 0.0)
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m robot.sim.measure", description=__doc__.split("\n")[0])
    ap.add_argument("cases", nargs="*", default=["demo"])
    ap.add_argument("--planner", default="astar")
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args(argv)
    for name in args.cases:
        case = load_case(name) if Path(name).is_file() else resolve_case(name)
        r = measure_case(case, args.planner, args.seed)
        print(f"{r['case']}: {r['actions']} actions, solved {r['solved']}, landing max "
              f"{r['max_err_mm']:.2f} mm / {r['max_err_deg']:.3f} deg, robot {r['robot_time_s']:.2f} s, "
              f"physics {r['sim_time_s']:.2f} s, wall {r['wall_per_action_s']:.2f} s/action, "
              f"capture {r['capture_s']:.3f} s" + (f", FAULT {r['fault']}" if r["fault"] else ""))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
