"""The paper's protocol of ``remp-app reproduce table1|table2|fig5|all``, its numbers beside
ours (the subcommand: :mod:`app.commands.reproduce`).

The rows of each target (:data:`TARGETS`):

- ``table1`` (the paper's Table I): its HBFS (``hbfs:paper``) and PMMR-40
  (``pmmr:paper``, 40 s per step); ours beside them: ``hbfs``, ``pmmr`` at 40 s per step,
  ``astar`` and the release's ``greedy`` baseline.
- ``table2`` (its Table II): ``pmmr:paper`` at 10, 20, 40 and 60 s per step, and at 40 s
  with depth 3, without the base reward R_b and with top-k 1; ours: ``pmmr`` at 40 s and
  ``astar``.
- ``fig5`` (its Fig. 5: completion and actions against the budget): ``pmmr:paper`` and
  ``pmmr`` at 10, 20, 40 and 60 s per step, ``astar`` as the reference line.
- ``all``: the union; a row two targets share runs once.

The paper's budgets are for its 10-core machine; ``--budget-scale S`` multiplies every
paper budget (PMMR's seconds per step, HBFS's total) by ``S`` to fit the cores at hand or
the time one has (recorded in ``reproduce.json`` and in every table). ``astar`` and
``greedy`` keep their own default budgets. The rows run like ``bench``'s (the same
``results.csv``, ``plans/``, executors and streaming); running again into the same
``--out`` keeps the finished rows and runs only the missing ones (and the rows that
produced no plan), also for another target, as long as the protocol settings are the same
(budget scale, seed, workers, the configuration and the cases: ``PROTOCOL_KEYS``). One
reproduce at a time writes into an ``--out`` (a lock file).
Writes ``DIR/table1.md``, ``table2.md``, ``fig5.md`` and ``fig5.png`` for the targets run,
and ``per_case.png`` (actions and robot time per case and row, like the paper's Fig. 3).
"""
from __future__ import annotations

import contextlib
import dataclasses
import hashlib
import json
import os
from dataclasses import dataclass, field
from pathlib import Path

from rich.console import Console

from app.bench.executors import run_jobs
from app.bench.jobs import Job, Row, row_key
from app.bench.paper_results import PaperResults
from app.bench.ray_executor import RayExecutor
from app.bench.reproduce_report import UNSOLVED_STEPS, write_reports
from app.bench.results import read_finished_rows
from app.config import AppConfig
from planning.case import Case
from planning.errors import BadInputError
from planning.planners import PlannerOptions, check_options, variant_options

#: Where the paper's cases are looked for when ``--cases`` is not given (after the
#: ``REMP_PAPER_CASES`` environment variable): the project's shared data beside a checkout.
DEFAULT_CASES = Path("../shared/cases/paper")
#: The action cap of every reproduce row when ``planning.max_actions`` is unset: the
#: release's 20-step cap (its loop runs an unsolved trial to it, ``UNSOLVED_STEPS``), not
#: the case-derived default of ``plan``/``bench`` (:func:`planning.planners.default_max_actions`).
RELEASE_MAX_ACTIONS = UNSOLVED_STEPS
#: The settings a resumed ``--out`` must share with the run that started it.
PROTOCOL_KEYS = ("budget_scale", "seed", "workers", "max_actions", "margin", "config",
                 "cases")


@dataclass(frozen=True)
class ReproRow:
    """One row a target runs.

    Attributes:
        label: the row's label in ``results.csv`` (the paper's budget, unscaled:
            ``pmmr:paper-40``).
        planner: ``PLANNER[:VARIANT]``.
        paper_budget_s: the budget in the paper's seconds (scaled by ``--budget-scale``),
            ``None`` for the planner's own default (not scaled).
        options: planner options of the row (``{"depth": 3}``).
        paper_key: the row of ``paper_results.yaml`` it reproduces, ``None`` for ours.
        title: what the tables call it.
    """

    label: str
    planner: str
    paper_budget_s: float | None
    options: dict = field(default_factory=dict)
    paper_key: str | None = None
    title: str = ""

    def budget_s(self, scale: float) -> float | None:
        """The budget this run gives the row (s)."""
        return None if self.paper_budget_s is None else self.paper_budget_s * scale


def _paper_row(paper: PaperResults, key: str, label: str) -> ReproRow:
    row = paper.rows[key]
    return ReproRow(label, row.planner, row.budget_s, dict(row.options), key,
                    f"{row.row} (paper's)")


