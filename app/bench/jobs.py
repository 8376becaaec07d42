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
unsolved and its first error goes in the ``error`` column.
``--executor local`` (the default) plans the rows one after the other in this process;
``--executor ray [--ray-address auto|HOST:PORT]`` runs each as a Ray task
(:mod:`app.bench.ray_executor`): the same rows and files, the rows in the order they finish, the
summary and plots in the benchmark's order.
"""
from __future__ import annotations

import argparse
import contextlib
import csv
import json
import os
import statistics
import traceback
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from rich.console import Console
from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn

from app.config import AppConfig
from app.cell_check import checked_case
from app.options import budgets_by_planner, check_positive, config_from, planner_options
from planning.case import Case
from planning.case_io import load_case, resolve_case
from planning.cost import summarise
from planning.errors import BadInputError
from planning.lower_bound import action_lower_bound
from planning.plan_io import plan_to_dict, write_plan_document
from planning.planners import PlannerOptions, run_planner, variant_options
from planning.validator import validate_actions

COLUMNS = ["case", "n_objects", "planner", "params", "trial", "seed", "solved", "actions",
           "lower_bound", "cost", "robot_time_s", "plan_time_s", "max_step_time_s", "error",
           "valid", "budget_s", "label"]
CASE_SUFFIXES = (".yaml", ".yml", ".txt")


def collect_cases(specs: list[str]) -> list[Case]:
    """Load every case named by files, directories (their .yaml/.yml/.txt) or packaged names."""
    cases = []
    for spec in specs:
        path = Path(spec)
        if path.is_dir():
            files = sorted(p for p in path.iterdir() if p.suffix in CASE_SUFFIXES)
            if not files:
                raise BadInputError("directory holds no .yaml or .txt cases", source=spec)
            cases += [load_case(p) for p in files]
        else:
            cases.append(resolve_case(spec))
    names = [c.name for c in cases]
    dupes = sorted({n for n in names if names.count(n) > 1})
    if dupes:
        raise BadInputError(f"case name(s) given twice: {', '.join(dupes)}", field="cases")
    return cases


@dataclass
class Row:
    """One benchmark row (see ``COLUMNS``)."""

    case: str
    n_objects: int
    planner: str
    params: str
    trial: int
    seed: int
    solved: bool
    actions: int
    lower_bound: int
    cost: float
    robot_time_s: float
    plan_time_s: float
    max_step_time_s: float
    error: str
    valid: bool
    budget_s: float | None = None
    label: str = ""

    def as_csv(self) -> dict:
        d = dict(self.__dict__)
        for k in ("cost", "robot_time_s", "plan_time_s", "max_step_time_s"):
            d[k] = f"{d[k]:.4f}"
        d["budget_s"] = "" if self.budget_s is None else f"{self.budget_s:g}"
        return d


#: How a results.csv cell turns back into a :class:`Row` field.
_PARSE = {"n_objects": int, "trial": int, "seed": int, "actions": int, "lower_bound": int,
          "cost": float, "robot_time_s": float, "plan_time_s": float, "max_step_time_s": float,
          "solved": lambda v: v == "True", "valid": lambda v: v == "True",
          "budget_s": lambda v: None if v == "" else float(v)}


def row_key(case: str, label: str, trial: int) -> tuple[str, str, int]:
    """What identifies a row of one benchmark: the case, the planner label, the trial."""
    return (case, label, int(trial))


def read_finished_rows(path: Path) -> list[Row]:
    """The complete rows of an existing ``results.csv`` (``--resume``).

    A row cut short by a kill (too few cells, a cell that does not parse) ends the read:
    it and anything after it count as not run. Raises :class:`BadInputError` naming the
    file when it is missing or its header is not this version's ``COLUMNS``."""
    if not path.is_file():
        raise BadInputError("no results.csv to resume from", source=str(path.parent),
                            field="--resume")
    rows: list[Row] = []
    with path.open(newline="") as fh:
        reader = csv.reader(fh)
        header = next(reader, None)
        if header != COLUMNS:
            raise BadInputError(f"header {header} is not this version's {COLUMNS}",
                                source=str(path), field="header")
        for cells in reader:
            if len(cells) != len(COLUMNS):
                break
            raw = dict(zip(COLUMNS, cells))
            try:
                rows.append(Row(**{k: _PARSE.get(k, str)(v) for k, v in raw.items()}))
            except ValueError:
                break
    return rows


