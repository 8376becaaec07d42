"""A simulated UR5e controller on the loopback interface: real sockets, the real wire
formats, a small URScript interpreter and fault injection.

:class:`LoopbackController` listens on ``127.0.0.1`` (ephemeral ports by default) with

- a **primary** port (like 30001): on connect it sends the version message, then
  ROBOT_STATE messages at ``state_hz`` (robot mode, joint, cartesian, masterboard data);
  it accepts URScript and the plain state commands (``power on``, ``power off``,
  ``set robotmode run``, ``set unlock protective stop``, ``stop program``);
- a **real-time** port (like 30003): real-time messages of the 5.10 layout at
  ``realtime_hz``;
- a **dashboard** port (like 29999): one line in, one line out, with the answers of
  ``../shared/reference/ur-protocol.md`` section 1.

Programs: a ``def NAME():`` ... ``end`` block (column 1) runs as one program; a new one
aborts the running one. The controller reports ``PROGRAM_XXX_STARTED NAME`` and
``PROGRAM_XXX_STOPPED NAME`` key messages, and sends a fresh robot state just before the
STOPPED message, so a client that saw STOPPED holds the final state. A statement this
interpreter does not know is a compile error: a runtime-exception message naming the line,
and the program does not start (what a real controller does with an undefined name).

Interpreted statements: ``movel(pose, a=, v=, t=)`` (straight in joint space here, not in
tool space: the loopback checks reachability, not the path), ``movej(q or pose, a=, v=,
t=)``, ``set_tcp(pose)``, ``set_payload(m, cog)`` / ``set_target_payload(m, cog)``
(recorded, no effect on the motion), ``set_tool_digital_out(n, b)``,
``set_standard_digital_out(n, b)``, ``sleep(s)``, ``textmsg(s)``, ``protective_stop()``; ``#`` comments. Motions and
sleeps take ``time_scale`` wall seconds per controller second (0: instantly), and the
controller clock (:attr:`LoopbackController.clock_s`) advances by their full duration.

Modes, as a real controller has them (:class:`LoopbackSettings`, the configuration's
``loopback`` section): Remote or Local control (in Local mode the primary port drops every
connection at once, the dashboard answers ``is in remote control`` with ``false`` and
refuses ``power on``, ``brake release``, ``unlock protective stop``, ``play`` and ``stop``
with the real refusal); the robot mode it starts in (``RUNNING``, ``IDLE`` or
``POWER_OFF``), with ``power on`` reaching IDLE and ``brake release`` RUNNING after a
delay each (POWER_ON and IDLE are reported meanwhile); and the refusal to unlock a
protective stop within ``unlock_lockout_s`` of it (the real controller's 5 s).

Fault injection (:meth:`LoopbackController.inject`): after the k-th statement of the
next program (or of a later one), a protective stop (program aborted, safety-mode message, a WARNING error
code, robot state protective-stopped) or a dropped connection (every client socket
closed). A protective stop reports a safety-mode message and a WARNING error code whose
text says its cause (:data:`STOP_CAUSES`: an injected stop names no contact, the
``collision`` cause does). The masterboard data's digital outputs carry the standard
outputs in bits 0-7 and the tool outputs in bits 16-17 (the layout of RTDE's
``actual_digital_output_bits``; assumed for the primary interface, not checked on
hardware); its digital inputs, in the same layout, are the world's
(``world.digital_inputs()``: the vacuum sensor of :class:`robot.ur.loopback_world.LoopbackWorld`),
and a robot state is sent at once when a motion or an output changes them (a real
controller's next periodic state, without the wait). Everything is per instance; several
controllers can run side by side.

Joint speeds (``qd_actual`` in the robot state): zero at rest, a motion's mean joint speeds
while it takes wall time (``time_scale`` > 0); a test may set ``state.qd`` to keep the arm
"moving" (what a still capture for calibration waits out).

Simplifications against a real controller: ``#`` starts a comment even inside a string; moves
check reachability and joint limits, not self-collision or singularities on the way.
"""
from __future__ import annotations

import ast
import re
import socket
import threading
import time
from dataclasses import dataclass, field

import numpy as np
from scipy.spatial.transform import Rotation

from planning.arm.kinematics import fk, ik
from planning.cost import trapezoid_time
from planning.errors import SettingError
from planning.input_numbers import is_finite_number
from robot.errors import NoIKSolutionError
from robot.ur import primary, realtime

#: A UR5e configuration with the tool pointing down over the table (rad).
DEFAULT_Q = np.array([-1.60, -1.73, -2.20, -0.81, 1.60, 0.0])

