"""Transports of the host link, chosen by a LINK string:

  serial:/dev/ttyACM0[@BAUD]        COBS-framed records over a serial port (pyserial)
  tcp:HOST:PORT                     the same framing over TCP (the POSIX firmware's tcp: link)
  can:INTERFACE:CHANNEL             python-can Bus(interface, channel): socketcan, slcan,
                                    pcan, kvaser, ... e.g. can:socketcan:can0,
                                    can:slcan:/dev/ttyACM0@115200, can:slcan:socket://HOST:PORT
  sim                               the MuJoCo simulation (filled in by the simulation issue)

Options follow as :key=value: node=N (the board's node ID, default 1); for can:, any other
option (bitrate=500000, sleep_after_open=0, ...) is passed to python-can's Bus."""

from __future__ import annotations

import socket
import time
from collections import deque
from dataclasses import dataclass, field
from typing import Any

from .framing import Deframer, encode_frame


class LinkSpecError(ValueError):
    """A LINK string that cannot be understood or opened."""


@dataclass
class LinkSpec:
    kind: str
    target: str
    node: int = 1
    options: dict[str, Any] = field(default_factory=dict)


def _value(text: str) -> Any:
    for conv in (int, float):
        try:
            return conv(text)
        except ValueError:
            pass
    return {"true": True, "false": False}.get(text.lower(), text)


def parse_link(spec: str) -> LinkSpec:
    kind, _, rest = spec.partition(":")
    parts = rest.split(":") if rest else []
    options: dict[str, Any] = {}
    while parts and "=" in parts[-1] and "/" not in parts[-1]:
        key, _, val = parts.pop().partition("=")
        options[key] = _value(val)
    target = ":".join(parts)
    node = options.pop("node", 1)
    if not isinstance(node, int) or not 1 <= node <= 15:
        raise LinkSpecError(f"link '{spec}': node must be 1..15, got {node}")
    if kind == "sim":
        return LinkSpec("sim", target, node, options)
    if kind in ("serial", "tcp", "can") and not target:
        raise LinkSpecError(f"link '{spec}': {kind}: needs a target (see `stride console --help`)")
    if kind == "tcp" and target.rpartition(":")[2].isdigit() is False:
        raise LinkSpecError(f"link '{spec}': expected tcp:HOST:PORT")
    if kind == "can" and ":" not in target:
        raise LinkSpecError(f"link '{spec}': expected can:INTERFACE:CHANNEL")
    if kind not in ("serial", "tcp", "can"):
        raise LinkSpecError(f"link '{spec}': unknown kind '{kind}' (serial:, tcp:, can:, sim)")
    return LinkSpec(kind, target, node, options)


class Transport:
    """Moves (CAN ID, data) frames; recv returns None on timeout."""
    description = ""

    def send(self, can_id: int, data: bytes) -> None:
        raise NotImplementedError

    def recv(self, timeout: float) -> tuple[int, bytes] | None:
        raise NotImplementedError

    def recv_ready(self) -> list[tuple[int, bytes]]:
        """Every frame already received, without waiting."""
        out = []
        while (frame := self.recv(0.0)) is not None:
            out.append(frame)
        return out

    def close(self) -> None:
        pass


class _FramedStream(Transport):
    READ_SIZE = 4096   # bytes a _read asks for at most

    def __init__(self) -> None:
        self.deframer = Deframer()
        self._frames: deque[tuple[int, bytes]] = deque()

    def _read(self, timeout: float) -> bytes:
        raise NotImplementedError

    def _write(self, data: bytes) -> None:
        raise NotImplementedError

    def send(self, can_id: int, data: bytes) -> None:
        self._write(encode_frame(can_id, data))

    def recv(self, timeout: float) -> tuple[int, bytes] | None:
        deadline = time.monotonic() + timeout
        while not self._frames:
            left = deadline - time.monotonic()
            chunk = self._read(max(left, 0.0))   # timeout 0: take what is there, never wait
            if chunk:
                self._frames.extend(self.deframer.feed(chunk))
            elif left <= 0:
                return None
        return self._frames.popleft()

    def recv_ready(self) -> list[tuple[int, bytes]]:
        # what the stream holds now, in as few reads as it takes (one, a tick's telemetry
        # being far below a read's size), instead of a read per frame and one more to
        # find the stream empty
        while True:
            chunk = self._read(0.0)
            if chunk:
                self._frames.extend(self.deframer.feed(chunk))
            if len(chunk) < self.READ_SIZE:
                break
        out = list(self._frames)
        self._frames.clear()
        return out


