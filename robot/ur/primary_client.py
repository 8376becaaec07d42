"""Client of the primary interface (port 30001): the robot state, and URScript programs
run to completion with their failures reported.

:class:`PrimaryClient` owns one socket and one reader thread. The reader decodes every
message (:mod:`robot.ur.primary`): robot states update :attr:`PrimaryClient.state`,
robot messages are appended to an event log that :meth:`PrimaryClient.run_program`
watches. A program run succeeds when the controller reports ``PROGRAM_XXX_STARTED NAME``
and then ``PROGRAM_XXX_STOPPED NAME``; it fails, with a typed
:class:`~robot.errors.RobotFault`, on

- a runtime exception (a compile or run error; the message names the line),
- an error code at VIOLATION or above, or any safety-mode message reporting a
  protective stop (:class:`~robot.errors.ProtectiveStopError`),
- the connection closing (:class:`~robot.errors.ConnectionLostError`),
- no STARTED within ``start_timeout_s`` or no STOPPED within the finish deadline
  (wall seconds, :func:`finish_deadline_s`), or a STOPPED that leaves the robot
  protective-stopped.

The finish deadline follows the speed slider: the controller stretches every motion by
``1 / target_speed_fraction`` (robot mode data), so a program whose nominal duration is
``expected_s`` (motions and sleeps at full speed, from
:func:`robot.ur.envelope.check_program`) gets
``max(finish_timeout_s, expected_s / max(fraction, MIN_SPEED_FRACTION) * DEADLINE_FACTOR
+ DEADLINE_SLACK_S)``, with the latest fraction the client has read (1.0 before any).

A protective stop's fault carries the controller's report (``report``: the safety mode,
the error-code messages sent with it, and ``contact``, whether they point at a
collision or a force limit, :data:`CONTACT_WORDS`), read from the messages received up
to the next robot state.

A program may be **watched** (``watch`` of :meth:`PrimaryClient.run_program`, the vacuum
input during a carry): from its STARTED message on, every robot state the reader
receives is passed to the watch (in the reader thread, so that states arriving together
are each seen); the first fault it returns ends the wait: the client sends ``stop
program``, waits up to ``WATCH_STOP_S`` for the STOPPED message and raises that fault.

A client never reconnects by itself: after a fault the caller decides (the run loop
appends the fault to the run directory first).
"""
from __future__ import annotations

import math
import socket
import threading
import time
from dataclasses import dataclass, field

from robot.errors import ConnectionLostError, ProtectiveStopError, ProtocolError, RobotFault
from robot.ur import primary

#: Index of VIOLATION in :data:`robot.ur.primary.REPORT_LEVELS`.
VIOLATION_LEVEL = primary.REPORT_LEVELS.index("VIOLATION")
#: Slowest speed-slider fraction the finish deadline assumes (a slider near 0 would make
#: it unbounded; below this the deadline may fire on a program that is merely slow).
MIN_SPEED_FRACTION = 0.05
#: Margin of the finish deadline over the stretched nominal duration: a factor, and wall
#: seconds for sending, start-up and the final messages.
DEADLINE_FACTOR = 1.5
DEADLINE_SLACK_S = 2.0
#: Words of a protective stop's error messages that point at contact with something
#: (a collision, a force, momentum or power limit): such a stop wants a person.
CONTACT_WORDS = ("collision", "force", "momentum", "power limit", "clamp")
#: Wall seconds a watched program that tripped its watch is given to report STOPPED after
#: the client's ``stop program``.
WATCH_STOP_S = 2.0
#: Wall seconds a protective stop's report is awaited (the next robot state; real
#: controllers send one every 0.1 s).
STOP_REPORT_S = 1.0


def stop_report(safety_mode: int | None, messages: list) -> dict:
    """The report of a protective stop: ``safety_mode`` (its name), ``messages`` (the
    error codes' texts, ``C153A0: ...``) and ``contact`` (any of them names one of
    :data:`CONTACT_WORDS`)."""
    texts = [m.text if m.text.startswith("C") else f"C{m.code}A{m.argument}: {m.text}"
             for m in messages]
    return {"safety_mode": primary.SAFETY_MODE_NAMES.get(safety_mode, str(safety_mode))
            if safety_mode is not None else None,
            "messages": texts,
            "contact": any(w in t.lower() for t in texts for w in CONTACT_WORDS)}