#: Message sources in the key, exception and safety messages (as real controllers send).
SOURCE_CONTROLLER = -3

#: Default joint speed/acceleration of movej and tool speed/acceleration of movel.
MOVEJ_DEFAULTS = (1.4, 1.05)
MOVEL_DEFAULTS = (1.2, 0.25)

#: Wall seconds between checks for an abort while a motion or sleep waits.
ABORT_POLL_S = 0.01

_POSE_LITERAL = re.compile(r"\bp\[([^\]]*)\]")
_STATEMENT = re.compile(r"^([A-Za-z_][A-Za-z0-9_]*)\((.*)\)$")
_DEF = re.compile(r"^(def|sec)\s+([A-Za-z_][A-Za-z0-9_]*)\(\)\s*:\s*$")
_PLAIN_COMMANDS = ("power on", "power off", "set robotmode run", "set unlock protective stop",
                   "stop program")
#: Robot modes a loopback controller may start in (``LoopbackSettings.robot_mode``).
START_MODES = ("RUNNING", "IDLE", "POWER_OFF")
#: The real dashboard's answers to a command refused in Local mode and to an unlock
#: within 5 s of the stop (``../shared/reference/ur-protocol.md`` section 1).
LOCAL_MODE_REFUSAL = ("Command is not allowed due to safety reasons, please switch robot to "
                      "Remote Control mode and reconnect to port 29999")
UNLOCK_REFUSAL = ("Cannot unlock protective stop until 5s after occurrence. Always inspect "
                  "cause of protective stop before unlocking")
#: Dashboard commands refused in Local mode.
_REMOTE_ONLY = ("power on", "power off", "brake release", "unlock protective stop", "play",
                "stop", "pause", "close safety popup")
#: A protective stop's cause -> ``(error code, text)`` of its error-code message.
STOP_CAUSES = {
    "injected": (0, "loopback: protective stop injected (no contact reported)"),
    "statement": (0, "loopback: the program called protective_stop()"),
    "collision": (153, "C153A0: Protective stop: collision detected"),
}


@dataclass(frozen=True)
class LoopbackSettings:
    """How the loopback controller of ``--robot ur5e-loopback`` behaves (the
    configuration's ``loopback`` section; read by the loopback only).

    Attributes:
        remote_control: True: Remote Control mode; False: Local mode (primary
            connections dropped, the dashboard refuses control commands).
        robot_mode: the robot mode at start: ``RUNNING``, ``IDLE`` (powered, brakes
            on) or ``POWER_OFF``.
        power_on_delay_s: wall seconds from ``power on`` to IDLE.
        brake_release_delay_s: wall seconds from ``brake release`` to RUNNING.
        unlock_lockout_s: wall seconds after a protective stop during which the
            dashboard refuses to unlock it (a real controller: 5 s).
        camera_mount_offset: where the loopback world's camera really is against the
            nominal mount, ``{"xyz_m": [dx, dy, dz], "rpy_deg": [r, p, y]}`` (m, degrees;
            either key may be left out: zeros), expressed in the nominal camera frame:
            ``T_flange_camera_true = T_flange_camera_nominal @ T_offset`` with
            ``R = Rz(y) Ry(p) Rx(r)`` (:meth:`T_camera_offset`). Read by the loopback
            world's camera only (the frames report the backend's mount), so a calibration
            on ``ur5e-loopback`` has something to find. ``None``: no offset.
    """

    remote_control: bool = True
    robot_mode: str = "RUNNING"
    power_on_delay_s: float = 1.0
    brake_release_delay_s: float = 1.0
    unlock_lockout_s: float = 5.0
    camera_mount_offset: dict | None = None

    def __post_init__(self):
        if self.robot_mode not in START_MODES:
            raise SettingError("robot_mode", f"expected one of {', '.join(START_MODES)}, got "
                                             f"{self.robot_mode!r}")
        if self.camera_mount_offset is not None:
            object.__setattr__(self, "camera_mount_offset",
                               _checked_offset(self.camera_mount_offset))

    def T_camera_offset(self) -> np.ndarray:
        """``(4, 4)`` ``T_offset`` of :attr:`camera_mount_offset` (identity without one)."""
        T = np.eye(4)
        if self.camera_mount_offset is None:
            return T
        T[:3, :3] = Rotation.from_euler("xyz", self.camera_mount_offset["rpy_deg"],
                                        degrees=True).as_matrix()  # extrinsic: Rz Ry Rx
        T[:3, 3] = self.camera_mount_offset["xyz_m"]
        return T