def targets(paper: PaperResults) -> dict[str, list[ReproRow]]:
    """The rows of each target, paper rows first (their planner, budget and options come
    from ``paper_results.yaml``)."""
    def ours(label, planner, budget=None, title=""):
        return ReproRow(label, planner, budget, {}, None, title or label)

    sweep = (10, 20, 40, 60)
    table1 = [_paper_row(paper, "hbfs", "hbfs:paper"),
              _paper_row(paper, "pmmr-40", "pmmr:paper-40"),
              ours("hbfs", "hbfs", paper.rows["hbfs"].budget_s, "HBFS (ours)"),
              ours("pmmr-40", "pmmr", 40.0, "PMMR-40 (ours)"),
              ours("astar", "astar", None, "A* (ours)"),
              ours("greedy", "greedy", None, "greedy (the release's baseline)")]
    table2 = [_paper_row(paper, f"pmmr-{b}", f"pmmr:paper-{b}") for b in sweep]
    table2 += [_paper_row(paper, key, f"pmmr:paper-{key[5:]}")
               for key in ("pmmr-40-depth3", "pmmr-40-no-base-reward", "pmmr-40-top1")]
    table2 += [table1[3], table1[4]]
    fig5 = [_paper_row(paper, f"pmmr-{b}", f"pmmr:paper-{b}") for b in sweep]
    fig5 += [ours(f"pmmr-{b}", "pmmr", float(b), f"PMMR-{b} (ours)") for b in sweep]
    fig5 += [table1[4]]
    out = {"table1": table1, "table2": table2, "fig5": fig5}
    out["all"] = list({r.label: r for t in ("table1", "table2", "fig5") for r in out[t]}.values())
    return out


def target_rows(paper: PaperResults, target: str) -> list[ReproRow]:
    """The rows of ``target``; a row whose options are not its planner's, or disagree with
    its variant, is a BadInputError."""
    rows = targets(paper)[target]
    for row in rows:   # a row's options must be its planner's, and agree with its variant
        check_options([row.planner], row.options)
        variant_options(row.planner, PlannerOptions(extra=dict(row.options)))
    return rows


def paper_cases_dir(given: str | None) -> Path:
    """``--cases``, else ``$REMP_PAPER_CASES``, else :data:`DEFAULT_CASES`; a
    BadInputError naming ``--cases`` when none of them is a directory."""
    for candidate in (given, os.environ.get("REMP_PAPER_CASES"), str(DEFAULT_CASES)):
        if candidate:
            path = Path(candidate)
            if path.is_dir():
                return path
            if candidate == given:
                raise BadInputError("not a directory of cases", source=given, field="--cases")
    raise BadInputError("the paper's 40 cases are not packaged: give --cases DIR (the paper's "
                        "cases/paper folder) or set REMP_PAPER_CASES", field="--cases")


def reproduce_jobs(rows: list[ReproRow], cases, trials: int, base: PlannerOptions,
                   scale: float, finished: list[Row] = ()) -> tuple[list[Job], int]:
    """The jobs of ``rows`` x ``cases`` x ``trials`` that ``finished`` (rows kept from an
    earlier run) lacks, in the tables' order (case, row, trial), and the count of all of
    them. A kept row whose planner or budget is not its job's is a BadInputError (the
    directory holds another protocol's row under the same label)."""
    kept = {row_key(r.case, r.label, r.trial): r for r in finished}
    jobs, index = [], 0
    for case in cases:
        for row in rows:
            for trial in range(trials):
                budget = row.budget_s(scale)
                old = kept.get(row_key(case.name, row.label, trial))
                if old is None:
                    options = PlannerOptions(**{**base.__dict__, "seed": base.seed + trial,
                                                "budget_s": budget,
                                                "extra": dict(row.options)})
                    jobs.append(Job(index, case, row.planner, row.label, trial, options))
                elif old.planner != row.planner or not _same_budget(old.budget_s, budget):
                    raise BadInputError(
                        f"row {row.label} trial {trial} was run with {old.planner} at "
                        f"budget {old.budget_s}, this protocol gives {row.planner} at "
                        f"{budget}; use another --out", source=case.name, field="results.csv")
                index += 1
    return jobs, index


def release_config(config: AppConfig) -> AppConfig:
    """``config`` with ``planning.max_actions`` at ``RELEASE_MAX_ACTIONS`` when unset: the
    paper's protocol (and the configuration digest of ``reproduce.json``, as before the
    case-derived default)."""
    if config.planning.max_actions is not None:
        return config
    return dataclasses.replace(config, planning=dataclasses.replace(
        config.planning, max_actions=RELEASE_MAX_ACTIONS))


def _same_budget(a: float | None, b: float | None) -> bool:
    """Budgets (s) equal to the 4 decimals ``results.csv`` keeps (``None``: the default)."""
    if a is None or b is None:
        return a is None and b is None
    return abs(a - b) <= 1e-4 * max(1.0, abs(b))


