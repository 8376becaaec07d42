"""Recovery from robot faults in the percept-plan-act loop (the ``recovery:`` section).

A fault is classified by :func:`fault_kind`. The kinds in ``RECOVERABLE`` are recovered
by :class:`Recovery` within the bounds of a :class:`RecoveryPolicy`, then the loop
re-observes and plans again from what it sees:

- ``suction_miss`` (the cup did not seal, the object was not lifted: the simulator's
  seal check, or the UR5e's vacuum input before the lift) and ``drop`` (the object fell,
  the seal broke: in the simulator, or the UR5e's vacuum input lost during the carry,
  the program stopped there): stop, cup off, retreat straight up, wait the backoff;
- ``off_pose`` (the observation after an action shows an object far from where the
  robot believes it: a slip, a nudge, a seal that gripped nothing or a drop on a UR5e
  without a vacuum input, ``ur5e.vacuum_input``): nothing to do on the robot;
- ``protective_stop``: on an arm whose stops want a person (the UR5e backends,
  ``protective_stops_want_a_person``) the run ends (:class:`PersonNeeded`: a robot
  fault whose message says what the cup holds and what to check), unless
  ``unlock_protective_stops``; even then a second stop in the run, a stop whose report
  points at a collision or a force limit, or one with the cup on (or in an unknown
  state) ends it, the arm left stopped and the vacuum on. Otherwise (the simulator's
  cells, and the UR5e with ``unlock_protective_stops``): wait ``protective_stop_wait_s``
  (a real controller refuses the unlock during its first 5 s), unlock through the
  dashboard, stop, retreat; a second protective stop in the same action ends the run;
- ``disconnect``: reconnect with exponential backoff until ``reconnect_timeout_s``, check
  the robot mode and the program state the controller reports (unlock a protective stop,
  stop a program still running), stop, retreat.

Everything else (an unexpected collision, a script or protocol error, an envelope
violation, a pose out of reach, an object off the table) is not retried (it may be a
bug): the run stops safely with its reason. Every fault is a ``fault`` event and every
recovery attempt a ``recovery`` event (``../shared/spec/outputs.md``): ``outcome`` is
``replanned`` (recovered; the loop plans from the next observation), ``retried`` (a
reconnect attempt failed and another follows) or ``gave_up`` (the run ends,
``stop_reason: recovery_failed``, or ``robot_fault`` for the kinds never retried).
"""
from __future__ import annotations

import time
from collections import Counter
from dataclasses import dataclass
from typing import Callable

from planning.errors import SettingError
from robot.errors import (ConnectionLostError, EnvelopeViolation, JointLimitError,
                          NoIKSolutionError, ObjectDroppedError, ObjectLeftWorkspaceError,
                          ProtectiveStopError, ProtocolError, RobotFault, SuctionLostError,
                          SuctionMissError, UnexpectedCollisionError)

#: Fault kinds the loop recovers from.
RECOVERABLE = frozenset({"suction_miss", "drop", "off_pose", "protective_stop", "disconnect"})

#: Exception class -> fault kind, most specific first.
_KINDS: tuple[tuple[type, str], ...] = (
    (SuctionMissError, "suction_miss"),
    (ObjectDroppedError, "drop"),
    (SuctionLostError, "drop"),
    (ProtectiveStopError, "protective_stop"),
    (ConnectionLostError, "disconnect"),
    (UnexpectedCollisionError, "collision"),
    (EnvelopeViolation, "envelope"),
    (JointLimitError, "joint_limit"),
    (NoIKSolutionError, "unreachable"),
    (ObjectLeftWorkspaceError, "left_workspace"),
    (ProtocolError, "protocol"),
)


def fault_kind(fault: RobotFault) -> str:
    """The kind of ``fault``: one of ``RECOVERABLE``, or ``collision``, ``envelope``,
    ``unreachable``, ``joint_limit``, ``left_workspace``, ``protocol``, ``script_error`` (the controller
    refused or aborted a program) or ``robot_fault`` (anything else)."""
    for cls, kind in _KINDS:
        if isinstance(fault, cls):
            return kind
    if "script error" in fault.reason or "runtime" in fault.reason.lower():
        return "script_error"
    return "robot_fault"