def _start_results(path: Path, rows: list[Row]) -> None:
    """Write the header and the kept ``rows`` to ``path`` atomically (a temporary file
    renamed over it): a kill while resuming loses nothing already finished, and a row
    cut short by an earlier kill is dropped."""
    tmp = path.with_name(path.name + ".tmp")
    with open(tmp, "w", newline="") as fh:
        writer = csv.DictWriter(fh, fieldnames=COLUMNS)
        writer.writeheader()
        for row in rows:
            writer.writerow(row.as_csv())
        fh.flush()
        os.fsync(fh.fileno())
    os.replace(tmp, path)


def planner_label(planner: str, budget: float | None, sweep: bool) -> str:
    """``pmmr-4`` for a budget sweep ("PMMR-X"), else the planner's name."""
    return f"{planner}-{budget:g}" if sweep and budget is not None else planner


@dataclass(frozen=True)
class Job:
    """One (case, planner, budget, trial) of a benchmark: what one row of results.csv
    records. ``index`` is its place in the benchmark's order (case, planner, budget,
    trial), the order of the summary whatever order the rows finish in."""

    index: int
    case: Case
    planner: str
    label: str
    trial: int
    options: PlannerOptions


def benchmark_jobs(cases: list[Case], planners: list[str],
                   budgets: list[float | None] | dict[str, list[float | None]],
                   trials: int, base: PlannerOptions,
                   done: set[tuple[str, str, int]] = frozenset()) -> list[Job]:
    """The jobs of a benchmark in its order, less those whose ``row_key`` is in ``done``
    (``--resume``); trial ``t`` plans with seed ``base.seed + t``. ``budgets`` is one
    list for every planner or a list per planner (``budgets_by_planner``); a planner
    with several budgets is a sweep, its rows labelled ``PLANNER-BUDGET``."""
    if not isinstance(budgets, dict):
        budgets = {p: budgets for p in planners}
    jobs = []
    index = 0
    for case in cases:
        for planner in planners:
            sweep = len(budgets[planner]) > 1
            for budget in budgets[planner]:
                for trial in range(trials):
                    label = planner_label(planner, budget, sweep)
                    if row_key(case.name, label, trial) not in done:
                        options = PlannerOptions(**{**base.__dict__, "seed": base.seed + trial,
                                                    "budget_s": budget})
                        jobs.append(Job(index, case, planner, label, trial, options))
                    index += 1
    return jobs


def plan_path(plans_dir: Path, case: str, label: str, trial: int) -> Path:
    """Where the plan of a row goes: ``plans/CASE__LABEL__tTRIAL.json`` (a variant's
    ``:`` written ``-``, e.g. ``pmmr-paper-4``)."""
    return plans_dir / f"{case}__{label.replace(':', '-')}__t{trial}.json"


def failed_row(case: Case, planner: str, options: PlannerOptions, trial: int, label: str,
               error: str) -> Row:
    """The row of a job that produced no plan (the planner raised, or its task was lost):
    unsolved, invalid, ``params`` ``{}``, the reason in ``error`` (one line, 300 chars)."""
    return Row(case=case.name, n_objects=case.n, planner=planner, params="{}", trial=trial,
               seed=options.seed, solved=False, actions=0,
               lower_bound=action_lower_bound(case).actions, cost=0.0, robot_time_s=0.0,
               plan_time_s=0.0, max_step_time_s=0.0,
               error=error.replace("\n", " ")[:300], valid=False,
               budget_s=options.budget_s, label=label)


