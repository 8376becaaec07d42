"""``remp-app bench --executor ray``: on a local Ray instance (``ray.init(num_cpus=2)``)
the rows, plans and summary equal the local executor's apart from times; ``--resume``
skips the rows already written; a task whose worker dies is retried once, then recorded
as a failed row (Ctrl-C: ``test_bench_ray_interrupt.py``). Skipped without Ray, except
the checks of what happens without it."""
from __future__ import annotations

import csv
import json
import os
import signal
import sys
from pathlib import Path

import pytest

from app.bench.jobs import COLUMNS, benchmark_jobs, plan_job
from app.bench.ray_executor import LOOPBACK_ENV, RayExecutor
from app.bench.results import read_finished_rows
from app.cli import main
from app.config import load_config
from planning.case_io import resolve_case
from planning.planners import PlannerOptions

# Ray reads this when it is imported: the instances of these tests use loopback only.
os.environ.setdefault(LOOPBACK_ENV, "0")

#: Deterministic settings: A* with one worker, PMMR with a fixed simulation count (the
#: budget far above what 20 simulations per step take, so that it never cuts a step).
CASES = ["demo", "gen_4_a"]
DETERMINISTIC = ["--planner", "astar,pmmr", "--workers", "1", "--iterations", "20",
                 "--budget", "60", "--trials", "2"]
#: The cells that are measured times, not results.
TIME_COLUMNS = ("plan_time_s", "max_step_time_s")
TIME_KEYS = {"plan_time_s", "max_step_time_s", "seconds"}
#: Wall seconds allowed for a subprocess benchmark to write its first rows or to stop.
PROCESS_TIMEOUT_S = 120.0
REPO = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def local_ray():
    """A local Ray instance of 2 CPUs for this module (bench uses it and leaves it up)."""
    ray = pytest.importorskip("ray")
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    yield ray
    ray.shutdown()


def _rows_without_times(path: Path) -> list[list[str]]:
    """The data rows of a results.csv as their cell texts, time cells blanked, sorted."""
    with path.open(newline="") as fh:
        reader = csv.reader(fh)
        assert next(reader) == COLUMNS
        masked = [[("" if COLUMNS[i] in TIME_COLUMNS else cell) for i, cell in enumerate(cells)]
                  for cells in reader]
    return sorted(masked)


def _without_times(doc):
    """A plan document with every measured time removed (recursively)."""
    if isinstance(doc, dict):
        return {k: _without_times(v) for k, v in doc.items() if k not in TIME_KEYS}
    if isinstance(doc, list):
        return [_without_times(v) for v in doc]
    return doc


def _summary_without_times(path: Path) -> list[list[str]]:
    """summary.md's lines, table cells under a "plan time" header (and the median and max
    beside it) blanked, the command line dropped."""
    out, header = [], []
    for line in path.read_text().splitlines():
        if line.startswith("Command:"):
            continue
        cells = [c.strip() for c in line.strip().strip("|").split("|")] if line.startswith("|") \
            else [line]
        if line.startswith("| planner") or line.startswith("| case"):
            header = cells
        elif line.startswith("|") and not line.startswith("|---"):
            timed = {i for i, h in enumerate(header) if "plan time" in h or h in ("median", "max")}
            cells = ["" if i in timed else c for i, c in enumerate(cells)]
        out.append(cells)
    return out


def test_ray_rows_equal_the_local_rows_apart_from_times(tmp_path, local_ray):
    local, on_ray = tmp_path / "local", tmp_path / "ray"
    assert main(["bench", *CASES, *DETERMINISTIC, "--out", str(local)]) == 0
    assert main(["bench", *CASES, *DETERMINISTIC, "--executor", "ray",
                 "--out", str(on_ray)]) == 0
    rows = _rows_without_times(local / "results.csv")
    assert len(rows) == 8 and all(r[COLUMNS.index("solved")] == "True" for r in rows)
    assert _rows_without_times(on_ray / "results.csv") == rows
    plans = sorted(p.name for p in (local / "plans").iterdir())
    assert sorted(p.name for p in (on_ray / "plans").iterdir()) == plans and len(plans) == 8
    for name in plans:
        docs = [json.loads((d / "plans" / name).read_text()) for d in (local, on_ray)]
        assert _without_times(docs[1]) == _without_times(docs[0]), name
    # the summary takes the benchmark's order whatever order the rows finished in
    assert _summary_without_times(on_ray / "summary.md") == \
        _summary_without_times(local / "summary.md")
    assert (on_ray / "per_case.png").is_file()


