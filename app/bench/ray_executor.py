"""``remp-app bench --executor ray``: the benchmark's jobs as Ray tasks.

One Ray task per (case, planner, budget, trial) job, each reserving as many CPUs as its
planner's ``--workers`` (a planner keeps its own worker processes inside its task). The
driver (this process) submits no more tasks than the cluster's nodes can run at once, so
the tasks in flight are the tasks running (or starting); it hands every finished task's
row and plan to ``record`` (which writes ``results.csv`` and ``plans/`` as the local
executor does) the moment the task finishes, in whatever order they finish.

- A task whose worker dies (killed, out of memory, its node lost) is run again once by
  Ray (``max_retries=1``); a second death is recorded as a failed row whose ``error``
  says why (:func:`_collect`), never dropped. A task that raises is not retried (the
  planner's own exceptions are already rows, see :func:`app.bench.jobs.plan_one`).
- Ctrl-C cancels the tasks in flight (politely, then by force), leaves every row written
  so far in place (``--resume`` goes on from them) and raises ``KeyboardInterrupt``; so
  does any other error of the driver's (a row that cannot be written, say).
- Without ``--ray-address`` a new local Ray instance is started on the loopback interface
  and shut down at the end; with ``auto`` or ``HOST:PORT`` the driver joins that cluster
  and leaves it running. A Ray already initialised in this process (a test's
  ``ray.init(num_cpus=2)``) is used as it is and left running.

Ray is the ``ray`` extra (``pip install -e '.[ray]'``); this module imports it only when a
benchmark runs, so ``remp-app`` works without it.
"""
from __future__ import annotations

import importlib.util
import logging
import os
import sys
import time
from collections import deque
from typing import Callable

from rich.console import Console
from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn

from app.bench.jobs import Job, Row, failed_row, plan_job
from app.config import AppConfig
from planning.errors import BadInputError

#: What to install when Ray is missing (named by the one-line error).
EXTRA = "pip install -e '.[ray]'"
#: Ray reads this when it is imported. Ray's name for it speaks of Windows and macOS, where
#: it is off by default: "0" is Ray's single-machine mode, in which every Ray process binds
#: and connects to localhost, never to the machine's network address (on Linux Ray would
#: otherwise use the address of the interface its default route goes through). Set only
#: for a local instance, and only when the user has not set it.
LOOPBACK_ENV = "RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER"
#: Seconds the driver waits on the tasks at a time (how soon Ctrl-C is seen).
POLL_S = 0.2
#: Seconds between two looks at the cluster's nodes (nodes may join or leave mid-run).
CAPACITY_REFRESH_S = 2.0
#: Seconds a cancelled task gets to stop by itself (its planner shuts its pool down)
#: before it is killed.
CANCEL_GRACE_S = 3.0

#: What a task runs: a job and the configuration in, the row and the plan document out.
Task = Callable[[Job, AppConfig], tuple[Row, dict | None]]
#: What the driver does with each finished job: ``record(job, row, plan_doc_or_None)``.
Record = Callable[[Job, Row, dict | None], None]


def require_ray() -> None:
    """Raise :class:`BadInputError` (exit 2, one line naming the extra) when Ray is not
    installed. Does not import Ray."""
    if importlib.util.find_spec("ray") is None:
        raise BadInputError(f"Ray is not installed: {EXTRA} (the ray extra)",
                            field="--executor ray")


def _import_ray(local: bool):
    """Import Ray; for a local instance first ask it for loopback addresses only.

    That is this module's one process-wide change: ``LOOPBACK_ENV`` in ``os.environ``
    (Ray reads it at import, and the Ray processes it starts inherit it). It is made only
    before Ray's first import in the process; a Ray imported earlier is left as it is."""
    if local and "ray" not in sys.modules:
        os.environ.setdefault(LOOPBACK_ENV, "0")
    import ray
    return ray


def _connect(ray, address: str | None) -> bool:
    """Start or join Ray; True when this call did (and must shut it down)."""
    if ray.is_initialized():
        return False
    quiet = dict(log_to_driver=False, logging_level=logging.WARNING)
    try:
        if address is None:
            ray.init(address="local", include_dashboard=False, **quiet)
        else:
            ray.init(address=address.strip(), **quiet)
    except (ConnectionError, ValueError, RuntimeError) as exc:
        reason = f"cannot join the Ray cluster at {address}: {exc}".replace("\n", " ")
        raise BadInputError(reason, field="--ray-address") from None
    return True