def plan_one(case: Case, planner: str, options: PlannerOptions, trial: int, config: AppConfig,
             label: str | None = None) -> tuple[Row, dict | None]:
    """Plan, validate and tabulate one (case, planner, trial) without touching the disk.

    Returns the row and the plan's ``remp-plan/1`` document (``None`` when the planner
    raised: a crash is a result to record, in the row's ``error``, not the end of the
    benchmark)."""
    label = label or planner
    try:
        plan = run_planner(planner, case, options)
    except Exception as exc:  # a planner crash is a result to record, not the end of the run
        return failed_row(case, planner, options, trial, label,
                          f"{type(exc).__name__}: {exc}"), None
    report = validate_actions(case, plan.actions)
    totals = summarise(plan.actions, case, config.robot_time)
    doc = plan_to_dict(plan, case, config.robot_time)
    error = "" if report.valid else report.errors[0]
    row = Row(case=case.name, n_objects=case.n, planner=planner,
              params=json.dumps(plan.params, sort_keys=True), trial=trial, seed=options.seed,
              solved=plan.solved and report.valid, actions=totals.actions,
              lower_bound=action_lower_bound(case).actions, cost=totals.cost,
              robot_time_s=totals.robot_time_s, plan_time_s=plan.plan_time_s,
              max_step_time_s=plan.max_step_time_s, error=error, valid=report.valid,
              budget_s=options.budget_s, label=label)
    return row, doc


def plan_job(job: Job, config: AppConfig) -> tuple[Row, dict | None]:
    """:func:`plan_one` for a :class:`Job` (what one executor task runs)."""
    return plan_one(job.case, job.planner, job.options, job.trial, config, job.label)


def run_one(case: Case, planner: str, options: PlannerOptions, trial: int, config: AppConfig,
            plans_dir: Path, label: str | None = None) -> Row:
    """Plan, validate and record one (case, planner, trial): its plan goes to ``plans_dir``."""
    row, doc = plan_one(case, planner, options, trial, config, label)
    if doc is not None:
        write_plan_document(doc, plan_path(plans_dir, row.case, row.label, row.trial))
    return row


def _mean(xs) -> float:
    return statistics.fmean(xs) if xs else float("nan")