def finish_deadline_s(finish_timeout_s: float, expected_s: float | None,
                      speed_fraction: float | None) -> float:
    """Wall seconds a started program may take to stop (module docstring).

    Args:
        finish_timeout_s: the floor (the settings' program timeout).
        expected_s: the program's nominal duration (s) at full speed, or ``None``
            (then the floor alone).
        speed_fraction: the controller's speed slider (0..1), or ``None`` when no robot
            mode data was read (taken as 1.0); non-finite or tiny values count as
            ``MIN_SPEED_FRACTION``.
    """
    if expected_s is None:
        return float(finish_timeout_s)
    fraction = 1.0 if speed_fraction is None else float(speed_fraction)
    if not math.isfinite(fraction) or fraction < MIN_SPEED_FRACTION:
        fraction = MIN_SPEED_FRACTION
    return max(float(finish_timeout_s),
               float(expected_s) / fraction * DEADLINE_FACTOR + DEADLINE_SLACK_S)


@dataclass
class ProgramReport:
    """A program that ran to completion.

    Attributes:
        name: the program's name.
        wall_s: wall seconds from sending it to its STOPPED message.
        texts: ``textmsg`` lines the program printed, in order.
    """

    name: str
    wall_s: float
    texts: list[str] = field(default_factory=list)


