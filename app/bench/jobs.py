"""The jobs of ``remp-app bench`` and the rows they record.

A benchmark is cases x planners x budgets x trials; each (case, planner, budget, trial)
is a :class:`Job`, planned and validated by :func:`plan_job` into one :class:`Row` of
``results.csv`` (its columns: :data:`COLUMNS`) and one ``remp-plan/1`` document (written
to :func:`plan_path`). Every plan is replayed by :mod:`planning.validator`; an invalid
plan counts as unsolved and its first error goes in the ``error`` column. A planner that
raises is a :func:`failed_row`, not the end of the benchmark.
"""
from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

from app.config import AppConfig
from planning.case import Case
from planning.case_io import load_case, resolve_case
from planning.cost import summarise
from planning.errors import BadInputError
from planning.plan_io import plan_to_dict, write_plan_document
from planning.planners import PlannerOptions, run_planner
from planning.robust_dependency import robust_lower_bound
from planning.validator import validate_actions

COLUMNS = ["case", "n_objects", "planner", "params", "trial", "seed", "solved", "actions",
           "lower_bound", "cost", "robot_time_s", "plan_time_s", "max_step_time_s", "error",
           "valid", "budget_s", "label", "best_bound", "proven"]
#: The columns of results.csv before ``best_bound`` and ``proven`` were appended (issue 28):
#: such a file is still read by ``--resume`` (``best_bound`` = ``lower_bound``).
COLUMNS_BEFORE_PROOF = COLUMNS[:-2]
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
    """One benchmark row (see ``COLUMNS``).

    ``best_bound`` is the best sound lower bound known for the case: the plan's own
    ``extra["best_bound"]`` (A*'s certificate; in proof mode the strengthened bound of
    :mod:`planning.ordering_bound`), else ``lower_bound``. ``proven``: the row is solved by
    a valid plan whose length equals ``best_bound``, so no valid plan is shorter (a fact
    about the plan and the bound, whichever planner made it)."""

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
    best_bound: int | None = None
    proven: bool = False

    def __post_init__(self):
        if self.best_bound is None:
            self.best_bound = self.lower_bound

    def as_csv(self) -> dict:
        d = dict(self.__dict__)
        for k in ("cost", "robot_time_s", "plan_time_s", "max_step_time_s"):
            d[k] = f"{d[k]:.4f}"
        d["budget_s"] = "" if self.budget_s is None else f"{self.budget_s:g}"
        return d


def row_key(case: str, label: str, trial: int) -> tuple[str, str, int]:
    """What identifies a row of one benchmark: the case, the planner label, the trial."""
    return (case, label, int(trial))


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
               lower_bound=robust_lower_bound(case).actions, cost=0.0, robot_time_s=0.0,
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
    lower_bound = robust_lower_bound(case).actions
    best_bound = max(lower_bound, int((plan.extra or {}).get("best_bound", lower_bound)))
    solved = plan.solved and report.valid
    row = Row(case=case.name, n_objects=case.n, planner=planner,
              params=json.dumps(plan.params, sort_keys=True), trial=trial, seed=options.seed,
              solved=solved, actions=totals.actions,
              lower_bound=lower_bound, cost=totals.cost,
              robot_time_s=totals.robot_time_s, plan_time_s=plan.plan_time_s,
              max_step_time_s=plan.max_step_time_s, error=error, valid=report.valid,
              budget_s=options.budget_s, label=label, best_bound=best_bound,
              proven=solved and totals.actions <= best_bound)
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