def summary_markdown(rows: list[Row], command: str) -> str:
    """The summary table: one line per planner, the paper's columns plus actions / bound."""
    lines = ["# Benchmark summary", "", f"Command: `{command}`", "",
             "| planner | cases | trials | completion | actions (solved) | actions / lower bound "
             "| lower bound | robot time s (solved) | cost (solved) | plan time per case: mean "
             "| median | max | invalid plans |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for planner in _labels(rows):
        rs = [r for r in rows if r.label == planner]
        ok = [r for r in rs if r.solved]
        times = [r.plan_time_s for r in rs]
        lines.append(
            f"| {planner} | {len({r.case for r in rs})} | {len(rs)} | "
            f"{100.0 * len(ok) / len(rs):.1f} % | {_mean([r.actions for r in ok]):.2f} | "
            f"{_mean([r.actions / r.lower_bound for r in ok if r.lower_bound]):.3f} | "
            f"{_mean([r.lower_bound for r in rs]):.2f} | "
            f"{_mean([r.robot_time_s for r in ok]):.1f} | {_mean([r.cost for r in ok]):.3f} | "
            f"{_mean(times):.2f} s | {statistics.median(times):.2f} s | {max(times):.2f} s | "
            f"{sum(not r.valid for r in rs)} |")
    lines += ["", "Per case (mean over trials):", "",
              "| case | n | planner | solved | actions | lower bound | plan time s |",
              "|---|---|---|---|---|---|---|"]
    keys = sorted({(r.case, r.label) for r in rows})
    for case, planner in keys:
        rs = [r for r in rows if r.case == case and r.label == planner]
        ok = [r for r in rs if r.solved]
        lines.append(f"| {case} | {rs[0].n_objects} | {planner} | {len(ok)}/{len(rs)} | "
                     f"{_mean([r.actions for r in ok]):.2f} | {rs[0].lower_bound} | "
                     f"{_mean([r.plan_time_s for r in rs]):.2f} |")
    errors = [r for r in rows if r.error]
    if errors:
        lines += ["", "Errors:", ""]
        lines += [f"- {r.case} {r.label} trial {r.trial}: {r.error}" for r in errors]
    unsolved = [r for r in rows if not r.solved]
    if unsolved:
        lines += ["", "Unsolved trials:", ""]
        lines += [f"- {r.case} {r.label} trial {r.trial} (seed {r.seed}): {r.actions} actions"
                  for r in unsolved]
    return "\n".join(lines) + "\n"


def _labels(rows: list[Row]) -> list[str]:
    """Row labels in first-seen order (planner order, then budget order)."""
    return list(dict.fromkeys(r.label for r in rows))


def _case_order(rows: list[Row]) -> list[str]:
    return sorted({r.case for r in rows}, key=lambda c: (next(r.n_objects for r in rows
                                                              if r.case == c), c))


def plot_per_case(rows: list[Row], path: Path) -> None:
    """Per case: mean actions (with the lower bound) and mean robot time of each planner
    over its solved trials (like the paper's Fig. 3)."""
    from matplotlib.figure import Figure
    cases = _case_order(rows)
    fig = Figure(figsize=(max(7.0, 0.28 * len(cases) + 2), 6.5))
    ax_a, ax_t = fig.add_subplot(2, 1, 1), fig.add_subplot(2, 1, 2)
    xs = np.arange(len(cases))
    bounds = [next(r.lower_bound for r in rows if r.case == c) for c in cases]
    ax_a.plot(xs, bounds, "k_", markersize=12, label="lower bound")
    for label in _labels(rows):
        sel = [[r for r in rows if r.case == c and r.label == label and r.solved] for c in cases]
        ax_a.plot(xs, [_mean([r.actions for r in s]) for s in sel], "o", label=label, alpha=0.8)
        ax_t.plot(xs, [_mean([r.robot_time_s for r in s]) for s in sel], "o", label=label,
                  alpha=0.8)
    ax_a.set_ylabel("actions (solved, mean)")
    ax_t.set_ylabel("robot time s (solved, mean)")
    for ax in (ax_a, ax_t):
        ax.set_xticks(xs)
        ax.set_xticklabels(cases, rotation=90, fontsize=6)
        ax.grid(alpha=0.3)
    ax_a.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=120)


def plot_budget_sweep(rows: list[Row], path: Path) -> bool:
    """Completion and mean actions against the budget per planner (like the paper's Fig. 5).
    Returns False (and writes nothing) when no planner ran with several budgets."""
    from matplotlib.figure import Figure
    planners = [p for p in dict.fromkeys(r.planner for r in rows)
                if len({r.budget_s for r in rows if r.planner == p}) > 1]
    if not planners:
        return False
    fig = Figure(figsize=(8.0, 3.5))
    ax_c, ax_a = fig.add_subplot(1, 2, 1), fig.add_subplot(1, 2, 2)
    for p in planners:
        budgets = sorted({r.budget_s for r in rows if r.planner == p})
        comp, acts = [], []
        for b in budgets:
            rs = [r for r in rows if r.planner == p and r.budget_s == b]
            comp.append(100.0 * sum(r.solved for r in rs) / len(rs))
            acts.append(_mean([r.actions for r in rs if r.solved]))
        ax_c.plot(budgets, comp, "o-", label=p)
        ax_a.plot(budgets, acts, "o-", label=p)
    ax_c.set_xlabel("budget s")
    ax_c.set_ylabel("completion %")
    ax_a.set_xlabel("budget s")
    ax_a.set_ylabel("actions (solved, mean)")
    for ax in (ax_c, ax_a):
        ax.set_xscale("log", base=2)
        ax.grid(alpha=0.3)
    ax_a.legend()
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    return True


