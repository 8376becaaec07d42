"""Recovery from faults in the run loop (``app.run.recovery``) and ``run --inject`` on the
simulator: every injected fault is a ``fault`` event followed by its ``recovery``; the
bounds of the ``recovery:`` section end a run that keeps failing."""
from __future__ import annotations

import json

import numpy as np
import pytest

from app.cli import main
from app.run.fault_injection import Injector, parse_inject
from app.run.recovery import Recovery, RecoveryFailed, RecoveryPolicy, fault_kind
from planning.errors import BadInputError
from robot.errors import (ConnectionLostError, EnvelopeViolation, JointLimitError,
                          ObjectDroppedError, ProtectiveStopError, RobotFault, SuctionLostError,
                          SuctionMissError, UnexpectedCollisionError)

#: No waiting in tests: the waits are wall-clock on a real cell.
NO_WAIT = "recovery:\n  backoff_s: 0.0\n  backoff_max_s: 0.0\n  protective_stop_wait_s: 0.0\n"


def _events(run_dir):
    return [json.loads(line) for line in (run_dir / "events.jsonl").read_text().splitlines()]


def _config(tmp_path, text=NO_WAIT):
    path = tmp_path / "config.yaml"
    path.write_text(text)
    return str(path)


# -- classification and policy ---------------------------------------------------------
@pytest.mark.parametrize("fault, kind", [
    (SuctionMissError("no vacuum"), "suction_miss"),
    (ObjectDroppedError("fell"), "drop"),
    (SuctionLostError("slipped"), "drop"),
    (ProtectiveStopError("stop"), "protective_stop"),
    (ConnectionLostError("gone"), "disconnect"),
    (UnexpectedCollisionError("hit"), "collision"),
    (EnvelopeViolation("p", 2, "movel(...)", "too fast"), "envelope"),
    (JointLimitError("elbow_joint commanded to 3.2 rad"), "joint_limit"),
    (RobotFault("program x: script error at line 3, column 1: bad"), "script_error"),
    (RobotFault("something else"), "robot_fault"),
])
def test_faults_are_classified_by_type(fault, kind):
    assert fault_kind(fault) == kind


def test_backoff_doubles_up_to_its_limit():
    p = RecoveryPolicy(backoff_s=0.5, backoff_max_s=3.0)
    assert [p.backoff(k) for k in (1, 2, 3, 4)] == [0.5, 1.0, 2.0, 3.0]


@pytest.mark.parametrize("text, field", [
    ("recovery:\n  backoff_s: 2.0\n  backoff_max_s: 1.0\n", "recovery.backoff_max_s"),
    ("recovery:\n  off_pose_m: 0\n", "recovery.off_pose_m"),
    ("recovery:\n  retries_per_action: -1\n", "recovery.retries_per_action"),
    ("recovery:\n  retry: 3\n", "recovery.retry"),
])
def test_bad_recovery_settings_name_the_field(tmp_path, capsys, text, field):
    code = main(["run", "--robot", "sim", "--config", _config(tmp_path, text),
                 "--out", str(tmp_path / "run")])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1 and field in err[0]
    assert not (tmp_path / "run").exists()


class FakeCell:
    """A controller-driven robot for the recovery steps alone: counts what it is asked."""

    name = "fake"

    def __init__(self, reconnect_failures=0, stopped=False):
        self.calls = []
        self.reconnect_failures = reconnect_failures
        self.protective_stopped = stopped

    def stop(self):
        self.calls.append("stop")

    def retreat(self):
        self.calls.append("retreat")
        return 0.5

    def unlock_protective_stop(self):
        self.calls.append("unlock")
        self.protective_stopped = False

    def reconnect(self):
        self.calls.append("reconnect")
        if self.reconnect_failures > 0:
            self.reconnect_failures -= 1
            raise ConnectionLostError("connection refused")

    def controller_state(self):
        return {"robot_mode": "RUNNING", "protective_stopped": self.protective_stopped,
                "program_running": False}


class Clock:
    """A fake wall clock that the fake sleep advances."""

    def __init__(self):
        self.t = 0.0

    def sleep(self, s):
        self.t += s

    def __call__(self):
        return self.t


def _recovery(robot, **policy):
    events, clock = [], Clock()
    rec = Recovery(RecoveryPolicy(**policy), robot,
                   lambda name, **f: events.append({"event": name, **f}),
                   sleep=clock.sleep, clock=clock)
    return rec, events, clock


def test_a_protective_stop_waits_unlocks_stops_and_retreats():
    robot = FakeCell(stopped=True)
    rec, events, clock = _recovery(robot, protective_stop_wait_s=5.5)
    rec.handle("protective_stop", 1, "stop")
    assert robot.calls == ["unlock", "stop", "retreat"]
    assert clock.t == pytest.approx(5.5)
    assert events[-1]["outcome"] == "replanned" and events[-1]["attempt"] == 1
    assert rec.robot_time_s == pytest.approx(0.5)