#: The keys of ``loopback.camera_mount_offset``.
MOUNT_OFFSET_KEYS = ("xyz_m", "rpy_deg")


def _checked_offset(raw) -> dict:
    """``{"xyz_m": (3,), "rpy_deg": (3,)}`` floats from the configured mapping; a
    :class:`SettingError` naming the key otherwise."""
    name = "camera_mount_offset"
    if not isinstance(raw, dict):
        raise SettingError(name, f"expected a mapping with {' and '.join(MOUNT_OFFSET_KEYS)}, "
                                 f"got {raw!r}")
    unknown = sorted(str(k) for k in raw if k not in MOUNT_OFFSET_KEYS)
    if unknown:
        raise SettingError(f"{name}.{unknown[0]}",
                           f"unknown key (known: {', '.join(MOUNT_OFFSET_KEYS)})")
    out = {}
    for key in MOUNT_OFFSET_KEYS:
        value = raw.get(key, (0.0, 0.0, 0.0))
        if not (isinstance(value, (list, tuple)) and len(value) == 3
                and all(is_finite_number(v) for v in value)):
            raise SettingError(f"{name}.{key}", f"expected a list of 3 finite numbers, got "
                                                f"{value!r}")
        out[key] = tuple(float(v) for v in value)
    return out


@dataclass
class ControllerState:
    """What the simulated controller holds (radians, metres, base frame)."""

    q: np.ndarray = field(default_factory=lambda: DEFAULT_Q.copy())
    T_flange_tcp: np.ndarray = field(default_factory=lambda: np.eye(4))
    #: the last ``set_payload`` / ``set_target_payload``: ``(kg, (cx, cy, cz) m)``
    payload: tuple | None = None
    tool_outputs: int = 0
    standard_outputs: int = 0
    power_on: bool = True
    brakes_released: bool = True
    protective_stopped: bool = False
    program_running: bool = False
    #: ``(6,)`` the joint speeds reported as ``qd_actual`` (rad/s): zero at rest, the
    #: motion's mean joint speeds while one runs (a test may set them, to keep the arm
    #: "moving")
    qd: np.ndarray = field(default_factory=lambda: np.zeros(6))
    #: the speed slider reported as ``target_speed_fraction`` (0..1; motions here are not
    #: slowed by it)
    speed_fraction: float = 1.0
    #: ``time.monotonic()`` until which a ``power on`` / ``brake release`` is under way,
    #: and at which the last protective stop happened
    powering_until: float = 0.0
    releasing_until: float = 0.0
    stopped_at: float = -1e9

    @property
    def robot_mode(self) -> int:
        if not self.power_on:
            return 3  # POWER_OFF
        now = time.monotonic()
        if now < self.powering_until:
            return 4  # POWER_ON
        if not self.brakes_released or now < self.releasing_until:
            return 5  # IDLE
        return primary.ROBOT_MODE_RUNNING

    @property
    def safety_mode(self) -> int:
        return primary.SAFETY_PROTECTIVE_STOP if self.protective_stopped else primary.SAFETY_NORMAL

    def tcp_matrix(self) -> np.ndarray:
        """``(4, 4)`` TCP pose (base frame)."""
        return fk(self.q) @ self.T_flange_tcp

    def tcp_pose(self) -> np.ndarray:
        """``(6,)`` TCP pose: position (m) and rotation vector (rad)."""
        T = self.tcp_matrix()
        return np.concatenate([T[:3, 3], Rotation.from_matrix(T[:3, :3]).as_rotvec()])


@dataclass
class _Fault:
    kind: str
    after_statements: int
    after_programs: int = 0
    cause: str = "injected"


class ScriptError(Exception):
    """A statement the interpreter cannot run; carries the line for the exception message."""

    def __init__(self, line: int, column: int, text: str):
        super().__init__(text)
        self.line, self.column, self.text = line, column, text


