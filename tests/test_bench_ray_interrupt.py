"""Ctrl-C on a real ``remp-app bench --executor ray`` process: the tasks in flight are
cancelled, the command exits 130 and its results.csv keeps exactly the finished rows.

In a module of its own: no Ray instance of the test process is alive while the command
starts and stops its own. The command starts with SIGINT at its default disposition:
a test run started in the background by a non-interactive shell (``cmd &``, as CI may
be) ignores SIGINT, children inherit that, and a Python started that way never turns
SIGINT into KeyboardInterrupt (the command then ran on, and the test timed out)."""
from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from app.bench.ray_executor import LOOPBACK_ENV
from app.bench.results import read_finished_rows

# Ray reads this when it is imported: the instances of these tests use loopback only.
os.environ.setdefault(LOOPBACK_ENV, "0")

#: Wall seconds allowed for the benchmark to write its first rows or to stop (generous:
#: under load, starting and shutting down a local Ray instance takes tens of seconds).
PROCESS_TIMEOUT_S = 300.0
REPO = Path(__file__).resolve().parents[1]


def _default_sigint() -> None:
    """In the child before exec: SIGINT back to its default (see the module docstring)."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def test_ctrl_c_on_the_command_keeps_the_rows_written(tmp_path):
    """A real ``remp-app bench --executor ray`` (its own local instance) gets SIGINT after
    its HBFS rows are written, while PMMR tasks that cannot end soon are in flight
    (``pmmr:paper``, whose steps never end early on a complete plan, at demo's sound bound of
    5 actions, the lowest limit accepted, and 10^8 simulations per step): it
    exits 130 and its results.csv holds exactly the finished rows, ready for --resume."""
    pytest.importorskip("ray")
    out = tmp_path / "bench"
    code = "import sys; from app.cli import main; raise SystemExit(main(sys.argv[1:]))"
    proc = subprocess.Popen(
        [sys.executable, "-c", code, "bench", "demo", "--planner", "hbfs,pmmr:paper",
         "--restarts", "1", "--iterations", "100000000", "--budget", "100000",
         "--max-actions", "5",
         "--trials", "2", "--executor", "ray", "--out", str(out)],
        preexec_fn=_default_sigint,
        stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, cwd=REPO)
    results = out / "results.csv"
    deadline = time.monotonic() + PROCESS_TIMEOUT_S
    while time.monotonic() < deadline and proc.poll() is None:
        if results.exists() and len(results.read_text().splitlines()) >= 3:
            break
        time.sleep(0.1)
    assert proc.poll() is None, proc.stderr.read().decode()[-2000:]
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=PROCESS_TIMEOUT_S)
    assert proc.returncode == 130, err.decode()[-2000:]
    assert "interrupted" in err.decode()
    rows = read_finished_rows(results)
    assert sorted((r.label, r.trial) for r in rows) == [("hbfs", 0), ("hbfs", 1)]
    assert sorted(p.name for p in (out / "plans").iterdir()) == ["demo__hbfs__t0.json",
                                                                 "demo__hbfs__t1.json"]
    assert not (out / "summary.md").exists()
