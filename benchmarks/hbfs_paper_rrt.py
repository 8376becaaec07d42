"""``hbfs:paper`` with the paper's push checks against ours, on the paper's cases.

The question it answers: how much of the distance between ``hbfs:paper`` and the paper's
HBFS row (54.5 %, 13.72 actions) comes from how a push is judged feasible? The paper's code
asks OMPL RRT-Connect per candidate push under a 0.1-0.3 s limit, and a time-out reads as
"infeasible"; ours asks the C-space grid, which has no such false negatives. Each case is
planned twice with the same seed and budget, ``push_check="grid"`` and ``"rrt"``
(:data:`planning.hbfs_paper.RRT_CHECK_TIMEOUT_S`); every plan is validated.

    python benchmarks/hbfs_paper_rrt.py ../shared/cases/paper --budget 30 --out bench-out/hbfs-paper-rrt.csv
"""
from __future__ import annotations

import argparse
import csv
import statistics
import sys
from pathlib import Path

from app.bench import collect_cases
from app.cell_check import checked_case
from app.config import AppConfig
from planning.hbfs import HBFSParams, plan_hbfs
from planning.lower_bound import action_lower_bound
from planning.validator import validate_actions


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("cases", nargs="+", help="case files or directories")
    ap.add_argument("--budget", type=float, default=30.0, help="HBFS budget per case (s)")
    ap.add_argument("--restarts", type=int, default=6)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--out", required=True, help="CSV, one row per case and push check")
    args = ap.parse_args(argv)
    config = AppConfig()
    cases = [checked_case(c, "sim", config) for c in collect_cases(args.cases)]
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    rows = []
    with out.open("w", newline="") as fh:
        writer = csv.DictWriter(fh, fieldnames=["case", "push_check", "solved", "actions",
                                                "lower_bound", "plan_time_s"])
        writer.writeheader()
        for case in cases:
            for check in ("grid", "rrt"):
                params = HBFSParams(seed=args.seed, budget_s=args.budget,
                                    restarts=args.restarts, published=True, push_check=check)
                plan = plan_hbfs(case, params)
                ok = plan.solved and validate_actions(case, plan.actions).valid
                row = {"case": case.name, "push_check": check, "solved": ok,
                       "actions": len(plan.actions),
                       "lower_bound": action_lower_bound(case).actions,
                       "plan_time_s": round(plan.plan_time_s, 3)}
                writer.writerow(row)
                fh.flush()
                rows.append(row)
                print(f"{case.name} {check}: {'solved' if ok else 'NOT solved'}, "
                      f"{row['actions']} actions, {row['plan_time_s']:.1f} s", file=sys.stderr)
    for check in ("grid", "rrt"):
        rs = [r for r in rows if r["push_check"] == check]
        ok = [r for r in rs if r["solved"]]
        acts = statistics.fmean(r["actions"] for r in ok) if ok else float("nan")
        print(f"{check}: {len(ok)}/{len(rs)} solved ({100.0 * len(ok) / len(rs):.1f} %), "
              f"{acts:.2f} actions (solved), plan time mean "
              f"{statistics.fmean(r['plan_time_s'] for r in rs):.1f} s")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