def test_a_second_protective_stop_in_the_same_action_ends_the_run():
    rec, events, _ = _recovery(FakeCell())
    rec.handle("protective_stop", 3, "stop")
    rec.handle("protective_stop", 4, "stop")  # another action: recovered again
    with pytest.raises(RecoveryFailed, match="second protective stop in action 4"):
        rec.handle("protective_stop", 4, "stop")
    assert [e["outcome"] for e in events] == ["replanned", "replanned", "gave_up"]


def test_reconnect_attempts_back_off_then_check_the_controller():
    robot = FakeCell(reconnect_failures=2, stopped=True)
    rec, events, clock = _recovery(robot, backoff_s=1.0, backoff_max_s=10.0,
                                   protective_stop_wait_s=0.0)
    rec.handle("disconnect", 0, "gone")
    assert robot.calls == ["reconnect"] * 3 + ["unlock", "stop", "retreat"]
    assert clock.t == pytest.approx(1.0 + 2.0 + 4.0)  # the three backoffs
    assert [e["outcome"] for e in events] == ["retried", "retried", "replanned"]
    assert [e["attempt"] for e in events[:2]] == [1, 2]


def test_reconnecting_gives_up_after_the_timeout():
    robot = FakeCell(reconnect_failures=100)
    rec, events, clock = _recovery(robot, backoff_s=1.0, backoff_max_s=4.0,
                                   reconnect_timeout_s=20.0)
    with pytest.raises(RecoveryFailed, match="reconnect_timeout_s"):
        rec.handle("disconnect", 0, "gone")
    assert events[-1]["outcome"] == "gave_up"
    assert clock.t <= 20.0 and robot.calls.count("reconnect") >= 4


def test_retries_per_action_and_per_run_bound_the_recoveries():
    rec, events, _ = _recovery(FakeCell(), retries_per_action=2, retries_per_run=3)
    rec.handle("suction_miss", 0, "x")
    rec.handle("drop", 0, "x")
    with pytest.raises(RecoveryFailed, match="retries_per_action"):
        rec.handle("suction_miss", 0, "x")
    rec.handle("off_pose", 1, "x")
    with pytest.raises(RecoveryFailed, match="retries_per_run"):
        rec.handle("suction_miss", 2, "x")


def test_faults_that_may_be_bugs_are_never_retried():
    robot = FakeCell()
    rec, events, _ = _recovery(robot)
    with pytest.raises(RecoveryFailed, match="may be a bug"):
        rec.handle("collision", 0, "hit")
    assert robot.calls == [] and events[-1]["outcome"] == "gave_up"
    with pytest.raises(RecoveryFailed, match="retry_collisions"):
        rec.handle("collision", 1, "hit")


def test_collisions_are_recovered_when_the_policy_says_so():
    robot = FakeCell()
    rec, events, _ = _recovery(robot, retry_collisions=True, retries_per_action=1)
    rec.handle("collision", 0, "the arm's camera hit 'tower0'")
    assert robot.calls == ["stop", "retreat"] and events[-1]["outcome"] == "replanned"
    with pytest.raises(RecoveryFailed, match="retries_per_action"):
        rec.handle("collision", 0, "again")
    with pytest.raises(RecoveryFailed, match="may be a bug"):
        rec.handle("envelope", 1, "too fast")


# -- --inject ------------------------------------------------------------------------
def test_inject_values_parse():
    spec = parse_inject("suction_miss@1, nudge@4")
    assert spec.at == {1: "suction_miss", 4: "nudge"} and spec.probability is None
    assert parse_inject("random:0.2").probability == 0.2


@pytest.mark.parametrize("text", ["suction_miss", "melt@2", "drop@0", "drop@x",
                                  "drop@2,nudge@2", "random:1.5", "random:abc", "random:nan"])
def test_bad_inject_values_are_refused(text):
    with pytest.raises(BadInputError, match="--inject"):
        parse_inject(text)


@pytest.mark.parametrize("robot, text, says", [
    ("sim", "protective_stop@1", "cannot inject 'protective_stop'"),
    ("ur5e", "random:0.1", "cannot inject faults"),
])
def test_inject_is_checked_against_the_backend_before_anything_runs(tmp_path, capsys, robot,
                                                                    text, says):
    code = main(["run", "--robot", robot, "--inject", text, "--out", str(tmp_path / "run")])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1 and says in err[0] and "--inject" in err[0]
    assert not (tmp_path / "run").exists()


