"""The command line over a real link: `stride step/param/status/...` exit codes (0 ok,
1 refused, 2 user error, 3 no answer, 4 version mismatch) with words on stderr, `stride
console` driven from stdin, `stride log` to JSON lines, and LINK string parsing."""

from __future__ import annotations

import json
import os
import socket
import subprocess
import sys

import pytest

from link_board import board
from stride.link.transports import LinkSpecError, parse_link, open_transport
from stride.native import REPO_ROOT

pytestmark = pytest.mark.timeout(90)


def stride(*args: str, stdin: str | None = None) -> subprocess.CompletedProcess:
    env = dict(os.environ, PYTHONPATH=str(REPO_ROOT / "host"))
    return subprocess.run([sys.executable, "-m", "stride", *args], input=stdin, capture_output=True, text=True,
                          env=env, timeout=30)


@pytest.fixture(scope="module")
def tcp_board():
    with board(specs=("tcp:0",)) as b:
        yield f"tcp:{b.names['tcp:0']}"


def test_one_shot_commands_and_exit_codes(tcp_board):
    # each one-shot command is its own process: on a loaded machine the gap between two can
    # outlast the default 0.5 s host watchdog, which would (rightly) stop a walk
    assert stride("param", "heartbeat_timeout", "10", "--link", tcp_board).returncode == 0
    r = stride("step", "0.1", "0", "--link", tcp_board)
    assert r.returncode == 1 and "refused" in r.stderr and "torque is off" in r.stderr
    r = stride("torque", "on", "--link", tcp_board)
    assert r.returncode == 0 and "torque on" in r.stdout
    assert stride("stand", "--link", tcp_board).returncode == 0
    r = stride("param", "alpha", "0.001", "--link", tcp_board)
    assert r.returncode == 0 and "alpha = 0.001 1/s" in r.stdout
    r = stride("param", "alpha", "60", "--link", tcp_board)
    assert r.returncode == 1 and "out of range" in r.stderr and "allowed 0..50" in r.stderr
    r = stride("param", "no_such_thing", "--link", tcp_board)
    assert r.returncode == 2 and "unknown parameter" in r.stderr
    for args in (["walk-to", "0.5", "0", "0.2"], ["path", "0,0", "0.2,0.1", "0.4,0", "--yaw", "0"],
                 ["load", "0", "3", "1.5", "--offset", "0", "0", "0.05"], ["force", "1", "2", "0", "3", "0"],
                 ["force", "1", "--clear"], ["stop"], ["estop"], ["clear-errors"]):
        r = stride(*args, "--link", tcp_board)
        assert r.returncode == 0, (args, r.stderr)
    r = stride("status", "--link", tcp_board)
    assert r.returncode == 0 and "protocol 1" in r.stdout and "steps=" in r.stdout
    r = stride("param", "--link", tcp_board)
    assert r.returncode == 0 and "heartbeat_timeout" in r.stdout and "[0.05 .. 10]" in r.stdout
    r = stride("step", "100", "0", "--link", tcp_board)
    assert r.returncode == 2 and "x" in r.stderr


def test_no_answer_and_version_mismatch_exit_codes():
    silent = socket.socket()
    silent.bind(("127.0.0.1", 0))
    silent.listen(1)  # accepts the connection, never answers
    try:
        r = stride("status", "--timeout", "0.5", "--link", f"tcp:127.0.0.1:{silent.getsockname()[1]}")
    finally:
        silent.close()
    assert r.returncode == 3 and "no heartbeat" in r.stderr
    with board("--protocol", "2", specs=("tcp:0",)) as b:
        link = f"tcp:{b.names['tcp:0']}"
        r = stride("status", "--link", link)
        assert r.returncode == 4 and "protocol version mismatch" in r.stderr and "version 2" in r.stderr
        r = stride("console", "--link", link, stdin="status\n")
        assert r.returncode == 4 and "protocol version mismatch" in r.stderr