def _protocol(budget_scale: float, base: PlannerOptions, config: AppConfig,
              cases: list[Case]) -> dict:
    """The settings rows of one ``--out`` share (``PROTOCOL_KEYS``)."""
    digest = hashlib.sha256(json.dumps(dataclasses.asdict(config), sort_keys=True,
                                       default=str).encode()).hexdigest()[:16]
    return {"budget_scale": budget_scale, "seed": base.seed, "workers": base.workers,
            "max_actions": base.max_actions, "margin": base.margin, "config": digest,
            "cases": sorted(c.name for c in cases)}


#: The flag that sets each protocol setting (what a mismatch names).
_PROTOCOL_FLAGS = {"budget_scale": "--budget-scale", "seed": "--seed", "workers": "--workers",
                   "max_actions": "--config", "margin": "--config", "config": "--config",
                   "cases": "--cases"}


def _check_resume(out: Path, protocol: dict) -> None:
    """Rows in ``out`` are reused only from a reproduce run of the same protocol: a
    ``results.csv`` without ``reproduce.json`` (a ``bench`` folder), an unreadable
    ``reproduce.json`` or a setting that differs is a BadInputError naming its flag."""
    path = out / "reproduce.json"
    if not path.is_file():
        if (out / "results.csv").is_file():
            raise BadInputError("holds a results.csv but no reproduce.json (not a reproduce "
                                "run); use another --out", source=str(out), field="--out")
        return
    try:
        before = json.loads(path.read_text())
    except (OSError, ValueError) as exc:
        raise BadInputError(f"unreadable ({exc})", source=str(path), field="reproduce.json")
    if not isinstance(before, dict):
        raise BadInputError("not a JSON object", source=str(path), field="reproduce.json")
    for key in PROTOCOL_KEYS:
        if before.get(key) != protocol[key]:
            shown = {"cases": "a different case set",
                     "config": "a different configuration"}.get(key, repr(before.get(key)))
            raise BadInputError(f"{out} was started with {shown}; use another --out",
                                source=str(path), field=_PROTOCOL_FLAGS[key])


@contextlib.contextmanager
def _exclusive(out: Path):
    """Hold ``out/.reproduce.lock`` (an advisory lock the kernel drops when the process
    dies): a second reproduce into the same ``--out`` would rewrite the ``results.csv``
    the first one appends to. A held lock is a BadInputError naming ``--out``."""
    import fcntl

    out.mkdir(parents=True, exist_ok=True)
    with open(out / ".reproduce.lock", "w") as fh:
        try:
            fcntl.flock(fh, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            raise BadInputError("another reproduce is writing here", source=str(out),
                                field="--out") from None
        yield


def _rerunnable(rows: list[Row]) -> list[Row]:
    """The kept rows less those that produced no plan (a planner crash, a lost Ray task:
    ``params`` ``{}`` with an error): they run again."""
    return [r for r in rows if not (r.params == "{}" and r.error)]


def run_target(target: str, rows: list[ReproRow], paper: PaperResults, cases: list[Case],
               cases_dir: Path, *, base: PlannerOptions, config: AppConfig,
               budget_scale: float, trials: int, out: Path,
               ray_executor: RayExecutor | None, console: Console, command: str) -> list[Row]:
    """Run the ``rows`` of ``target`` (:func:`target_rows`) on ``cases`` into ``out`` and
    write the target's tables; returns the target's rows of ``results.csv`` (trials below
    ``trials``).

    Holds ``out``'s lock, checks that ``out`` was started with the same protocol, keeps its
    finished rows (less those that produced no plan), records the protocol and ``command``
    in ``reproduce.json`` and runs the missing rows (``budget_scale`` times the paper's
    budgets, trial ``t`` with seed ``base.seed + t``) on the local executor
    (``ray_executor`` ``None``) or on Ray."""
    protocol = _protocol(budget_scale, base, config, cases)
    with _exclusive(out):
        _check_resume(out, protocol)
        finished: list[Row] = (_rerunnable(read_finished_rows(out / "results.csv"))
                               if (out / "results.csv").is_file() else [])
        jobs, _ = reproduce_jobs(rows, cases, trials, base, budget_scale, finished)
        if finished:
            console.print(f"continuing {out}: {len(finished)} rows kept (all targets), "
                          f"{len(jobs)} to run for {target}")
        (out / "reproduce.json").write_text(json.dumps(
            {**protocol, "cases_dir": str(cases_dir), "command": command}, indent=2) + "\n")
        # rows of other targets or trials stay in results.csv; this target reads its own
        run_jobs(jobs, out, finished, config, ray_executor, console,
                 len(finished) + len(jobs), base.workers)
    wanted = {r.label for r in rows}
    mine = [r for r in finished if r.label in wanted and r.trial < trials]
    written = write_reports(target, targets(paper), mine, paper, protocol, out)
    console.print("wrote " + ", ".join(str(p) for p in written))
    return mine
