"""``remp-app bench --resume OUT_DIR``: a benchmark killed midway (SIGKILL of a real
process) goes on from the rows its results.csv holds; none is run twice, none is lost."""
from __future__ import annotations

import csv
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from app.bench.jobs import COLUMNS
from app.cli import main

#: The benchmark of these tests: 2 cases x 1 planner x 3 trials = 6 rows.
CASES = ["demo", "gen_4_a"]
PLANNER = ["--planner", "hbfs", "--restarts", "1", "--trials", "3"]
ROWS = 6
#: Wall seconds allowed for the killed run to write its first rows.
FIRST_ROWS_TIMEOUT_S = 120.0


def _data_lines(path: Path) -> list[str]:
    lines = path.read_text().splitlines()
    return lines[1:]


def _keys(path: Path) -> list[tuple[str, str, str]]:
    return [(r["case"], r["label"], r["trial"]) for r in csv.DictReader(path.open())]


def _start(out: Path) -> subprocess.Popen:
    code = "import sys; from app.cli import main; raise SystemExit(main(sys.argv[1:]))"
    return subprocess.Popen([sys.executable, "-c", code, "bench", *CASES, *PLANNER,
                             "--out", str(out)], stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL, cwd=Path(__file__).resolve().parents[1])


@pytest.mark.parametrize("after_rows", [1, 3])
def test_a_killed_benchmark_resumes_where_it_stopped(tmp_path, after_rows):
    out = tmp_path / "bench"
    proc = _start(out)
    results = out / "results.csv"
    deadline = time.monotonic() + FIRST_ROWS_TIMEOUT_S
    while time.monotonic() < deadline and proc.poll() is None:
        if results.exists() and len(_data_lines(results)) >= after_rows:
            break
        time.sleep(0.05)
    assert proc.poll() is None, "the benchmark ended before it could be killed"
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    before = _data_lines(results)
    assert after_rows <= len(before) < ROWS
    assert main(["bench", *CASES, *PLANNER, "--resume", str(out)]) == 0
    after = _data_lines(results)
    assert len(after) == ROWS
    # the rows finished before the kill are kept as they were, not run again
    complete = [line for line in before if len(next(csv.reader([line]))) == len(COLUMNS)]
    assert after[:len(complete)] == complete
    keys = _keys(results)
    assert len(set(keys)) == ROWS
    assert (out / "summary.md").exists()
    # the same rows as a benchmark never killed (HBFS with one restart is deterministic),
    # apart from the wall-clock columns
    assert main(["bench", *CASES, *PLANNER, "--out", str(tmp_path / "whole")]) == 0
    assert _without_times(results) == _without_times(tmp_path / "whole" / "results.csv")


#: Columns that hold wall-clock times (they differ between any two runs).
TIME_COLUMNS = ("plan_time_s", "max_step_time_s")


def _without_times(path: Path) -> list[dict]:
    return [{k: v for k, v in row.items() if k not in TIME_COLUMNS}
            for row in csv.DictReader(path.open())]


def test_a_row_cut_short_is_run_again(tmp_path):
    out = tmp_path / "bench"
    assert main(["bench", "demo", "--planner", "hbfs", "--restarts", "1", "--trials", "2",
                 "--out", str(out)]) == 0
    results = out / "results.csv"
    lines = results.read_text().splitlines()
    # as if killed while writing the second row
    results.write_text("\n".join(lines[:2]) + "\n" + lines[2][:25])
    assert main(["bench", "demo", "--planner", "hbfs", "--restarts", "1", "--trials", "2",
                 "--resume", str(out)]) == 0
    after = results.read_text().splitlines()
    assert after[:2] == lines[:2] and len(after) == 3
    assert sorted(_keys(results)) == [("demo", "hbfs", "0"), ("demo", "hbfs", "1")]


def test_resume_without_results_is_bad_input(tmp_path, capsys):
    assert main(["bench", "demo", "--planner", "hbfs", "--resume", str(tmp_path / "none")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "no results.csv to resume from" in err[0]