@dataclass(frozen=True)
class RecoveryPolicy:
    """The ``recovery:`` section: how hard the loop tries before it stops.

    Attributes:
        enabled: recover at all (``false``: every fault ends the run, as before).
        retries_per_action: recoveries allowed for faults of one action (the faults met
            while the run's k-th action is attempted, its observation included).
        retries_per_run: recoveries allowed in the whole run.
        backoff_s: wait (s) before the first retry after a fault; doubled for every
            further retry of the same action, and for every reconnect attempt.
        backoff_max_s: the longest such wait (s).
        protective_stop_wait_s: wait (s) after a protective stop before the unlock.
        reconnect_timeout_s: how long (s) reconnect attempts go on before the run stops.
        off_pose_m, off_pose_deg: an object observed farther than this (m, or degrees
            modulo its symmetry) from where the robot believes it is an ``off_pose``
            fault.
        retry_collisions: recover from a ``collision`` too (stop, retreat, re-observe,
            replan; the simulator names the arm's link and what it hit). Off by
            default: the 2-D planners would likely plan the same motion again, and on a
            real arm a collision wants a person.
        unlock_protective_stops: on the UR5e backends, unlock a protective stop through
            the dashboard and go on (the first one in a run, whose report names no
            collision or force limit, with the cup off). Off by default: a protective
            stop ends the run and waits for a person.
    """

    enabled: bool = True
    retries_per_action: int = 2
    retries_per_run: int = 10
    backoff_s: float = 0.5
    backoff_max_s: float = 8.0
    protective_stop_wait_s: float = 5.5
    reconnect_timeout_s: float = 60.0
    off_pose_m: float = 0.02
    off_pose_deg: float = 10.0
    retry_collisions: bool = False
    unlock_protective_stops: bool = False

    def __post_init__(self):
        if self.backoff_max_s < self.backoff_s:
            raise SettingError("backoff_max_s", f"{self.backoff_max_s} is below "
                                       f"backoff_s {self.backoff_s}")
        for name in ("off_pose_m", "off_pose_deg"):
            if not getattr(self, name) > 0.0:
                raise SettingError(name, f"expected a number > 0, got "
                                           f"{getattr(self, name)!r}")

    def backoff(self, retry: int) -> float:
        """Wait (s) before retry number ``retry`` (1-based)."""
        return min(self.backoff_max_s, self.backoff_s * 2.0 ** max(0, retry - 1))


class RecoveryFailed(Exception):
    """The run must stop: recovery gave up (``message`` says why)."""


class PersonNeeded(RecoveryFailed):
    """A protective stop that wants a person: the run ends as a robot fault
    (``stop_reason: robot_fault``), the message saying what the cup holds and what the
    operator should check."""


#: What the message says of the cup, by :meth:`robot.ur.backend.UR5eRobot.cup_state`.
CUP_WORDS = {
    "on": "the vacuum is kept on: whatever the cup holds stays on it where the arm "
          "stopped, left for you (support it before switching the suction output off "
          "on the pendant)",
    "off": "the cup is off: it holds nothing",
    "unknown": "the cup's state is unknown and its vacuum was not switched off: if it "
               "holds an object, support it before switching the suction output off",
}


