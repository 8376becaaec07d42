"""Client of the dashboard server (port 29999): one ASCII line in, one line back.

Used to check the controller before anything moves (``PolyscopeVersion``, ``is in
remote control``, ``robotmode``, ``safetystatus``), to bring the arm up (``power on``,
``brake release``, only behind ``--power-on``) and to recover from a protective stop
(``unlock protective stop``, which a real controller refuses during the first 5 s). Replies are checked against the answers of
``../shared/reference/ur-protocol.md`` section 1; an unexpected one raises
:class:`~robot.errors.RobotFault` quoting it.
"""
from __future__ import annotations

import re
import socket

from robot.errors import ConnectionLostError, RobotFault

#: The greeting every dashboard server sends on connect.
GREETING = "Connected: Universal Robots Dashboard Server"

#: ``URSoftware 5.12.6.1102099 (Sep 21 2023)``: the numbers of the software version.
_VERSION = re.compile(r"URSoftware\s+(\d+)\.(\d+)(?:\.(\d+))?")

#: command -> the start of the reply that means success.
EXPECTED = {
    "power on": "Powering on",
    "power off": "Powering off",
    "brake release": "Brake releasing",
    "unlock protective stop": "Protective stop releasing",
    "stop": "Stopped",
    "close safety popup": "closing safety popup",
}


class DashboardClient:
    """A dashboard connection.

    Args:
        host, port: the controller's address.
        timeout_s: wall seconds allowed per reply (the first one is slow on real
            controllers).
    """

    def __init__(self, host: str, port: int = 29999, timeout_s: float = 10.0):
        self.host, self.port, self.timeout_s = host, int(port), float(timeout_s)
        self._sock: socket.socket | None = None
        self._file = None

    def connect(self) -> "DashboardClient":
        try:
            self._sock = socket.create_connection((self.host, self.port), timeout=self.timeout_s)
        except OSError as exc:
            raise ConnectionLostError(f"cannot connect to the controller's dashboard at "
                                      f"{self.host}:{self.port}: {exc}") from None
        self._file = self._sock.makefile("r", encoding="utf-8", newline="\n")
        greeting = self._read_line()
        if not greeting.startswith(GREETING):
            self.close()
            raise RobotFault(f"dashboard at {self.host}:{self.port}: unexpected greeting "
                             f"{greeting!r}")
        return self

    def close(self) -> None:
        if self._file is not None:
            self._file.close()
            self._file = None
        if self._sock is not None:
            self._sock.close()
            self._sock = None

    def __enter__(self) -> "DashboardClient":
        return self.connect()

    def __exit__(self, *exc) -> None:
        self.close()

    def _read_line(self) -> str:
        try:
            line = self._file.readline()
        except OSError as exc:
            raise ConnectionLostError(f"dashboard at {self.host}:{self.port}: {exc}") from None
        if not line:
            raise ConnectionLostError(f"dashboard at {self.host}:{self.port} closed the "
                                      f"connection")
        return line.rstrip("\n")

    def command(self, text: str) -> str:
        """Send one command; returns the reply line. Commands of :data:`EXPECTED` raise
        :class:`RobotFault` when the reply is not the success answer."""
        if self._sock is None:
            raise ConnectionLostError(f"dashboard at {self.host}:{self.port} is not connected")
        try:
            self._sock.sendall((text + "\n").encode())
        except OSError as exc:
            raise ConnectionLostError(f"dashboard at {self.host}:{self.port}: {exc}") from None
        reply = self._read_line()
        want = EXPECTED.get(text)
        if want is not None and not reply.startswith(want):
            raise RobotFault(f"dashboard {text!r}: {reply}")
        return reply

    def robot_mode(self) -> str:
        """``RUNNING``, ``IDLE``, ``POWER_OFF``, ..."""
        return self._value("robotmode", "Robotmode: ")

    def safety_status(self) -> str:
        """``NORMAL``, ``PROTECTIVE_STOP``, ... (PolyScope 5.4 and later)."""
        return self._value("safetystatus", "Safetystatus: ")

    def polyscope_version(self) -> tuple[tuple[int, int, int], str]:
        """The software version ``(major, minor, bugfix)`` and the reply it was read
        from (``URSoftware 5.12.6.1102099 (Sep 21 2023)``)."""
        reply = self.command("PolyscopeVersion")
        m = _VERSION.search(reply)
        if m is None:
            raise RobotFault(f"dashboard 'PolyscopeVersion': unexpected reply {reply!r}")
        return (int(m.group(1)), int(m.group(2)), int(m.group(3) or 0)), reply.strip()

    def in_remote_control(self) -> bool:
        """Whether the pendant is in Remote Control mode (PolyScope 5.6 and later)."""
        reply = self.command("is in remote control").strip().lower()
        if reply not in ("true", "false"):
            raise RobotFault(f"dashboard 'is in remote control': unexpected reply {reply!r}")
        return reply == "true"

    def _value(self, command: str, prefix: str) -> str:
        reply = self.command(command)
        if not reply.startswith(prefix):
            raise RobotFault(f"dashboard {command!r}: unexpected reply {reply!r}")
        return reply[len(prefix):].strip()
