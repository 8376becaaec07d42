"""``remp-app run --resume RUN_DIR``: a run killed with SIGKILL (a real process, at several
points) goes on from what its events.jsonl says finished; no finished action runs again,
and the summary covers the whole run."""
from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from app.cli import main
from app.exit_codes import EXIT_BAD_INPUT

#: The run of these tests (a 4-object packaged case, simulator poses for speed).
RUN = ["run", "--robot", "sim", "--case", "gen_4_a", "--perception", "truth", "--no-images"]
#: Wall seconds allowed for the killed run to reach the kill point.
KILL_POINT_TIMEOUT_S = 120.0


def _events(run_dir: Path) -> list[dict]:
    out = []
    for line in (run_dir / "events.jsonl").read_text().splitlines():
        try:
            out.append(json.loads(line))
        except ValueError:
            pass            # the line being written when the process was killed
    return out


def _kill_when(run_dir: Path, reached, extra=()) -> list[dict]:
    """Start the run (with ``extra`` arguments) in a process of its own and SIGKILL it
    once ``reached(events)``."""
    code = "import sys; from app.cli import main; raise SystemExit(main(sys.argv[1:]))"
    proc = subprocess.Popen([sys.executable, "-c", code, *RUN, *extra, "--out", str(run_dir)],
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                            cwd=Path(__file__).resolve().parents[1])
    deadline = time.monotonic() + KILL_POINT_TIMEOUT_S
    try:
        while time.monotonic() < deadline and proc.poll() is None:
            if (run_dir / "events.jsonl").exists() and reached(_events(run_dir)):
                break
            time.sleep(0.02)
        assert proc.poll() is None, "the run ended before the kill point"
    finally:
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait()
    assert not (run_dir / "summary.json").exists()
    return _events(run_dir)


def _finished(events: list[dict]) -> list[int]:
    return [e["index"] for e in events if e["event"] == "action_finished"]


KILL_POINTS = {
    # before any action: only the start and the first observation or plan are written
    "before_any_action": ((), lambda ev: any(e["event"] == "plan" for e in ev)),
    # between actions: the first one finished
    "after_an_action": ((), lambda ev: len(_finished(ev)) >= 1),
    # in the middle of the second action (started, not finished)
    "during_an_action": ((), lambda ev: sum(e["event"] == "action_started" for e in ev) >= 2),
    # while the loop recovers from a missed seal in the second action
    "during_a_recovery": (("--inject", "suction_miss@2"),
                          lambda ev: any(e["event"] == "fault" for e in ev)),
    # after a dropped object was recovered and two more actions finished
    "after_a_recovery": (("--inject", "drop@2"),
                         lambda ev: any(e["event"] == "recovery" for e in ev)
                         and len(_finished(ev)) >= 3),
}


@pytest.mark.parametrize("point", sorted(KILL_POINTS))
def test_a_killed_run_resumes_without_repeating_an_action(tmp_path, point):
    run_dir = tmp_path / "run"
    extra, reached = KILL_POINTS[point]
    before = _kill_when(run_dir, reached, extra)
    kept = _finished(before)
    robot_before = max(e["robot_time_s"] for e in before)
    assert main(["run", "--resume", str(run_dir), "--no-images"]) == 0
    events = _events(run_dir)
    finished = _finished(events)
    # every action index once, in order: nothing finished before the kill ran again
    assert finished == list(range(len(finished)))
    assert finished[:len(kept)] == kept
    resume = [e for e in events if e["event"] == "resumed"]
    assert len(resume) == 1 and resume[0]["actions_kept"] == len(kept)
    summary = json.loads((run_dir / "summary.json").read_text())
    assert summary["solved"] and summary["stop_reason"] == "solved"
    assert summary["actions"] == len(finished)
    assert summary["robot_time_s"] >= robot_before
    assert summary["planner"] == "astar" and summary["perception"] == "truth"
    # faults recorded before the kill count in the whole run's summary
    faults_before = sum(e["event"] == "fault" for e in before)
    assert summary["faults"]["count"] >= faults_before
    if extra:
        assert faults_before >= 1


def test_resume_refuses_a_finished_run_and_a_directory_without_a_run(tmp_path, capsys):
    run_dir = tmp_path / "run"
    assert main([*RUN, "--out", str(run_dir)]) == 0
    assert main(["run", "--resume", str(run_dir)]) == EXIT_BAD_INPUT
    assert "nothing to resume" in capsys.readouterr().err
    empty = tmp_path / "empty"
    empty.mkdir()
    assert main(["run", "--resume", str(empty)]) == EXIT_BAD_INPUT
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "no case.yaml" in err[0]