def test_console_from_stdin(tcp_board, tmp_path):
    script = "\n".join([
        "help", "help step", "help param", "param step_length", "torque off", "stand", "torque on", "stand",
        "step 0.05 0.02 --foot left --duration 0.3", "step 1e3 0", "bogus", "load 0 99 1", "status", "quit",
        "status",
    ]) + "\n"
    r = stride("console", "--link", tcp_board, "--history", str(tmp_path / "h"), stdin=script)
    out = r.stdout
    assert r.returncode == 0, r.stderr
    assert "walk-to" in out and "estop" in out and "watch" in out
    assert "sole centre x (m)" in out and "step duration (s" in out
    assert "step_length = 0.05 m" in out
    assert "refused: Posture refused: servo torque is off" in out
    assert "standing up" in out and "footprint queued: left" in out
    assert "unknown command 'bogus'" in out
    assert "no such link or joint" in out
    assert out.count("protocol 1 on tcp") == 1  # nothing after quit


def test_log_records_telemetry_as_json_lines(tcp_board, tmp_path):
    out = tmp_path / "t.jsonl"
    r = stride("log", "--link", tcp_board, "--out", str(out), "--duration", "0.6", "--rate", "balance=50",
               "--rate", "torque=10")
    assert r.returncode == 0, r.stderr
    rows = [json.loads(line) for line in out.read_text().splitlines()]
    names = {row["msg"] for row in rows}
    assert {"Heartbeat", "Balance", "Reaction", "JointTorque"} <= names
    bal = [row for row in rows if row["msg"] == "Balance"]
    assert len(bal) >= 20 and all(set(row) >= {"t", "node", "leg", "bx", "by", "bz"} for row in bal)
    assert not (tmp_path / "t.jsonl.part").exists()
    r = stride("log", "--link", tcp_board, "--out", str(out), "--rate", "nope=3")
    assert r.returncode == 2 and "unknown telemetry group" in r.stderr


def test_link_spec_parsing():
    s = parse_link("can:slcan:socket://127.0.0.1:5000:node=3:bitrate=500000")
    assert (s.kind, s.target, s.node, s.options) == ("can", "slcan:socket://127.0.0.1:5000", 3, {"bitrate": 500000})
    s = parse_link("serial:/dev/ttyACM0@1000000")
    assert (s.kind, s.target, s.node) == ("serial", "/dev/ttyACM0@1000000", 1)
    assert parse_link("tcp:localhost:7000").target == "localhost:7000"
    for bad, words in (("tcp:nohost", "tcp:HOST:PORT"), ("can:socketcan", "INTERFACE:CHANNEL"),
                       ("serial:/dev/x:node=16", "node must be 1..15"), ("usb:/dev/x", "unknown kind"),
                       ("serial:", "needs a target")):
        with pytest.raises(LinkSpecError, match=words):
            parse_link(bad)
    with pytest.raises(LinkSpecError, match="the simulation did not start.*no-such-model"):
        open_transport(parse_link("sim:/no-such-model"))
    with pytest.raises(LinkSpecError, match="cannot open serial port"):
        open_transport(parse_link("serial:/dev/does-not-exist"))
    r = stride("status", "--link", "serial:/dev/does-not-exist")
    assert r.returncode == 2 and "cannot open serial port" in r.stderr


def test_codegen_command_check():
    r = stride("link", "codegen", "--check")
    assert r.returncode == 0, r.stdout


def test_console_completion_and_help(monkeypatch):
    import readline

    from stride.commands.console import Console

    class FakeClient:
        sent_hooks: list = []

        def subscribe(self, fn):
            pass

    con = Console(FakeClient())
    for line, text, want in (("", "wa", ["walk-to ", "watch "]), ("param ", "rate_b", ["rate_balance "]),
                             ("step 0.1 0 --foot ", "l", ["left "]), ("torque ", "o", ["on ", "off "]),
                             ("step 1 2 ", "--d", ["--duration ", "--double-support "])):
        monkeypatch.setattr(readline, "get_line_buffer", lambda line=line: line + text)
        monkeypatch.setattr(readline, "get_begidx", lambda line=line: len(line))
        got = []
        while (m := con.complete(text, len(got))) is not None:
            got.append(m)
        assert got == want, line
    for op in ("walk-to", "step", "path", "velocity", "load", "force", "param"):
        text = con.help_text(op)
        assert "usage:" in text and ("(m" in text or "(rad" in text or "unit" in text or "(kg" in text), op