def _capacity(ray, cpus: int) -> tuple[int, float]:
    """How many tasks of ``cpus`` CPUs the live nodes run at once, and the most CPUs of a
    node."""
    per_node = [float(n.get("Resources", {}).get("CPU", 0.0))
                for n in ray.nodes() if n.get("Alive")]
    return sum(int(c // cpus) for c in per_node), max(per_node, default=0.0)


def _one_line(exc: BaseException) -> str:
    text = str(exc).strip().splitlines()
    return f"{type(exc).__name__}: {text[0] if text else ''}".strip()


def _collect(ray, ref, job: Job) -> tuple[Row, dict | None]:
    """The row and plan of a finished task; a task that raised or died is a failed row
    (its plan ``None``) whose ``error`` gives the reason."""
    try:
        return ray.get(ref)
    except ray.exceptions.RayTaskError as exc:  # the task itself raised: not retried
        cause = exc.cause if getattr(exc, "cause", None) is not None else exc
        reason = f"Ray task raised {_one_line(cause)}"
    except ray.exceptions.RayError as exc:  # its worker or node died, and again on the retry
        reason = f"Ray task lost after 1 retry: {_one_line(exc)}"
    return failed_row(job.case, job.planner, job.options, job.trial, job.label, reason), None


def _cancel(ray, refs: list) -> None:
    """Cancel the tasks in flight: a KeyboardInterrupt in each first (a planner then shuts
    its worker pool down), a kill for those still running after ``CANCEL_GRACE_S``."""
    for ref in refs:
        ray.cancel(ref, force=False)
    if not refs:
        return
    _, left = ray.wait(refs, num_returns=len(refs), timeout=CANCEL_GRACE_S)
    for ref in left:
        ray.cancel(ref, force=True)


class RayExecutor:
    """The ``ray`` executor of ``bench``: a context manager that starts or joins Ray on
    entry (shutting down on exit what it started) and runs jobs as tasks.

    Args:
        address: ``None`` for a new local instance, else ``auto`` or ``HOST:PORT``.
        task: what each task runs (tests put a worker-killing one here).
    """

    def __init__(self, address: str | None = None, task: Task = plan_job):
        self.address = address
        self.task = task
        self._ray = None
        self._owned = False

    def __enter__(self) -> "RayExecutor":
        self._ray = _import_ray(local=self.address is None)
        self._owned = _connect(self._ray, self.address)
        return self

    def __exit__(self, *exc) -> None:
        if self._owned:
            self._ray.shutdown()
        self._ray, self._owned = None, False

    def check(self, cpus: int) -> None:
        """Raise :class:`BadInputError` when no live node has ``cpus`` CPUs (a task that
        reserves them would wait for ever)."""
        capacity, largest = _capacity(self._ray, cpus)
        if capacity == 0:
            raise BadInputError(f"each task reserves {cpus} CPUs but the largest Ray node "
                                f"has {largest:g}", field="--workers")

    def run(self, jobs: list[Job], config: AppConfig, record: Record, *,
            console: Console | None = None, total: int | None = None,
            already_done: int = 0) -> None:
        """Run ``jobs`` as Ray tasks and ``record`` each one as it finishes.

        Args:
            jobs: the jobs still to run (:func:`app.bench.jobs.benchmark_jobs`).
            config: the configuration every task plans and validates with.
            record: called in this process for each finished job, in finishing order,
                with the job, its row and its plan document (``None`` for a failed row).
            console: where the progress bar goes (stderr by default).
            total: the benchmark's row count, for the bar (default: all jobs and
                ``already_done``).
            already_done: rows kept from before (``--resume``), counted as done.

        Raises:
            BadInputError: no node has the CPUs one task reserves.
            KeyboardInterrupt: after cancelling the tasks in flight (rows recorded stay).
        """
        if not jobs:
            return
        cpus = max(job.options.workers for job in jobs)
        self.check(cpus)
        _run(self._ray, jobs, config, record, console or Console(stderr=True),
             total if total is not None else already_done + len(jobs), already_done,
             self.task, cpus)


def _run(ray, jobs: list[Job], config: AppConfig, record: Record, console: Console, total: int,
         done: int, task: Task, cpus: int) -> None:
    """The driver's loop: submit while the nodes have room, record what finishes."""
    capacity = _capacity(ray, cpus)[0]
    remote = ray.remote(max_retries=1, retry_exceptions=False)(task)
    config_ref = ray.put(config)
    pending = deque(jobs)
    in_flight: dict = {}  # ObjectRef -> Job
    failed = solved = 0
    looked = time.monotonic()
    with Progress(TextColumn("bench on Ray"), BarColumn(), TimeElapsedColumn(),
                  TextColumn("{task.fields[status]}"), console=console) as bar:
        shown = bar.add_task("bench", total=total, completed=done, status="")

        def show() -> None:
            bar.update(shown, completed=done,
                       status=f"done {done}/{total}, running {len(in_flight)}, "
                              f"failed {failed}, solved {solved}")

        try:
            while pending or in_flight:
                if time.monotonic() - looked > CAPACITY_REFRESH_S:
                    capacity, looked = _capacity(ray, cpus)[0], time.monotonic()
                while pending and len(in_flight) < capacity:
                    job = pending.popleft()
                    ref = remote.options(num_cpus=job.options.workers).remote(job, config_ref)
                    in_flight[ref] = job
                show()
                if not in_flight:  # every node gone: wait for one to join (or Ctrl-C)
                    time.sleep(POLL_S)
                    continue
                ready, _ = ray.wait(list(in_flight), num_returns=1, timeout=POLL_S)
                for ref in ready:
                    job = in_flight.pop(ref)
                    row, doc = _collect(ray, ref, job)
                    record(job, row, doc)
                    done += 1
                    failed += doc is None
                    solved += row.solved
            show()
        except BaseException:  # Ctrl-C, or recording failed: no task is left running
            bar.update(shown, status=f"cancelling {len(in_flight)} tasks")
            _cancel(ray, list(in_flight))
            raise