def test_resume_with_ray_skips_the_rows_already_written(tmp_path, local_ray):
    out = tmp_path / "bench"
    bench = ["bench", *CASES, "--planner", "astar", "--trials", "2", "--executor", "ray"]
    assert main([*bench, "--out", str(out)]) == 0
    results = out / "results.csv"
    lines = results.read_text().splitlines()
    assert len(lines) == 5
    # as if killed while writing the third row; the kept rows' plans are removed, so that
    # a kept row run again would show
    results.write_text("\n".join(lines[:3]) + "\n" + lines[3][:30])
    kept = read_finished_rows(results)
    for row in kept:
        (out / "plans" / f"{row.case}__{row.label}__t{row.trial}.json").unlink()
    assert main([*bench, "--resume", str(out)]) == 0
    after = results.read_text().splitlines()
    assert after[:3] == lines[:3] and len(after) == 5
    keys = [(r.case, r.label, r.trial) for r in read_finished_rows(results)]
    assert len(set(keys)) == 4
    assert len(list((out / "plans").iterdir())) == 2  # only the two rows run again
    assert "| astar | 2 | 4 |" in (out / "summary.md").read_text()


def test_a_dead_task_is_retried_once_then_recorded_as_failed(tmp_path, local_ray):
    attempts = tmp_path / "attempts"
    attempts.mkdir()

    def dying(job, config):
        """Trial 0 dies on its first attempt, trial 1 on every attempt, trial 2 never."""
        n = len(list(attempts.glob(f"t{job.trial}_*")))
        (attempts / f"t{job.trial}_{n}").touch()
        if job.trial == 1 or (job.trial == 0 and n == 0):
            os.kill(os.getpid(), signal.SIGKILL)
        return plan_job(job, config)

    jobs = benchmark_jobs([resolve_case("gen_4_a")], ["astar"], [None], 3, PlannerOptions())
    recorded = {}
    with RayExecutor(task=dying) as executor:
        executor.run(jobs, load_config(None),
                     lambda job, row, doc: recorded.setdefault(job.trial, (row, doc)))
    assert sorted(recorded) == [0, 1, 2]
    assert sorted(p.name for p in attempts.iterdir()) == ["t0_0", "t0_1", "t1_0", "t1_1",
                                                          "t2_0"]
    for trial in (0, 2):
        row, doc = recorded[trial]
        assert row.solved and row.valid and not row.error and doc["solved"]
    row, doc = recorded[1]
    assert doc is None and not row.solved and not row.valid and row.params == "{}"
    assert row.error.startswith("Ray task lost after 1 retry: ")
    assert (row.case, row.label, row.trial, row.seed) == ("gen_4_a", "astar", 1, 1)


def test_workers_beyond_every_node_are_refused(tmp_path, local_ray, capsys):
    out = tmp_path / "bench"
    assert main(["bench", "demo", "--planner", "astar", "--trials", "1", "--workers", "3",
                 "--executor", "ray", "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--workers" in err[0] and "3 CPUs" in err[0]
    assert not out.exists()


def test_executor_ray_without_ray_names_the_extra(tmp_path, monkeypatch, capsys):
    monkeypatch.setitem(sys.modules, "ray", None)  # as if not installed
    out = tmp_path / "bench"
    assert main(["bench", "demo", "--planner", "astar", "--trials", "1", "--executor", "ray",
                 "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "pip install -e '.[ray]'" in err[0]
    assert not out.exists()


def test_ray_address_needs_the_ray_executor(tmp_path, capsys):
    assert main(["bench", "demo", "--planner", "astar", "--ray-address", "auto",
                 "--out", str(tmp_path / "bench")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--ray-address" in err[0] and "--executor ray" in err[0]