class Recovery:
    """Carries out a :class:`RecoveryPolicy` on one robot for one episode.

    Args:
        policy: the bounds and waits.
        robot: the backend; its optional ``retreat``, ``unlock_protective_stop``,
            ``reconnect`` and ``controller_state`` (:mod:`robot.interface`) are used
            where it has them.
        record: ``record(event_name, **fields)`` writes one event (the run recorder).
        after: fields added to a successful recovery's event (the loop gives the
            simulator's true poses there, for ``run --resume``), or ``None``.
        sleep, clock: wall-clock wait and time (s); tests pass fakes.
    """

    def __init__(self, policy: RecoveryPolicy, robot, record: Callable[..., dict],
                 after: Callable[[], dict] | None = None,
                 sleep: Callable[[float], None] = time.sleep,
                 clock: Callable[[], float] = time.monotonic):
        self.policy = policy
        self.robot = robot
        self.record = record
        self.after = after
        self.sleep = sleep
        self.clock = clock
        self.per_action: Counter = Counter()
        self.stops_per_action: Counter = Counter()
        #: protective stops met in the run
        self.stops = 0
        self.recovered = 0
        #: robot seconds the recovery motions took (retreats), and seconds waited
        self.robot_time_s = 0.0
        self.wait_s = 0.0

    # -- the one entry point -------------------------------------------------------
    def retries(self, kind: str) -> bool:
        """Whether faults of ``kind`` are recovered under this policy (``RECOVERABLE``,
        and ``collision`` with ``retry_collisions``; none when recovery is off)."""
        p = self.policy
        return p.enabled and (kind in RECOVERABLE
                              or (kind == "collision" and p.retry_collisions))

    def handle(self, kind: str, index: int, message: str, report: dict | None = None,
               learned: dict | None = None) -> None:
        """Recover from a fault of ``kind`` met in action ``index`` (0-based), or raise
        :class:`RecoveryFailed`. ``report``: a protective stop's report from the
        controller (``safety_mode``, ``messages``, ``contact``), where the backend has
        one. ``learned``: what the loop changes before it plans again, for a fault with
        a deterministic cause (:mod:`app.run.lessons`), recorded in the ``recovery``
        event. Writes the ``recovery`` event(s); the caller has written the ``fault``
        event and re-observes afterwards."""
        p = self.policy
        if kind == "protective_stop":
            self.stops += 1
            self._person_check(index, report)
        if not self.retries(kind):
            why = ("recovery is off (recovery.enabled: false)" if not p.enabled
                   else "not retried: it may be a bug" + (
                       " (recovery.retry_collisions: true replans after a collision)"
                       if kind == "collision" else ""))
            self._event(kind, index, 1, "gave_up", [], 0.0, reason=why)
            raise RecoveryFailed(why)
        self.per_action[index] += 1
        attempt = self.per_action[index]
        if attempt > p.retries_per_action:
            why = (f"{attempt} faults in action {index} (recovery.retries_per_action = "
                   f"{p.retries_per_action})")
            self._event(kind, index, attempt, "gave_up", [], 0.0, reason=why)
            raise RecoveryFailed(why)
        if self.recovered >= p.retries_per_run:
            why = f"{self.recovered} recoveries in this run (recovery.retries_per_run)"
            self._event(kind, index, attempt, "gave_up", [], 0.0, reason=why)
            raise RecoveryFailed(why)
        if kind == "protective_stop":
            self.stops_per_action[index] += 1
            if self.stops_per_action[index] > 1:
                why = f"a second protective stop in action {index}"
                self._event(kind, index, attempt, "gave_up", [], 0.0, reason=why)
                raise RecoveryFailed(why)
        t0 = self.clock()
        steps: list[str] = []
        try:
            if kind == "disconnect":
                steps += self._reconnect(index)
            elif kind == "protective_stop":
                steps += self._unlock()
            if kind != "off_pose":
                steps += self._make_safe()
                if kind in ("suction_miss", "drop"):
                    steps.append(self._wait(p.backoff(attempt), "backoff"))
        except RobotFault as exc:
            why = f"the recovery failed: {type(exc).__name__}: {exc.one_line()}"
            self._event(kind, index, attempt, "gave_up", steps, self.clock() - t0, reason=why)
            raise RecoveryFailed(why) from None
        self.recovered += 1
        self._event(kind, index, attempt, "replanned", steps, self.clock() - t0,
                    **({"learned": learned} if learned else {}),
                    **(self.after() if self.after is not None else {}))

    def give_up(self, kind: str, index: int, reason: str, **fields) -> None:
        """End the run after a fault that nothing left would change (a seal refused at
        every point with margin, :mod:`app.run.lessons`): stop, cup off, retreat where
        the robot can, a ``gave_up`` event with ``reason``, then :class:`RecoveryFailed`."""
        t0 = self.clock()
        try:
            steps = self._make_safe()
        except RobotFault as exc:
            steps = [f"the retreat failed: {type(exc).__name__}: {exc.one_line()}"]
        self._event(kind, index, self.per_action[index] + 1, "gave_up", steps,
                    self.clock() - t0, reason=reason, **fields)
        raise RecoveryFailed(reason)

    def _person_check(self, index: int, report: dict | None) -> None:
        """On an arm whose protective stops want a person, raise :class:`PersonNeeded`
        (after its ``gave_up`` event) unless this stop may be unlocked: the policy allows
        it, it is the run's first, its report names no collision or force limit and the
        cup is off."""
        if not getattr(self.robot, "protective_stops_want_a_person", False):
            return
        cup = getattr(self.robot, "cup_state", lambda: "unknown")()
        messages = list((report or {}).get("messages") or [])
        if not self.policy.unlock_protective_stops:
            why = "a protective stop wants a person (recovery.unlock_protective_stops: false)"
        elif self.stops > 1:
            why = f"protective stop {self.stops} in this run wants a person"
        elif (report or {}).get("contact"):
            why = "the controller's report points at a collision or a force limit"
        elif cup != "off":
            why = "the protective stop came with the cup on: the object is not released here"
        else:
            return
        cause = "the pendant's log" + ("" if messages else "; no error message was received")
        text = (f"{why}; the arm is left stopped and {CUP_WORDS.get(cup, CUP_WORDS['unknown'])}. "
                f"Check what stopped it ({cause}), that nothing is trapped or damaged and "
                f"the cell is clear; then unlock the stop on the pendant and run again "
                f"(run --resume RUN_DIR goes on)")
        self._event("protective_stop", index, self.per_action[index] + 1, "gave_up", [], 0.0,
                    reason=why, cup=cup, **({"report": report} if report else {}))
        raise PersonNeeded(text)

    # -- steps ---------------------------------------------------------------------
    def _event(self, kind, index, attempt, outcome, steps, seconds, **extra) -> None:
        self.record("recovery", kind=kind, index=index, attempt=attempt, outcome=outcome,
                    steps=list(steps), seconds=float(seconds), **extra)

    def _wait(self, seconds: float, label: str) -> str:
        if seconds > 0:
            self.sleep(seconds)
            self.wait_s += seconds
        return f"{label} {seconds:.1f} s"

    def _make_safe(self) -> list[str]:
        """Stop, cup off, retreat straight up (where the robot can)."""
        self.robot.stop()
        steps = ["stopped, suction off"]
        retreat = getattr(self.robot, "retreat", None)
        if retreat is not None:
            seconds = float(retreat() or 0.0)
            self.robot_time_s += seconds
            steps.append(f"retreated {seconds:.2f} s")
        return steps

    def _unlock(self) -> list[str]:
        unlock = getattr(self.robot, "unlock_protective_stop", None)
        if unlock is None:
            raise RobotFault(f"robot '{self.robot.name}' cannot unlock a protective stop")
        steps = [self._wait(self.policy.protective_stop_wait_s, "waited")]
        unlock()
        steps.append("unlocked the protective stop")
        return steps

    def _reconnect(self, index: int) -> list[str]:
        """Reconnect attempts with backoff until the timeout; each failed one is a
        ``retried`` event. Then the controller's reported state is checked."""
        reconnect = getattr(self.robot, "reconnect", None)
        if reconnect is None:
            raise RobotFault(f"robot '{self.robot.name}' cannot reconnect")
        deadline = self.clock() + self.policy.reconnect_timeout_s
        tries = 0
        while True:
            tries += 1
            waited = self._wait(self.policy.backoff(tries), "backoff")
            try:
                reconnect()
                break
            except ConnectionLostError as exc:
                if self.clock() + self.policy.backoff(tries + 1) > deadline:
                    raise ConnectionLostError(
                        f"no connection after {tries} attempts in "
                        f"{self.policy.reconnect_timeout_s:.0f} s "
                        f"(recovery.reconnect_timeout_s): {exc.reason}") from None
                self.record("recovery", kind="disconnect", index=index, attempt=tries,
                            outcome="retried", steps=[waited], error=exc.one_line())
        steps = [f"reconnected after {tries} attempt{'s' if tries > 1 else ''}"]
        state = getattr(self.robot, "controller_state", lambda: {})()
        steps.append("controller: " + ", ".join(f"{k} {v}" for k, v in state.items()))
        if state.get("protective_stopped"):
            self.stops += 1
            self._person_check(index, None)
            steps += self._unlock()
        return steps