class LoopbackController:
    """A simulated controller; see the module docstring.

    Args:
        q_start: ``(6,)`` initial joint angles (rad).
        time_scale: wall seconds per controller second of motion and sleep (0: instant).
        state_hz: ROBOT_STATE messages per second on the primary port.
        realtime_hz: messages per second on the real-time port.
        version: ``(major, minor, bugfix, build)`` of the version message.
        host: the address to bind (loopback by default).
        ports: ``(primary, realtime, dashboard)``; 0 picks free ports.
        settings: control mode, start mode, delays (:class:`LoopbackSettings`).
    """

    def __init__(self, q_start=DEFAULT_Q, time_scale: float = 0.0, state_hz: float = 10.0,
                 realtime_hz: float = 125.0, version=(5, 12, 6, 1102099),
                 host: str = "127.0.0.1", ports=(0, 0, 0), world=None,
                 settings: LoopbackSettings = LoopbackSettings()):
        self.settings = settings
        self.state = ControllerState(q=np.asarray(q_start, dtype=float).copy(),
                                     power_on=settings.robot_mode != "POWER_OFF",
                                     brakes_released=settings.robot_mode == "RUNNING")
        #: Remote Control (True) or Local mode
        self.remote_control = bool(settings.remote_control)
        #: told of suction switching and finished motions (``on_suction``, ``on_motion``;
        #: :class:`robot.ur.loopback_world.LoopbackWorld`), or None
        self.world = world
        self.time_scale = float(time_scale)
        self.state_hz = float(state_hz)
        self.realtime_hz = float(realtime_hz)
        self.version = tuple(version)
        self.host = host
        self._requested_ports = tuple(ports)
        self.clock_s = 0.0
        #: every script received on the primary port, in order
        self.scripts: list[str] = []
        #: every executed statement: ``(program name, function name, args)``
        self.executed: list[tuple[str | None, str, tuple]] = []
        self._lock = threading.RLock()
        self._stop = threading.Event()
        self._abort = threading.Event()
        self._servers: list[socket.socket] = []
        self._clients: list[socket.socket] = []
        self._primary_clients: list[socket.socket] = []
        self._realtime_clients: list[socket.socket] = []
        self._threads: list[threading.Thread] = []
        self._program_thread: threading.Thread | None = None
        self._fault: _Fault | None = None
        self.ports: dict[str, int] = {}

    # ----------------------------------------------------------------- life cycle
    def start(self) -> "LoopbackController":
        """Bind and listen; returns self (``ports`` holds the bound port numbers)."""
        for name, port, handler in zip(("primary", "realtime", "dashboard"),
                                       self._requested_ports,
                                       (self._serve_primary, self._serve_realtime,
                                        self._serve_dashboard)):
            srv = socket.create_server((self.host, port))
            srv.settimeout(0.1)
            self._servers.append(srv)
            self.ports[name] = srv.getsockname()[1]
            self._spawn(self._accept_loop, srv, handler)
        self._spawn(self._broadcast_loop, self._primary_clients, self.state_hz,
                    self._state_message)
        self._spawn(self._broadcast_loop, self._realtime_clients, self.realtime_hz,
                    self._realtime_message)
        return self

    def close(self) -> None:
        """Stop every thread and close every socket (idempotent)."""
        self._stop.set()
        self._abort.set()
        self.drop_connections()
        for srv in self._servers:
            srv.close()
        for t in self._threads:
            t.join(timeout=2.0)
        if self._program_thread is not None:
            self._program_thread.join(timeout=2.0)

    def __enter__(self) -> "LoopbackController":
        return self.start()

    def __exit__(self, *exc) -> None:
        self.close()

    def _spawn(self, target, *args) -> None:
        t = threading.Thread(target=target, args=args, daemon=True)
        t.start()
        self._threads.append(t)

    # ----------------------------------------------------------------- faults
    def inject(self, kind: str, after_statements: int = 0, after_programs: int = 0,
               cause: str = "injected") -> None:
        """Arm a fault: ``"protective_stop"`` (reported with ``cause``, a key of
        :data:`STOP_CAUSES`) or ``"drop"`` (close every client connection), in the
        program that follows ``after_programs`` more programs, after
        ``after_statements`` of its statements."""
        if kind not in ("protective_stop", "drop"):
            raise ValueError(f"unknown fault {kind!r}")
        if cause not in STOP_CAUSES:
            raise ValueError(f"unknown protective-stop cause {cause!r}")
        self._fault = _Fault(kind, int(after_statements), int(after_programs), cause)

    def drop_connections(self) -> None:
        """Close every client socket now (the server keeps listening)."""
        with self._lock:
            clients, self._clients = self._clients, []
            self._primary_clients.clear()
            self._realtime_clients.clear()
        for c in clients:
            self._drop(c)

    def _drop(self, conn: socket.socket) -> None:
        with self._lock:
            if conn in self._clients:
                self._clients.remove(conn)
        try:
            conn.shutdown(socket.SHUT_RDWR)
        except OSError:
            pass
        conn.close()

    def protective_stop(self, cause: str = "injected") -> None:
        """Enter a protective stop: abort the program, report it on the primary port (a
        safety-mode message, a WARNING error code with the text of ``cause``, a key of
        :data:`STOP_CAUSES`, and a robot state). The outputs keep their values."""
        code, text = STOP_CAUSES[cause]
        with self._lock:
            self.state.protective_stopped = True
            self.state.stopped_at = time.monotonic()
        self._abort.set()
        self._send_primary(primary.encode_robot_message(primary.SafetyModeMessage(
            self._stamp(), SOURCE_CONTROLLER, code, 0, primary.SAFETY_PROTECTIVE_STOP, 0, 0)))
        self._send_primary(primary.encode_robot_message(primary.ErrorCodeMessage(
            self._stamp(), SOURCE_CONTROLLER, code, 0, 2, 0, 0, text)))
        self._send_primary(self._state_message())

    # ----------------------------------------------------------------- sockets
    def _accept_loop(self, srv: socket.socket, handler) -> None:
        while not self._stop.is_set():
            try:
                conn, _ = srv.accept()
            except socket.timeout:
                continue
            except OSError:
                return
            conn.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
            with self._lock:
                self._clients.append(conn)
            self._spawn(handler, conn)

    def _chunks(self, conn: socket.socket):
        """Bytes received on ``conn`` until it closes or the controller stops."""
        while not self._stop.is_set():
            try:
                chunk = conn.recv(65536)
            except OSError:
                return
            if not chunk:
                return
            yield chunk

    def _send(self, conn: socket.socket, data: bytes) -> bool:
        try:
            conn.sendall(data)
            return True
        except OSError:
            return False

    def _send_primary(self, data: bytes) -> None:
        with self._lock:
            targets = list(self._primary_clients)
        for c in targets:
            self._send(c, data)

    def _broadcast_loop(self, clients: list, hz: float, make) -> None:
        period = 1.0 / hz if hz > 0 else None
        while not self._stop.wait(period if period else 0.5):
            if period is None:
                continue
            with self._lock:
                targets = list(clients)
            if targets:
                data = make()
                for c in targets:
                    self._send(c, data)

    def _serve_primary(self, conn: socket.socket) -> None:
        if not self.remote_control:
            # Local mode: a real controller drops connections to 30001-30003
            self._drop(conn)
            return
        major, minor, bugfix, build = self.version
        hello = primary.encode_robot_message(primary.VersionMessage(
            self._stamp(), -2, "URControl", major, minor, bugfix, build, "loopback"))
        if not (self._send(conn, hello) and self._send(conn, self._state_message())):
            return
        with self._lock:
            self._primary_clients.append(conn)
        buffer = b""
        for chunk in self._chunks(conn):
            buffer += chunk
            # a script is complete at an "end" line (programs) or a newline (statements)
            while b"\n" in buffer:
                text, buffer = self._take_script(buffer)
                if text is None:
                    break
                self._receive_script(text)

    @staticmethod
    def _take_script(buffer: bytes) -> tuple[str | None, bytes]:
        lines = buffer.split(b"\n")
        first = lines[0].decode(errors="replace")
        if not _DEF.match(first.rstrip()):
            return first, b"\n".join(lines[1:])
        for k, line in enumerate(lines[1:-1], start=1):
            if line.rstrip() == b"end":
                return "\n".join(x.decode(errors="replace") for x in lines[:k + 1]), \
                    b"\n".join(lines[k + 1:])
        return None, buffer

    def _serve_realtime(self, conn: socket.socket) -> None:
        with self._lock:
            self._realtime_clients.append(conn)
        for _ in self._chunks(conn):
            pass  # clients send nothing the loopback acts on

    def _serve_dashboard(self, conn: socket.socket) -> None:
        if not self._send(conn, b"Connected: Universal Robots Dashboard Server\n"):
            return
        buffer = b""
        for chunk in self._chunks(conn):
            buffer += chunk
            while b"\n" in buffer:
                line, buffer = buffer.split(b"\n", 1)
                reply = self.dashboard_reply(line.decode(errors="replace").strip())
                if not self._send(conn, (reply + "\n").encode()):
                    return

    # ----------------------------------------------------------------- messages
    def _stamp(self) -> int:
        return int(self.clock_s * 1e6)

    def _state_message(self) -> bytes:
        with self._lock:
            s = self.state
            q = s.q.copy()
            mode = primary.RobotModeData(
                self._stamp(), True, True, s.power_on, False, s.protective_stopped,
                s.program_running, False, s.robot_mode, 0, s.speed_fraction, 1.0, 1.0)
            joints = primary.JointData(q_actual=q, q_target=q, qd_actual=s.qd.copy(),
                                       current=np.zeros(6), voltage=np.full(6, 48.0),
                                       motor_temperature=np.full(6, 30.0),
                                       joint_mode=np.full(6, 253))
            cart = primary.CartesianInfo(s.tcp_pose(), np.concatenate(
                [s.T_flange_tcp[:3, 3], Rotation.from_matrix(s.T_flange_tcp[:3, :3]).as_rotvec()]))
            board = primary.MasterboardData(
                self._inputs(), s.standard_outputs | (s.tool_outputs << primary.TOOL_OUTPUT_BIT),
                s.safety_mode)
        return primary.encode_robot_state(primary.RobotState(
            robot_mode=mode, joints=joints, cartesian=cart, masterboard=board))

    def _realtime_message(self) -> bytes:
        with self._lock:
            s = self.state
            tcp = s.tcp_pose()
            zeros = np.zeros(6)
            rt = realtime.RealtimeState(
                size=0, time=self.clock_s, q_target=s.q.copy(), qd_target=zeros,
                q_actual=s.q.copy(), qd_actual=zeros, current_actual=zeros,
                tool_vector_actual=tcp, tcp_speed_actual=zeros, tcp_force=zeros,
                tool_vector_target=tcp, digital_inputs=0, robot_mode=s.robot_mode,
                joint_modes=np.full(6, 253), safety_mode=s.safety_mode, speed_scaling=1.0,
                digital_outputs=s.standard_outputs, program_state=2 if s.program_running else 1,
                safety_status=s.safety_mode)
        return realtime.encode(rt)

    def _key(self, title: str, text: str) -> None:
        self._send_primary(primary.encode_robot_message(
            primary.KeyMessage(self._stamp(), SOURCE_CONTROLLER, 0, 0, title, text)))

    # ----------------------------------------------------------------- dashboard
    def dashboard_reply(self, command: str) -> str:
        """The dashboard's one-line answer to ``command`` (and its effect)."""
        s = self.state
        with self._lock:
            if command in _REMOTE_ONLY and not self.remote_control:
                return LOCAL_MODE_REFUSAL
            if command == "power on":
                self._power_on()
                return "Powering on"
            if command == "power off":
                s.power_on = s.brakes_released = False
                return "Powering off"
            if command == "brake release":
                self._release_brakes()
                return "Brake releasing"
            if command == "unlock protective stop":
                if not self._unlock():
                    return UNLOCK_REFUSAL
                return "Protective stop releasing"
            if command == "robotmode":
                return f"Robotmode: {primary.ROBOT_MODE_NAMES[s.robot_mode]}"
            if command in ("safetymode", "safetystatus"):
                name = "PROTECTIVE_STOP" if s.protective_stopped else "NORMAL"
                return f"{command.capitalize()}: {name}"
            if command == "running":
                return f"Program running: {'true' if s.program_running else 'false'}"
            if command == "stop":
                self._abort.set()
                return "Stopped"
            if command == "is in remote control":
                return "true" if self.remote_control else "false"
            if command == "PolyscopeVersion":
                return "URSoftware {}.{}.{}.{} (loopback)".format(*self.version)
            if command == "quit":
                return "Disconnected"
        return f"could not understand: '{command}'"

    # ----------------------------------------------------------------- programs
    def _receive_script(self, text: str) -> None:
        self.scripts.append(text)
        stripped = text.strip()
        if stripped in _PLAIN_COMMANDS:
            self._plain_command(stripped)
            return
        if not stripped:
            return
        lines = text.split("\n")
        m = _DEF.match(lines[0].rstrip())
        name = m.group(2) if m else None
        body = list(enumerate(lines[1:-1], start=2)) if m else [(1, text)]
        try:
            statements = [self._parse_statement(number, line) for number, line in body]
        except ScriptError as exc:
            self._send_primary(primary.encode_robot_message(primary.RuntimeExceptionMessage(
                self._stamp(), SOURCE_CONTROLLER, exc.line, exc.column, exc.text)))
            return
        statements = [s for s in statements if s is not None]
        self._abort.set()  # a new program aborts the running one
        if self._program_thread is not None:
            self._program_thread.join(timeout=5.0)
        self._abort.clear()
        self._program_thread = threading.Thread(target=self._run_program,
                                                args=(name, statements), daemon=True)
        self._program_thread.start()

    def _plain_command(self, command: str) -> None:
        with self._lock:
            if command == "power on":
                self._power_on()
            elif command == "power off":
                self.state.power_on = self.state.brakes_released = False
            elif command == "set robotmode run":
                self._release_brakes()
            elif command == "set unlock protective stop":
                self._unlock()
        if command == "stop program":
            self._abort.set()

    def _power_on(self) -> None:
        """``power on``: IDLE after ``power_on_delay_s`` (POWER_ON meanwhile)."""
        s = self.state
        if not s.power_on:
            s.power_on = True
            s.powering_until = time.monotonic() + self.settings.power_on_delay_s

    def _release_brakes(self) -> None:
        """``brake release``: RUNNING ``brake_release_delay_s`` after the power-on is done
        (nothing when the arm is off)."""
        s = self.state
        if s.power_on and not s.brakes_released:
            s.brakes_released = True
            s.releasing_until = max(time.monotonic(), s.powering_until) + \
                self.settings.brake_release_delay_s

    def _unlock(self) -> bool:
        """Release a protective stop, unless it happened less than ``unlock_lockout_s``
        ago (then False)."""
        s = self.state
        if s.protective_stopped and \
                time.monotonic() - s.stopped_at < self.settings.unlock_lockout_s:
            return False
        s.protective_stopped = False
        return True

    def _parse_statement(self, number: int, line: str):
        code = line.split("#", 1)[0].strip()
        if not code:
            return None
        m = _STATEMENT.match(code)
        if not m or m.group(1) not in _HANDLERS:
            name = m.group(1) if m else code.split("(")[0].strip()
            raise ScriptError(number, 1, f"compile_error_name_not_found:{name}:")
        try:
            # poses p[...] become tuples, joint vectors [...] stay lists
            source = _POSE_LITERAL.sub(lambda g: f"({g.group(1)},)", m.group(2))
            call = ast.parse(f"f({source})", mode="eval").body
            args = tuple(ast.literal_eval(a) for a in call.args)
            kwargs = {k.arg: ast.literal_eval(k.value) for k in call.keywords}
        except (SyntaxError, ValueError) as exc:
            raise ScriptError(number, 1, f"syntax_error_on_line:{number}:{exc}") from None
        return number, m.group(1), args, kwargs

    def _run_program(self, name: str | None, statements: list) -> None:
        fault = self._fault
        if fault is not None and fault.after_programs > 0:
            fault.after_programs -= 1
            fault = None
        else:
            self._fault = None
        with self._lock:
            if self.state.protective_stopped or self.state.robot_mode != primary.ROBOT_MODE_RUNNING:
                refused = True
            else:
                refused = False
                self.state.program_running = True
        if refused:
            self._send_primary(primary.encode_robot_message(primary.ErrorCodeMessage(
                self._stamp(), SOURCE_CONTROLLER, 210, 0, 3, 0, 0,
                "C210A0: the robot cannot run a program in its current mode")))
            return
        if name:
            self._key(primary.PROGRAM_STARTED, name)
        done = 0
        try:
            for number, fn, args, kwargs in statements:
                if self._abort.is_set():
                    break
                if fault is not None and done >= fault.after_statements:
                    self._trigger(fault)
                    break
                try:
                    _HANDLERS[fn](self, *args, **kwargs)
                except (TypeError, ValueError, NoIKSolutionError) as exc:
                    self._send_primary(primary.encode_robot_message(
                        primary.RuntimeExceptionMessage(self._stamp(), SOURCE_CONTROLLER,
                                                        number, 1, f"{fn}: {exc}")))
                    break
                self.executed.append((name, fn, args))
                done += 1
            else:
                if fault is not None:
                    self._trigger(fault)
        finally:
            with self._lock:
                self.state.program_running = False
            self._send_primary(self._state_message())
            if name:
                self._key(primary.PROGRAM_STOPPED, name)

    def _trigger(self, fault: _Fault) -> None:
        if fault.kind == "protective_stop":
            self.protective_stop(fault.cause)
        else:
            self.drop_connections()

    def _wait(self, seconds: float) -> bool:
        """Let ``seconds`` of controller time pass; False if the program was aborted."""
        wall = seconds * self.time_scale
        end = time.monotonic() + wall
        while wall > 0 and time.monotonic() < end:
            if self._abort.wait(min(ABORT_POLL_S, max(end - time.monotonic(), 0.0))):
                return False
        self.clock_s += seconds
        return not self._abort.is_set()

    def _tcp_matrix(self) -> np.ndarray:
        with self._lock:
            return self.state.tcp_matrix()

    def _move_joints(self, q_target: np.ndarray, seconds: float) -> None:
        q_target = np.asarray(q_target, dtype=float)
        with self._lock:
            moving = seconds > 0 and not np.any(self.state.qd)
            if moving:  # the mean joint speeds while it moves
                self.state.qd = (q_target - self.state.q) / seconds
        try:
            done = self._wait(seconds)
        finally:
            if moving:
                with self._lock:
                    self.state.qd = np.zeros(6)
        if done:
            with self._lock:
                self.state.q = q_target.copy()
            if self.world is not None:
                before = self._inputs()
                self.world.on_motion(self._tcp_matrix())
                self._inputs_changed(before)

    # URScript functions -------------------------------------------------------
    def _movel(self, pose, a=MOVEL_DEFAULTS[0], v=MOVEL_DEFAULTS[1], t=0.0, r=0.0):
        T = _pose_matrix(pose)
        with self._lock:
            q0, tcp = self.state.q.copy(), self.state.T_flange_tcp.copy()
            start = self.state.tcp_matrix()
        q = ik(T, q0, T_flange_tool=tcp)
        distance = float(np.linalg.norm(T[:3, 3] - start[:3, 3]))
        self._move_joints(q, float(t) if t > 0 else trapezoid_time(distance, v, a))

    def _movej(self, target, a=MOVEJ_DEFAULTS[0], v=MOVEJ_DEFAULTS[1], t=0.0, r=0.0):
        with self._lock:
            q0, tcp = self.state.q.copy(), self.state.T_flange_tcp.copy()
        q = ik(_pose_matrix(target), q0, T_flange_tool=tcp) if isinstance(target, tuple) \
            else np.asarray(target, dtype=float).reshape(6)
        spread = float(np.max(np.abs(q - q0)))
        self._move_joints(q, float(t) if t > 0 else trapezoid_time(spread, v, a))

    def _set_tcp(self, pose):
        with self._lock:
            self.state.T_flange_tcp = _pose_matrix(pose)

    def _set_payload(self, mass, cog=(0.0, 0.0, 0.0), *rest, **kwargs):
        """``set_payload`` / ``set_target_payload``: the mass (kg) and centre of gravity
        (m, flange frame) are recorded (:attr:`ControllerState.payload`); the loopback
        arm moves the same with any payload."""
        with self._lock:
            self.state.payload = (float(mass), tuple(float(v) for v in cog))

    def _set_tool_out(self, n, value):
        with self._lock:
            bit = 1 << int(n)
            self.state.tool_outputs = (self.state.tool_outputs | bit) if value else \
                (self.state.tool_outputs & ~bit)
        self._tell_world(int(n), bool(value), tool=True)

    def _set_standard_out(self, n, value):
        with self._lock:
            bit = 1 << int(n)
            self.state.standard_outputs = (self.state.standard_outputs | bit) if value else \
                (self.state.standard_outputs & ~bit)
        self._tell_world(int(n), bool(value), tool=False)

    def _tell_world(self, n: int, value: bool, tool: bool) -> None:
        """Tell the world an output switched (it may seal or release the cup)."""
        if self.world is None:
            return
        before = self._inputs()
        self.world.on_suction(n, value, self._tcp_matrix(), tool=tool)
        self._inputs_changed(before)

    def _inputs(self) -> int:
        """The digital-input word (masterboard layout): the world's, else 0."""
        inputs = getattr(self.world, "digital_inputs", None)
        return int(inputs()) if inputs is not None else 0

    def _inputs_changed(self, before: int) -> None:
        """Send a robot state now when the inputs differ from ``before``."""
        if self._inputs() != before:
            self._send_primary(self._state_message())

    def _sleep(self, seconds):
        self._wait(float(seconds))

    def _textmsg(self, *parts):
        self._send_primary(primary.encode_robot_message(primary.TextMessage(
            self._stamp(), SOURCE_CONTROLLER, "".join(str(p) for p in parts))))

    def _protective_stop_statement(self):
        self.protective_stop("statement")


def _pose_matrix(pose) -> np.ndarray:
    v = np.asarray(pose, dtype=float).reshape(6)
    T = np.eye(4)
    T[:3, :3] = Rotation.from_rotvec(v[3:]).as_matrix()
    T[:3, 3] = v[:3]
    return T


_HANDLERS = {
    "movel": LoopbackController._movel,
    "movej": LoopbackController._movej,
    "set_tcp": LoopbackController._set_tcp,
    "set_payload": LoopbackController._set_payload,
    "set_target_payload": LoopbackController._set_payload,
    "set_tool_digital_out": LoopbackController._set_tool_out,
    "set_standard_digital_out": LoopbackController._set_standard_out,
    "sleep": LoopbackController._sleep,
    "textmsg": LoopbackController._textmsg,
    "protective_stop": LoopbackController._protective_stop_statement,
}
