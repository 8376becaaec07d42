"""``remp-app reproduce table1|table2|fig5|all``: run the paper's protocol
(:mod:`app.bench.reproduce`) and put its tables beside ours.

Exit codes: 0 every plan of the target valid, 1 some plan invalid, 2 bad input.
"""
from __future__ import annotations

import argparse
import math
from pathlib import Path

from rich.console import Console

from app.bench.executors import executor_from_args
from app.bench.jobs import collect_cases
from app.bench.paper_results import load_paper_results
from app.bench.reproduce import (DEFAULT_CASES, paper_cases_dir, release_config, run_target,
                                 target_rows)
from app.cell_check import checked_case
from app.commands.common_options import (add_config_option, add_executor_options, add_out_option,
                                         add_seed_option, add_trials_option, add_workers_option)
from app.options import check_action_limit, check_positive, config_from
from planning.errors import BadInputError
from planning.planners import PlannerOptions


def add_parser(subparsers) -> argparse.ArgumentParser:
    """Register ``reproduce`` on the CLI's subparsers."""
    p = subparsers.add_parser("reproduce", help="run the paper's protocol and put its tables "
                              "beside ours (table1.md, table2.md, fig5.md, fig5.png)")
    p.add_argument("target", choices=("table1", "table2", "fig5", "all"),
                   help="the paper's Table I, Table II, Fig. 5, or all of them")
    add_trials_option(p, "trials per case and row (default 5)")
    p.add_argument("--budget-scale", type=float, default=1.0, metavar="S",
                   help="multiply the paper's budgets (PMMR seconds per step, HBFS total; "
                   "set on 10 cores) by S (default 1)")
    add_workers_option(p, "worker processes of each row's planner (default 1)")
    add_seed_option(p, "base seed; trial t uses seed + t")
    p.add_argument("--cases", default=None, metavar="DIR",
                   help="the paper's cases (default: $REMP_PAPER_CASES, else "
                   f"{DEFAULT_CASES})")
    add_executor_options(
        p, executor_help="local (default): rows one after the other; ray: one Ray task per row",
        ray_address_help="with --executor ray: the cluster to join (default: a local one)")
    add_config_option(p)
    add_out_option(p, "output directory; an existing one from the same protocol goes on",
                   required=True, metavar="DIR")
    return p


def cmd_reproduce(args: argparse.Namespace) -> int:
    """Run ``reproduce``; returns the exit code (0: every plan valid, 1: some invalid)."""
    config = release_config(config_from(args))  # the release's 20-step cap when unset
    check_positive(args.trials, "--trials")
    check_positive(args.workers, "--workers")
    if not math.isfinite(args.budget_scale):
        raise BadInputError(f"must be a finite number, got {args.budget_scale}",
                            field="--budget-scale")
    check_positive(args.budget_scale, "--budget-scale")
    ray_executor = executor_from_args(args)
    paper = load_paper_results()
    rows = target_rows(paper, args.target)
    base = PlannerOptions(seed=args.seed, workers=args.workers,
                          max_actions=config.planning.max_actions, margin=config.planning.margin)
    cases_dir = paper_cases_dir(args.cases)
    cases = [checked_case(c, "sim", config) for c in collect_cases([str(cases_dir)])]
    check_action_limit(base, cases, args)  # planning.max_actions below a case's bound: exit 2
    mine = run_target(args.target, rows, paper, cases, cases_dir, base=base, config=config,
                      budget_scale=args.budget_scale, trials=args.trials, out=Path(args.out),
                      ray_executor=ray_executor, console=Console(stderr=True),
                      command="remp-app " + " ".join(getattr(args, "_argv", ["reproduce"])))
    return 0 if all(r.valid for r in mine) else 1
