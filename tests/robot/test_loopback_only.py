"""The driver connects only where the user said: no default controller, and every socket
our tests and the loopback cell open goes to the loopback interface (127.0.0.1).

The driver's connect path (primary client, dashboard) is watched by wrapping
``socket.socket.connect`` for the test: every address it is called with is recorded.
"""
from __future__ import annotations

import json
import socket

import pytest

from app.cli import main
from app.config import load_config
from app.exit_codes import EXIT_BAD_INPUT

LOOPBACK = "127.0.0.1"


@pytest.fixture
def connects(monkeypatch):
    """The ``(host, port)`` of every ``socket.connect`` call during the test."""
    seen: list = []
    original = socket.socket.connect

    def watched(sock, address):
        seen.append(address)
        return original(sock, address)

    monkeypatch.setattr(socket.socket, "connect", watched)
    return seen


def test_there_is_no_default_controller_address():
    assert load_config(None).ur5e.host is None


@pytest.mark.parametrize("command", [["run", "--robot", "ur5e"],
                                     ["record", "--robot", "ur5e"]])
def test_ur5e_without_a_host_opens_no_socket(tmp_path, capsys, connects, command):
    assert main(command + ["--out", str(tmp_path / "out")]) == EXIT_BAD_INPUT
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "ur5e.host" in err[0]
    assert connects == []


@pytest.mark.parametrize("command", [["run", "--robot", "ur5e"],
                                     ["record", "--robot", "ur5e"]])
def test_ur5e_without_a_workspace_opens_no_socket(tmp_path, capsys, connects, command):
    """No silent defaults on the real cell: ``ur5e.host: 127.0.0.1`` and no
    ``cell.workspace`` is exit 2 naming ``cell.workspace``, before any socket is opened."""
    config = tmp_path / "cell.yaml"
    config.write_text("ur5e: {host: 127.0.0.1}\n")
    assert main(command + ["--config", str(config), "--out", str(tmp_path / "out"),
                           "--yes"]) == EXIT_BAD_INPUT
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "cell.workspace" in err[0]
    assert connects == [] and not (tmp_path / "out").exists()


def test_host_flag_is_the_address_the_driver_dials(tmp_path, connects):
    # a loopback port nothing listens on: the connection is refused, nothing else is tried
    with socket.socket() as s:
        s.bind((LOOPBACK, 0))
        port = s.getsockname()[1]
    config = tmp_path / "cell.yaml"
    config.write_text(f"ur5e: {{primary_port: {port}, dashboard_port: {port}, "
                      f"connect_timeout_s: 1.0}}\ncell: {{workspace: [-0.36, 0.42, -0.76, "
                      f"-0.24]}}\n")
    out = tmp_path / "run"
    connects.clear()
    code = main(["record", "--robot", "ur5e", "--host", LOOPBACK, "--config", str(config),
                 "--out", str(out), "--yes"])
    assert code == 3
    assert connects and all(addr[0] == LOOPBACK for addr in connects)
    assert {addr[1] for addr in connects} == {port}


def test_a_loopback_run_connects_to_the_loopback_interface_only(tmp_path, connects):
    out = tmp_path / "run"
    assert main(["run", "--robot", "ur5e-loopback", "--case", "gen_4_a", "--perception", "truth",
                 "--no-images", "--out", str(out), "--yes"]) == 0
    assert json.loads((out / "summary.json").read_text())["solved"]
    assert connects, "the run must have talked to its controller"
    assert {addr[0] for addr in connects} == {LOOPBACK}
