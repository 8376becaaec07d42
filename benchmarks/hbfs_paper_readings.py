"""``hbfs:paper`` under other readings of Alg. 1, side by side on the paper's cases.

The question it answers: which of the details Alg. 1 leaves open moves ``hbfs:paper``
towards the paper's HBFS row (54.5 %, 13.72 actions)? Each reading is a ``+``-joined set of
changes to the default (``base``) :class:`planning.hbfs.params.HBFSParams` of ``hbfs:paper``:

- ``rrt``: push feasibility first asks RRT-Connect under
  :data:`planning.hbfs.paper.RRT_CHECK_TIMEOUT_S`, as the paper's code does (a time-out
  reads as "infeasible"); ``push_check="rrt"``.
- ``step``: step 2's "towards their own goals" as the release greedy's rule (b), the
  blocker's line to its goal in 2 cm steps; ``towards="step"``.
- ``uniform``: step 3's "random valid action" to uniform poses only;
  ``random_poses="uniform"``.

Every case is planned once per reading, with the same seed and budget; every plan is
validated. One CSV row per case and reading, flushed as it goes; progress on stderr, a
summary per reading on stdout at the end.

    python benchmarks/hbfs_paper_readings.py ../shared/cases/paper --readings base,rrt --budget 30 --out bench-out/hbfs-paper-rrt.csv
"""
from __future__ import annotations

import argparse
import csv
import statistics
import sys
from pathlib import Path

from app.bench.jobs import collect_cases
from app.cell_check import checked_case
from app.config import AppConfig
from planning.hbfs.params import HBFSParams
from planning.hbfs.search import plan_hbfs
from planning.lower_bound import action_lower_bound
from planning.validator import validate_actions

#: The changes a reading may join with ``+``, as :class:`HBFSParams` fields.
CHANGES = {"rrt": {"push_check": "rrt"},
           "step": {"towards": "step"},
           "uniform": {"random_poses": "uniform"}}


def reading_params(reading: str) -> dict:
    """The :class:`HBFSParams` fields of ``reading`` (``base`` or ``+``-joined
    :data:`CHANGES`); ``ValueError`` names an unknown change."""
    fields: dict = {}
    for change in reading.split("+"):
        if change == "base":
            continue
        if change not in CHANGES:
            raise ValueError(f"--readings: unknown change {change!r} in {reading!r} "
                             f"(known: base, {', '.join(CHANGES)})")
        fields.update(CHANGES[change])
    return fields


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("cases", nargs="+", help="case files or directories")
    ap.add_argument("--readings", default="base,rrt,step,uniform,step+uniform",
                    help="comma-separated readings (default: %(default)s)")
    ap.add_argument("--budget", type=float, default=30.0, help="HBFS budget per case (s)")
    ap.add_argument("--restarts", type=int, default=6)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--out", required=True, help="CSV, one row per case and reading")
    args = ap.parse_args(argv)
    readings = [r.strip() for r in args.readings.split(",") if r.strip()]
    try:
        fields = {r: reading_params(r) for r in readings}
    except ValueError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    config = AppConfig()
    cases = [checked_case(c, "sim", config) for c in collect_cases(args.cases)]
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    rows = []
    with out.open("w", newline="") as fh:
        writer = csv.DictWriter(fh, fieldnames=["case", "reading", "solved", "actions",
                                                "lower_bound", "plan_time_s"])
        writer.writeheader()
        for case in cases:
            bound = action_lower_bound(case).actions
            for reading in readings:
                params = HBFSParams(seed=args.seed, budget_s=args.budget,
                                    restarts=args.restarts, published=True, **fields[reading])
                plan = plan_hbfs(case, params)
                ok = plan.solved and validate_actions(case, plan.actions).valid
                row = {"case": case.name, "reading": reading, "solved": ok,
                       "actions": len(plan.actions), "lower_bound": bound,
                       "plan_time_s": round(plan.plan_time_s, 3)}
                writer.writerow(row)
                fh.flush()
                rows.append(row)
                print(f"{case.name} {reading}: {'solved' if ok else 'NOT solved'}, "
                      f"{row['actions']} actions, {row['plan_time_s']:.1f} s", file=sys.stderr)
    for reading in readings:
        rs = [r for r in rows if r["reading"] == reading]
        ok = [r for r in rs if r["solved"]]
        acts = statistics.fmean(r["actions"] for r in ok) if ok else float("nan")
        print(f"{reading}: {len(ok)}/{len(rs)} solved ({100.0 * len(ok) / len(rs):.1f} %), "
              f"{acts:.2f} actions (solved), plan time mean "
              f"{statistics.fmean(r['plan_time_s'] for r in rs):.1f} s")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
