"""Where the jobs of ``remp-app bench`` and ``reproduce`` run: ``--executor local`` (one job
after the other in this process) or ``--executor ray`` (:mod:`app.bench.ray_executor`, one
Ray task per job). Either way :func:`run_jobs` streams every finished row into
``results.csv`` (:mod:`app.bench.results`) and its plan into ``plans/``, and leaves the rows
in the benchmark's order.
"""
from __future__ import annotations

import argparse
import contextlib
from pathlib import Path

from rich.console import Console
from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn

from app.bench.jobs import Job, Row, plan_job, plan_path
from app.bench.ray_executor import RayExecutor, require_ray
from app.bench.results import ResultsAppender, start_results
from app.config import AppConfig
from planning.errors import BadInputError
from planning.plan_io import write_plan_document


def executor_from_args(args: argparse.Namespace) -> RayExecutor | None:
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
    require_ray()
    return RayExecutor(address)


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


def run_jobs(jobs: list[Job], out: Path, rows: list[Row], config: AppConfig,
             ray_executor: RayExecutor | None, console: Console, total: int,
             workers: int) -> None:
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
        start_results(out / "results.csv", rows)
        results = stack.enter_context(ResultsAppender(out / "results.csv"))

        def record(job: Job, row: Row, doc: dict | None) -> None:
            # the plan first: a row in results.csv always has its plan file
            if doc is not None:
                write_plan_document(doc, plan_path(plans_dir, row.case, row.label, row.trial))
            order[len(rows)] = job.index
            rows.append(row)
            results.write(row)

        if ray_executor is None:
            _run_local(jobs, config, record, console, total, rows)
        else:
            ray_executor.run(jobs, config, record, console=console, total=total,
                             already_done=kept)
    rows[kept:] = [rows[i] for i in sorted(range(kept, len(rows)), key=order.__getitem__)]