def test_random_injection_is_seeded():
    class Arms:
        name, injectable = "x", ("suction_miss", "drop", "nudge")

        def __init__(self):
            self.armed = []

        def inject(self, kind, rng):
            self.armed.append((kind, float(rng.random())))

    runs = []
    for _ in range(2):
        robot = Arms()
        injector = Injector(parse_inject("random:0.3"), robot, seed=7)
        kinds = [injector.arm(k) for k in range(1, 61)]
        runs.append((kinds, robot.armed))
    assert runs[0] == runs[1]
    faults = [k for k in runs[0][0] if k]
    assert 8 <= len(faults) <= 30 and set(faults) == {"suction_miss", "drop", "nudge"}
    other = Injector(parse_inject("random:0.3"), Arms(), seed=8)
    assert [other.arm(k) for k in range(1, 61)] != runs[0][0]
    # every case of a benchmark (one seed) meets its own faults
    case_b = Injector(parse_inject("random:0.3"), Arms(), seed=7, case_name="case_b")
    assert [case_b.arm(k) for k in range(1, 61)] != runs[0][0]


# -- end to end on the simulator -----------------------------------------------------
def _sim_run(tmp_path, inject, *extra, case="gen_4_a"):
    out = tmp_path / "run"
    code = main(["run", "--robot", "sim", "--case", case, "--perception", "truth",
                 "--no-images", "--inject", inject, "--config", _config(tmp_path),
                 "--out", str(out), *extra])
    return code, json.loads((out / "summary.json").read_text()), _events(out)


def _fault_then_recovery(events):
    """Each fault event is followed (before the next action starts) by its recovery."""
    pairs = []
    for k, e in enumerate(events):
        if e["event"] == "fault":
            after = next(x for x in events[k + 1:] if x["event"] in ("recovery", "action_started"))
            assert after["event"] == "recovery" and after["kind"] == e["kind"]
            pairs.append((e, after))
    return pairs


@pytest.mark.parametrize("inject, kind", [("suction_miss@1", "suction_miss"),
                                          ("drop@2", "drop"),
                                          ("nudge@1", "off_pose")])
def test_each_sim_fault_is_recovered_and_the_case_solved(tmp_path, inject, kind):
    code, summary, events = _sim_run(tmp_path, inject)
    assert code == 0 and summary["solved"]
    pairs = _fault_then_recovery(events)
    assert len(pairs) == 1
    fault, recovery = pairs[0]
    assert fault["kind"] == kind and fault["injected"] == inject.split("@")[0]
    assert recovery["outcome"] == "replanned"
    assert summary["faults"] == {"count": 1, "recovered": 1, "by_kind": {kind: 1}}
    assert summary["injected"]["count"] == 1 and summary["injected"]["detected"] == 1
    # the failed attempt is not an executed action; every finished action is distinct
    finished = [e for e in events if e["event"] == "action_finished"]
    assert len(finished) == summary["actions"]
    assert sorted(e["index"] for e in finished) == list(range(summary["actions"]))
    started = [e for e in events if e["event"] == "action_started"]
    assert summary["attempts"] == len(started) == summary["actions"] + (kind != "off_pose")
    # the loop plans from what it sees: an observation after the fault (an off_pose
    # fault is found by the observation itself)
    if kind == "off_pose":
        assert events[events.index(fault) - 1]["event"] == "observation"
    else:
        k = events.index(recovery)
        assert next(e["event"] for e in events[k + 1:]
                    if e["event"] in ("observation", "plan")) == "observation"


def test_a_dropped_object_falls_on_free_table_and_stays_upright(tmp_path):
    from planning.case_io import resolve_case

    code, summary, events = _sim_run(tmp_path, "drop@2")
    recovery = next(e for e in events if e["event"] == "recovery")
    case = resolve_case("gen_4_a")
    poses = np.array([recovery["true_poses"][n] for n in case.names])
    # a valid table: no two footprints overlap where the object landed
    from planning.validator import validate_actions
    assert validate_actions(case, [], start=poses).valid


def test_replan_never_verifies_every_action_and_replans_on_a_miss(tmp_path):
    code, summary, events = _sim_run(tmp_path, "nudge@2", "--replan", "never")
    assert code == 0 and summary["solved"]
    plans = [e for e in events if e["event"] == "plan"]
    assert len(plans) == 2  # the first plan, and one after the nudge was seen
    fault = next(e for e in events if e["event"] == "fault")
    assert fault["kind"] == "off_pose" and fault["injected"] == "nudge"
    assert events.index(fault) < events.index(plans[1])


def test_faults_beyond_the_bounds_end_the_run_with_recovery_failed(tmp_path):
    out = tmp_path / "run"
    config = _config(tmp_path, NO_WAIT + "  retries_per_action: 1\n")
    code = main(["run", "--robot", "sim", "--case", "gen_4_a", "--perception", "truth",
                 "--no-images", "--inject", "suction_miss@1,suction_miss@2", "--config", config,
                 "--out", str(out)])
    summary = json.loads((out / "summary.json").read_text())
    assert code == 3 and summary["stop_reason"] == "recovery_failed"
    assert "retries_per_action" in summary["error"] and "SuctionMissError" in summary["error"]
    outcomes = [e["outcome"] for e in _events(out) if e["event"] == "recovery"]
    assert outcomes == ["replanned", "gave_up"]
