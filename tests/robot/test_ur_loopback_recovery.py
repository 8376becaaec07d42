"""Recovery over real sockets: ``run --robot ur5e-loopback --inject`` with the loopback
controller's own protective stop and dropped connection, a missed seal seen only by the
next observation, and a controller that does not come back. A protective stop wants a
person (the run ends) unless ``recovery.unlock_protective_stops``; even then a second one,
one that reports a collision and one with the cup on end it, the vacuum kept on."""
from __future__ import annotations

import json

import pytest

from app.cli import main
from app.run.recovery import Recovery, RecoveryFailed, RecoveryPolicy
from planning.case_io import resolve_case
from planning.cost import RobotTimeModel

NO_WAIT = "recovery:\n  backoff_s: 0.0\n  backoff_max_s: 0.0\n  protective_stop_wait_s: 0.0\n"
#: Unlocking allowed, and a loopback controller that accepts the unlock at once.
UNLOCK = NO_WAIT + "  unlock_protective_stops: true\nloopback:\n  unlock_lockout_s: 0.0\n"


def _run(tmp_path, inject, *extra, config_text=UNLOCK):
    config = tmp_path / "config.yaml"
    config.write_text(config_text)
    out = tmp_path / "run"
    code = main(["run", "--robot", "ur5e-loopback", "--case", "demo", "--perception", "truth",
                 "--no-images", "--inject", inject, "--config", str(config), "--out", str(out),
                 "--yes", *extra])
    events = [json.loads(line) for line in (out / "events.jsonl").read_text().splitlines()]
    return code, json.loads((out / "summary.json").read_text()), events


def test_a_protective_stop_and_a_dropped_connection_are_recovered(tmp_path):
    code, summary, events = _run(tmp_path, "protective_stop@2,disconnect@4")
    assert code == 0 and summary["solved"]
    faults = [e for e in events if e["event"] == "fault"]
    recoveries = [e for e in events if e["event"] == "recovery"]
    assert [f["kind"] for f in faults] == ["protective_stop", "disconnect"]
    assert [f["injected"] for f in faults] == ["protective_stop", "disconnect"]
    assert [r["outcome"] for r in recoveries] == ["replanned", "replanned"]
    assert "unlocked the protective stop" in recoveries[0]["steps"]
    assert any(s.startswith("reconnected") for s in recoveries[1]["steps"])
    assert any("program_running False" in s for s in recoveries[1]["steps"])
    assert summary["faults"] == {"count": 2, "recovered": 2,
                                 "by_kind": {"protective_stop": 1, "disconnect": 1}}
    # the two interrupted attempts are not executed actions
    assert summary["attempts"] == summary["actions"] + 2


def test_a_missed_seal_is_found_by_the_next_observation(tmp_path):
    """The loopback program has no vacuum check: the action finishes, the object stays,
    and the verification after it is what sees the miss."""
    code, summary, events = _run(tmp_path, "suction_miss@1")
    assert code == 0 and summary["solved"]
    fault = next(e for e in events if e["event"] == "fault")
    assert fault["kind"] == "off_pose" and fault["injected"] == "suction_miss"
    finished = next(e for e in events if e["event"] == "action_finished")
    assert finished["injected"]["kind"] == "suction_miss"
    assert finished["object"] in fault["objects"]


def test_a_protective_stop_ends_the_run_by_default(tmp_path):
    """The done-when check: ``--inject protective_stop@2`` on the default configuration is
    ``stop_reason: robot_fault`` (exit 3), the message saying what the cup holds and what
    to check; nothing is unlocked."""
    code, summary, events = _run(tmp_path, "protective_stop@2", config_text=NO_WAIT)
    assert code == 3 and summary["stop_reason"] == "robot_fault"
    error = summary["error"]
    assert error.startswith("ProtectiveStopError") and "unlock_protective_stops" in error
    assert "the cup is off" in error and "Check what stopped it" in error
    recovery = [e for e in events if e["event"] == "recovery"]
    assert [r["outcome"] for r in recovery] == ["gave_up"] and recovery[0]["cup"] == "off"
    assert recovery[0]["report"]["safety_mode"] == "PROTECTIVE_STOP"
    assert not recovery[0]["report"]["contact"]
    assert summary["faults"]["recovered"] == 0
    assert [e["event"] for e in events][-2:] == ["error", "stop"]


def test_the_unlock_is_refused_within_the_controllers_lockout(tmp_path):
    """The loopback refuses to unlock within ``loopback.unlock_lockout_s`` of the stop, as a
    real controller does for 5 s: unlocking after no wait fails the recovery."""
    config = NO_WAIT + "  unlock_protective_stops: true\nloopback:\n  unlock_lockout_s: 30.0\n"
    code, summary, events = _run(tmp_path, "protective_stop@2", config_text=config)
    assert code == 3 and summary["stop_reason"] == "recovery_failed"
    assert "Cannot unlock protective stop until 5s after occurrence" in summary["error"]


def test_a_second_protective_stop_in_a_run_ends_it_safely(tmp_path):
    code, summary, events = _run(tmp_path, "protective_stop@2,protective_stop@4")
    assert code == 3 and summary["stop_reason"] == "robot_fault"
    assert "protective stop 2 in this run wants a person" in summary["error"]
    assert [e["outcome"] for e in events if e["event"] == "recovery"] == ["replanned", "gave_up"]
    assert [e["event"] for e in events][-2:] == ["error", "stop"]


def test_a_controller_that_does_not_come_back_ends_the_run():
    from robot.ur.loopback_world import create

    robot = create(resolve_case("demo"), time_model=RobotTimeModel())
    try:
        robot.connect()
        robot.controller.close()  # the controller is gone: every reconnect is refused
        events = []
        recovery = Recovery(RecoveryPolicy(backoff_s=0.05, backoff_max_s=0.1,
                                           reconnect_timeout_s=0.5), robot,
                            lambda name, **f: events.append(f))
        with pytest.raises(RecoveryFailed, match="reconnect_timeout_s"):
            recovery.handle("disconnect", 0, "gone")
        assert [e["outcome"] for e in events][-1] == "gave_up"
        assert sum(e["outcome"] == "retried" for e in events) >= 2
    finally:
        robot.close()
