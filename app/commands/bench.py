"""``remp-app bench``: planners x cases x trials, validated, tabulated, summarised.

Writes into ``--out DIR`` (``outputs.md``): ``results.csv`` (one row per case,
planner and trial, appended and flushed row by row), ``plans/`` (one
``remp-plan/1`` file per row), ``summary.md`` (the paper's columns plus actions
over the lower bound), ``per_case.png`` (actions and robot time per case and
planner, like the paper's Fig. 3) and, for a budget sweep (``--budget 1,2,4,8``),
``budget_sweep.png`` (completion and actions against the budget, like its Fig. 5).
``--resume DIR`` goes on with a benchmark that was killed: the complete rows of its
``results.csv`` are kept (a row cut short by the kill is dropped), only the missing
(case, planner, trial) rows run, and the summary and plots cover all of them; a killed
benchmark loses at most the row in flight.
Every plan is replayed by :mod:`planning.validator`; an invalid plan counts as
unsolved and its first error goes in the ``error`` column (:mod:`app.bench.jobs`).
``--executor local`` (the default) plans the rows one after the other in this process;
``--executor ray [--ray-address auto|HOST:PORT]`` runs each as a Ray task
(:mod:`app.bench.ray_executor`): the same rows and files, the rows in the order they finish, the
summary and plots in the benchmark's order.
"""
from __future__ import annotations

import argparse
import traceback
from pathlib import Path

from rich.console import Console

from app.bench.executors import executor_from_args, run_jobs
from app.bench.jobs import Row, benchmark_jobs, collect_cases, row_key
from app.bench.report import plot_budget_sweep, plot_per_case, summary_markdown
from app.bench.results import read_finished_rows
from app.cell_check import checked_case
from app.commands.common_options import (add_executor_options, add_out_option, add_planner_options,
                                         add_trials_option)
from app.options import (budgets_by_planner, check_action_limit, check_positive, config_from,
                         planner_options)
from planning.planners import variant_options


def add_parser(subparsers) -> argparse.ArgumentParser:
    """Register ``bench`` on the CLI's subparsers."""
    p = subparsers.add_parser("bench", help="benchmark planners on cases; writes results.csv, "
                              "summary.md")
    p.add_argument("cases", nargs="+", help="case files or directories of .yaml/.txt cases")
    add_planner_options(p, multi=True)
    add_trials_option(p, "trials per case and planner (default 5)")
    out = p.add_mutually_exclusive_group(required=True)
    add_out_option(out, "output directory (a new benchmark)")
    out.add_argument("--resume", metavar="OUT_DIR",
                     help="go on with the benchmark in OUT_DIR (same cases and options): the "
                     "rows already in its results.csv are kept and not run again")
    add_executor_options(
        p, executor_help="local: one row after the other in this process (default); ray: one "
        "Ray task per row, each reserving --workers CPUs (the ray extra)",
        ray_address_help="with --executor ray: the cluster to join (auto: the one this "
        "machine belongs to, see `ray start`); default: a new local Ray instance")
    return p


def cmd_bench(args: argparse.Namespace) -> int:
    """Run ``bench``; returns the exit code (0: every plan valid, 1: some plan invalid)."""
    config = config_from(args)
    check_positive(args.trials, "--trials")
    ray_executor = executor_from_args(args)
    planners = [p.strip() for p in args.planner.split(",") if p.strip()]
    base = planner_options(args, config)  # validates planner names and their options
    for planner in planners:  # a variant's settings against the user's: exit 2, not rows
        variant_options(planner, base)
    # the simulated cell's reach: refused before planning, and buffers only where it reaches
    cases = [checked_case(c, "sim", config) for c in collect_cases(args.cases)]
    check_action_limit(base, cases, args)  # a limit below a case's sound bound: exit 2
    budgets = budgets_by_planner(args.budget, planners)
    resume = getattr(args, "resume", None)
    out = Path(resume if resume else args.out)
    rows: list[Row] = read_finished_rows(out / "results.csv") if resume else []
    done = {row_key(r.case, r.label, r.trial) for r in rows}
    plans_dir = out / "plans"
    command = "remp-app " + " ".join(getattr(args, "_argv", ["bench"]))
    console = Console(stderr=True)
    total = len(cases) * sum(len(b) for b in budgets.values()) * args.trials
    jobs = benchmark_jobs(cases, planners, budgets, args.trials, base, done)
    if resume:
        console.print(f"resuming {out}: {len(rows)} rows kept, {len(jobs)} to run")
    run_jobs(jobs, out, rows, config, ray_executor, console, total, base.workers)
    (out / "summary.md").write_text(summary_markdown(rows, command))
    try:
        plot_per_case(rows, out / "per_case.png")
        plot_budget_sweep(rows, out / "budget_sweep.png")
    except Exception:  # a plot failure must not lose the table
        traceback.print_exc()
    Console().print((out / "summary.md").read_text().split("\n\nPer case")[0])
    console.print(f"wrote {out / 'results.csv'}, {out / 'summary.md'}, {plans_dir}/")
    return 0 if all(r.valid for r in rows) else 1