class PrimaryClient:
    """One connection to a controller's primary port (see the module docstring).

    Args:
        host, port: the controller's address.
        connect_timeout_s: wall seconds allowed for connecting and for the version
            message that every controller sends first.
    """

    def __init__(self, host: str, port: int, connect_timeout_s: float = 5.0):
        self.host, self.port = host, int(port)
        self.connect_timeout_s = float(connect_timeout_s)
        self.version: primary.VersionMessage | None = None
        #: the latest decoded robot state (sub-packages merged: a periodic state without
        #: kinematics keeps the last kinematics seen)
        self.state = primary.RobotState()
        self.events: list = []
        self._sock: socket.socket | None = None
        self._reader: threading.Thread | None = None
        self._cond = threading.Condition()
        self._closed_reason: str | None = None
        #: robot states received so far
        self._states = 0
        #: the watched program: ``[name, watch, started]``, and the fault its watch
        #: returned (:meth:`run_program`)
        self._watch: list | None = None
        self._watch_fault: RobotFault | None = None

    # ----------------------------------------------------------------- life cycle
    def connect(self) -> "PrimaryClient":
        """Open the socket and wait for the version message and the first robot state
        (a controller sends both right after accepting)."""
        try:
            self._sock = socket.create_connection((self.host, self.port),
                                                  timeout=self.connect_timeout_s)
        except OSError as exc:
            raise ConnectionLostError(f"cannot connect to the controller at "
                                      f"{self.host}:{self.port}: {exc}") from None
        self._sock.settimeout(None)
        self._reader = threading.Thread(target=self._read_loop, daemon=True)
        self._reader.start()
        with self._cond:
            if not self._cond.wait_for(lambda: (self.version is not None and
                                                self.state.robot_mode is not None) or
                                       self._closed_reason is not None,
                                       timeout=self.connect_timeout_s):
                self.close()
                raise ConnectionLostError(f"no version message and robot state from "
                                          f"{self.host}:{self.port} within "
                                          f"{self.connect_timeout_s} s")
        if self.version is None or self.state.robot_mode is None:
            raise ConnectionLostError(f"controller at {self.host}:{self.port} closed the "
                                      f"connection: {self._closed_reason}")
        return self

    def close(self) -> None:
        """Close the socket and join the reader (idempotent)."""
        sock, self._sock = self._sock, None
        if sock is not None:
            try:
                sock.shutdown(socket.SHUT_RDWR)
            except OSError:
                pass
            sock.close()
        if self._reader is not None and self._reader is not threading.current_thread():
            self._reader.join(timeout=2.0)

    def __enter__(self) -> "PrimaryClient":
        return self.connect()

    def __exit__(self, *exc) -> None:
        self.close()

    @property
    def connected(self) -> bool:
        return self._sock is not None and self._closed_reason is None

    @property
    def states_received(self) -> int:
        """How many robot states arrived since connecting (a new one increments it)."""
        return self._states

    def speed_fraction(self) -> float | None:
        """The speed slider (``target_speed_fraction``, 0..1) of the latest robot mode
        data, or ``None`` before any."""
        mode = self.state.robot_mode
        return None if mode is None else float(mode.target_speed_fraction)

    # ----------------------------------------------------------------- reading
    def _read_loop(self) -> None:
        buffer = b""
        reason = "closed by the controller"
        try:
            while True:
                sock = self._sock
                if sock is None:
                    reason = "closed by the client"
                    break
                chunk = sock.recv(65536)
                if not chunk:
                    break
                messages, buffer = primary.split_messages(buffer + chunk)
                for kind, payload in messages:
                    self._dispatch(primary.decode(kind, payload))
        except ProtocolError as exc:
            reason = f"protocol error: {exc}"
        except OSError as exc:
            reason = f"socket error: {exc}"
        with self._cond:
            self._closed_reason = reason
            self._cond.notify_all()

    def _dispatch(self, message) -> None:
        with self._cond:
            if isinstance(message, primary.RobotState):
                self._states += 1
                s = self.state
                self.state = primary.RobotState(
                    robot_mode=message.robot_mode or s.robot_mode,
                    joints=message.joints or s.joints,
                    cartesian=message.cartesian or s.cartesian,
                    kinematics=message.kinematics or s.kinematics,
                    masterboard=message.masterboard or s.masterboard,
                    unparsed={**s.unparsed, **message.unparsed}, sizes=message.sizes)
                watched = self._watch
                if watched is not None and watched[2] and self._watch_fault is None:
                    try:
                        self._watch_fault = watched[1](self.state)
                    except (ArithmeticError, LookupError, TypeError, ValueError) as exc:
                        # a broken watch must not stop the reader (the run would hang)
                        self._watch_fault = RobotFault(f"program {watched[0]}: its watch "
                                                       f"failed ({type(exc).__name__}: {exc})")
            elif isinstance(message, primary.VersionMessage):
                self.version = message
            elif not isinstance(message, primary.RawMessage):
                self.events.append(message)
                watched = self._watch
                if watched is not None and isinstance(message, primary.KeyMessage) and \
                        message.title == primary.PROGRAM_STARTED and \
                        message.text.strip() == watched[0]:
                    watched[2] = True
            self._cond.notify_all()

    def wait_for_state(self, predicate, timeout_s: float) -> bool:
        """Wait until ``predicate(state)`` holds for a robot state received from now on
        (wall seconds ``timeout_s``); whether it did. Messages are ordered on the socket,
        so every event the controller sent before that state has been received too."""
        with self._cond:
            return self._cond.wait_for(lambda: self._closed_reason is not None
                                       or predicate(self.state), timeout=timeout_s) \
                and self._closed_reason is None

    # ----------------------------------------------------------------- writing
    def send_script(self, text: str) -> None:
        """Send URScript text as is (a program, a statement or a plain state command)."""
        sock = self._sock
        if sock is None or self._closed_reason is not None:
            raise ConnectionLostError(f"not connected to {self.host}:{self.port}"
                                      + (f" ({self._closed_reason})" if self._closed_reason else ""))
        if not text.endswith("\n"):
            text += "\n"
        try:
            sock.sendall(text.encode())
        except OSError as exc:
            raise ConnectionLostError(f"sending to {self.host}:{self.port} failed: {exc}") from None

    def run_program(self, name: str, text: str, start_timeout_s: float = 5.0,
                    finish_timeout_s: float = 120.0,
                    expected_s: float | None = None, watch=None) -> ProgramReport:
        """Send the program ``text`` (a ``def name():`` block) and wait until it stops:
        ``start_timeout_s`` for its STARTED message, then the finish deadline
        (:func:`finish_deadline_s` of ``finish_timeout_s``, ``expected_s``, the nominal
        seconds at full speed, and the speed slider when it started).

        ``watch``: ``watch(state) -> RobotFault | None``, called with every robot state
        received while the program runs (module docstring); the first fault it returns
        is raised once the program is stopped.

        Raises:
            RobotFault (or its subclasses, see the module docstring): the program did
            not run to completion, or its watch returned a fault.
        """
        with self._cond:
            first = len(self.events)
            self._watch = None if watch is None else [name, watch, False]
            self._watch_fault = None
        try:
            return self._wait_for_program(name, text, first, start_timeout_s,
                                          finish_timeout_s, expected_s)
        finally:
            with self._cond:
                self._watch = None

    def _wait_for_program(self, name: str, text: str, first: int, start_timeout_s: float,
                          finish_timeout_s: float, expected_s: float | None) -> ProgramReport:
        """:meth:`run_program` from sending ``text`` on (events from index ``first``)."""
        t0 = time.monotonic()
        self.send_script(text)
        started = False
        finish_s = finish_timeout_s
        texts: list[str] = []
        seen = first
        deadline = t0 + start_timeout_s
        while True:
            with self._cond:
                self._cond.wait_for(lambda: len(self.events) > seen or
                                    self._closed_reason is not None or
                                    self._watch_fault is not None,
                                    timeout=max(0.0, deadline - time.monotonic()))
                new, seen = self.events[seen:], len(self.events)
                closed = self._closed_reason
                tripped = self._watch_fault
            for k, event in enumerate(new):
                if isinstance(event, primary.SafetyModeMessage) and \
                        event.mode == primary.SAFETY_PROTECTIVE_STOP:
                    raise self._protective_stop(
                        f"program {name}: protective stop (code {event.code})",
                        seen - len(new) + k, event.mode)
                if isinstance(event, primary.KeyMessage) and event.text.strip() == name:
                    if event.title == primary.PROGRAM_STARTED:
                        started = True
                        finish_s = finish_deadline_s(finish_timeout_s, expected_s,
                                                     self.speed_fraction())
                        deadline = time.monotonic() + finish_s
                    elif event.title == primary.PROGRAM_STOPPED:
                        if started:
                            report = self._finished(name, t0, texts)
                            with self._cond:
                                tripped = self._watch_fault
                            if tripped is not None:
                                raise tripped
                            return report
                elif isinstance(event, primary.TextMessage):
                    texts.append(event.text)
                else:
                    self._raise_for(event, name)
            if closed is not None:
                raise ConnectionLostError(f"program {name}: connection lost ({closed})")
            if tripped is not None:
                self._stop_watched(name, seen)
                raise tripped
            if time.monotonic() >= deadline:
                what = "stop" if started else "start"
                limit = round(finish_s, 1) if started else start_timeout_s
                raise RobotFault(f"program {name} did not {what} within {limit} s")

    def _stop_watched(self, name: str, seen: int) -> None:
        """Stop the program ``name`` whose watch tripped (``stop program``) and wait up to
        ``WATCH_STOP_S`` for its STOPPED message (events from index ``seen``)."""
        try:
            self.send_script("stop program")
        except ConnectionLostError:
            return

        def stopped() -> bool:
            return self._closed_reason is not None or any(
                isinstance(e, primary.KeyMessage) and e.title == primary.PROGRAM_STOPPED
                and e.text.strip() == name for e in self.events[seen:])

        with self._cond:
            self._cond.wait_for(stopped, timeout=WATCH_STOP_S)

    def _finished(self, name: str, t0: float, texts: list[str]) -> ProgramReport:
        mode = self.state.robot_mode
        if mode is not None and mode.protective_stopped:
            with self._cond:
                first = len(self.events)
            raise self._protective_stop(f"program {name} stopped in a protective stop",
                                        first, primary.SAFETY_PROTECTIVE_STOP)
        return ProgramReport(name, time.monotonic() - t0, texts)

    def _protective_stop(self, reason: str, first: int, mode: int) -> ProtectiveStopError:
        """The :class:`ProtectiveStopError` of a stop reported at event ``first``, with
        its ``report`` (:func:`stop_report`) of the error codes received from there to
        the next robot state (at most ``STOP_REPORT_S``)."""
        with self._cond:
            states = self._states
            self._cond.wait_for(lambda: self._states > states or
                                self._closed_reason is not None, timeout=STOP_REPORT_S)
            later = list(self.events[first:])
        report = stop_report(mode, [e for e in later if isinstance(e, primary.ErrorCodeMessage)])
        if report["messages"]:
            reason += f": {'; '.join(report['messages'])}"
        fault = ProtectiveStopError(reason)
        fault.report = report
        return fault

    @staticmethod
    def _raise_for(event, name: str) -> None:
        if isinstance(event, primary.RuntimeExceptionMessage):
            raise RobotFault(f"program {name}: script error at line {event.line}, column "
                             f"{event.column}: {event.text}")
        if isinstance(event, primary.ErrorCodeMessage) and event.report_level >= VIOLATION_LEVEL:
            raise RobotFault(f"program {name}: controller {event.level_name} C{event.code}: "
                             f"{event.text}")