class SerialTransport(_FramedStream):
    def __init__(self, target: str) -> None:
        super().__init__()
        import serial  # pyserial

        path, _, baud = target.partition("@")
        try:
            self.port = serial.serial_for_url(path, baudrate=int(baud or 115200), timeout=0.05, write_timeout=1.0)
        except (serial.SerialException, ValueError) as exc:
            raise LinkSpecError(f"cannot open serial port {path}: {exc}") from None
        self.description = f"serial {path}"
        self._write(b"\x00")  # end any partial record the board may hold

    def _read(self, timeout: float) -> bytes:
        self.port.timeout = min(timeout, 0.05)
        n = max(1, self.port.in_waiting)
        return self.port.read(n)

    def _write(self, data: bytes) -> None:
        self.port.write(data)

    def close(self) -> None:
        self.port.close()


class TcpTransport(_FramedStream):
    def __init__(self, target: str) -> None:
        super().__init__()
        host, _, port = target.rpartition(":")
        try:
            self.sock = socket.create_connection((host or "127.0.0.1", int(port)), timeout=2.0)
        except OSError as exc:
            raise LinkSpecError(f"cannot connect to tcp:{target}: {exc}") from None
        self.sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
        self.description = f"tcp {target}"

    def _read(self, timeout: float) -> bytes:
        self.sock.settimeout(min(timeout, 0.05))
        try:
            data = self.sock.recv(self.READ_SIZE)
        except (TimeoutError, BlockingIOError):
            return b""
        if not data:
            raise ConnectionError("the board closed the TCP connection")
        return data

    def _write(self, data: bytes) -> None:
        self.sock.sendall(data)

    def close(self) -> None:
        self.sock.close()


class CanTransport(Transport):
    def __init__(self, target: str, options: dict[str, Any]) -> None:
        import can

        interface, _, channel = target.partition(":")
        try:
            self.bus = can.Bus(interface=interface, channel=channel, **options)
        except (can.CanError, ValueError, ImportError, OSError) as exc:
            raise LinkSpecError(f"cannot open CAN {interface} channel {channel}: {exc}") from None
        self._can = can
        self.description = f"CAN {interface} {channel}"

    def send(self, can_id: int, data: bytes) -> None:
        self.bus.send(self._can.Message(arbitration_id=can_id, data=data, is_extended_id=False))

    def recv(self, timeout: float) -> tuple[int, bytes] | None:
        deadline = time.monotonic() + timeout
        while True:
            left = deadline - time.monotonic()
            if left <= 0:
                return None
            msg = self.bus.recv(left)
            if msg is None:
                return None
            if msg.is_extended_id or msg.is_remote_frame or msg.is_error_frame:
                continue
            return msg.arbitration_id, bytes(msg.data)

    def close(self) -> None:
        self.bus.shutdown()


def open_transport(spec: LinkSpec) -> Transport:
    if spec.kind == "serial":
        return SerialTransport(spec.target)
    if spec.kind == "tcp":
        return TcpTransport(spec.target)
    if spec.kind == "can":
        return CanTransport(spec.target, spec.options)
    return SimTransport(spec.target)


class SimTransport(TcpTransport):
    """`sim[:MODEL]`: starts `stride sim --realtime` (the firmware driving a MuJoCo robot on
    the wall clock) and connects to the link it announces; stops it again on close."""

    def __init__(self, target: str) -> None:
        import subprocess
        import sys

        cmd = [sys.executable, "-m", "stride", "sim", "--realtime"] + (["--model", target] if target else [])
        self.proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        line = self.proc.stdout.readline()
        if not line.startswith("LINK tcp:"):
            try:
                self.proc.wait(timeout=10)    # it exits after saying why, on stderr
            except subprocess.TimeoutExpired:
                self.proc.kill()
            err = self.proc.stderr.read()
            raise LinkSpecError(f"the simulation did not start: {line.strip() or err.strip()}")
        super().__init__(line.split(None, 1)[1].strip()[len("tcp:"):])
        self.description = f"sim ({self.description})"

    def close(self) -> None:
        super().close()
        self.proc.terminate()
        try:
            self.proc.wait(timeout=5)
        except Exception:
            self.proc.kill()
            self.proc.wait()