def executor_from_args(args: argparse.Namespace):
    """The ``--executor`` of ``bench`` or ``reproduce`` and its ``--ray-address``, checked
    before anything is written: ``None`` for the local executor, else an unconnected
    :class:`app.bench.ray_executor.RayExecutor` (a :class:`BadInputError` naming the ``ray``
    extra when Ray is not installed)."""
    executor = getattr(args, "executor", "local") or "local"
    address = getattr(args, "ray_address", None)
    if executor != "ray":
        if address is not None:
            raise BadInputError("only applies with --executor ray", field="--ray-address")
        return None
    if address is not None and not address.strip():
        raise BadInputError("empty Ray address (auto or HOST:PORT)", field="--ray-address")
    from app.bench import ray_executor as bench_ray
    bench_ray.require_ray()
    return bench_ray.RayExecutor(address)


def _run_local(jobs: list[Job], config: AppConfig, record, console: Console, total: int,
               rows: list[Row]) -> None:
    """The local executor: one job after the other in this process, each row recorded
    (``record(job, row, doc)``) as soon as it is planned."""
    with Progress(TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn(),
                  TimeElapsedColumn(), TextColumn("{task.fields[status]}"),
                  console=console) as bar:
        task = bar.add_task("bench", total=total, completed=len(rows), status="")
        for job in jobs:
            bar.update(task, description=f"{job.case.name} {job.label} t{job.trial}")
            row, doc = plan_job(job, config)
            record(job, row, doc)
            solved = sum(r.solved for r in rows)
            bar.update(task, advance=1,
                       status=f"solved {solved}/{len(rows)}, last {row.actions} actions "
                              f"(lb {row.lower_bound}) in {row.plan_time_s:.1f} s")


def run_jobs(jobs: list[Job], out: Path, rows: list[Row], config: AppConfig, ray_executor,
             console: Console, total: int, workers: int) -> None:
    """Plan ``jobs`` into ``out`` (``results.csv`` streamed row by row, ``plans/``) after
    the finished ``rows`` kept from an earlier run (``--resume``), on the local executor
    (``ray_executor`` ``None``) or on Ray. ``rows`` is extended in place, the new rows in
    the jobs' order (Ray finishes them in any order). ``total`` counts every row of the
    benchmark, kept ones included (the progress bar); ``workers`` is each job's worker
    processes (Ray checks the cluster has them)."""
    kept = len(rows)
    plans_dir = out / "plans"
    order: dict[int, int] = {}  # row position -> job index, for the summary's order
    with contextlib.ExitStack() as stack:
        if ray_executor is not None:  # joined and checked before results.csv is touched
            stack.enter_context(ray_executor)
            ray_executor.check(workers)
        plans_dir.mkdir(parents=True, exist_ok=True)
        _start_results(out / "results.csv", rows)
        fh = stack.enter_context(open(out / "results.csv", "a", newline=""))
        writer = csv.DictWriter(fh, fieldnames=COLUMNS)

        def record(job: Job, row: Row, doc: dict | None) -> None:
            # the plan first: a row in results.csv always has its plan file
            if doc is not None:
                write_plan_document(doc, plan_path(plans_dir, row.case, row.label, row.trial))
            order[len(rows)] = job.index
            rows.append(row)
            writer.writerow(row.as_csv())
            fh.flush()

        if ray_executor is None:
            _run_local(jobs, config, record, console, total, rows)
        else:
            ray_executor.run(jobs, config, record, console=console, total=total,
                             already_done=kept)
    rows[kept:] = [rows[i] for i in sorted(range(kept, len(rows)), key=order.__getitem__)]


def cmd_bench(args: argparse.Namespace) -> int:
    config = config_from(args)
    check_positive(args.trials, "--trials")
    ray_executor = executor_from_args(args)
    planners = [p.strip() for p in args.planner.split(",") if p.strip()]
    base = planner_options(args, config)  # validates planner names and their options
    for planner in planners:  # a variant's settings against the user's: exit 2, not rows
        variant_options(planner, base)
    # the simulated cell's reach: refused before planning, and buffers only where it reaches
    cases = [checked_case(c, "sim", config) for c in collect_cases(args.cases)]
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
