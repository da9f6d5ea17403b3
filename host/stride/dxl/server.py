"""Serves an emulated bus on a pseudo-terminal (prints `PTY <path>`) or TCP (prints
`TCP <host>:<port>`) as the first line of stdout, and reads control lines (fault
injection, register peeks) from stdin, answering each with one `OK ...`/`ERR ...` line.
Single-threaded: one selector over the serial side and stdin."""

from __future__ import annotations

import heapq
import itertools
import os
import selectors
import socket
import sys
import termios
import time
import tty
from typing import TextIO

from .bus import Bus


class _Transport:
    def fileno(self) -> int: ...  # pragma: no cover
    def read(self) -> bytes: ...  # pragma: no cover
    def write(self, data: bytes) -> None: ...  # pragma: no cover


class PtyTransport:
    """The mock holds the master side; clients open the slave path like a serial port."""

    def __init__(self) -> None:
        self.master, self.slave = os.openpty()
        tty.setraw(self.slave)
        attrs = termios.tcgetattr(self.slave)
        attrs[3] &= ~termios.ECHO
        termios.tcsetattr(self.slave, termios.TCSANOW, attrs)
        os.set_blocking(self.master, False)
        self.path = os.ttyname(self.slave)

    def banner(self) -> str:
        return f"PTY {self.path}"

    def fileno(self) -> int:
        return self.master

    def read(self) -> bytes:
        try:
            return os.read(self.master, 4096)
        except (BlockingIOError, OSError):
            return b""

    def write(self, data: bytes) -> None:
        view = memoryview(data)
        while view:
            try:
                n = os.write(self.master, view)
                view = view[n:]
            except BlockingIOError:
                time.sleep(0.0005)

    def close(self) -> None:
        for fd in (self.master, self.slave):
            try:
                os.close(fd)
            except OSError:
                pass


class TcpTransport:
    """One client at a time; a new connection replaces the old one."""

    def __init__(self, host: str, port: int) -> None:
        self.listener = socket.create_server((host, port))
        self.listener.setblocking(False)
        self.host, self.port = self.listener.getsockname()[:2]
        self.conn: socket.socket | None = None

    def banner(self) -> str:
        return f"TCP {self.host}:{self.port}"

    def write(self, data: bytes) -> None:
        if self.conn is not None:
            try:
                self.conn.sendall(data)
            except OSError:
                self.conn = None

    def close(self) -> None:
        if self.conn is not None:
            self.conn.close()
        self.listener.close()


def serve(bus: Bus, transport: PtyTransport | TcpTransport, control: TextIO | None = None,
          out: TextIO = sys.stdout, max_seconds: float | None = None, pace_baud: int = 0) -> None:
    """Run until stdin closes (when control is given), or forever / max_seconds.

    Replies are scheduled, not slept for: each is due its delay (Return Delay Time, plus
    the injected latency for the first) after the reply before it in the same request, so
    the bus keeps listening while replies wait, as servos do. With pace_baud, the wire is emulated too:
    a request counts as received one wire time (10 bits per byte) after its bytes came,
    and each reply is handed over when its last byte would have arrived at that rate."""
    sel = selectors.DefaultSelector()
    if isinstance(transport, PtyTransport):
        sel.register(transport.master, selectors.EVENT_READ, "serial")
    else:
        sel.register(transport.listener, selectors.EVENT_READ, "accept")
    if control is not None:
        try:
            sel.register(control, selectors.EVENT_READ, "control")
        except (PermissionError, ValueError, OSError):
            control = None  # /dev/null or a regular file: no control lines, serve on
    print(transport.banner(), file=out, flush=True)
    t_end = None if max_seconds is None else time.monotonic() + max_seconds
    ctl_buf = b""
    pending: list[tuple[float, int, bytes]] = []  # heap by due time
    order = itertools.count()
    try:
        while t_end is None or time.monotonic() < t_end:
            timeout = 0.2
            if pending:
                wait = pending[0][0] - time.perf_counter()
                if wait <= 0.0005:
                    _spin_until(pending[0][0])
                    transport.write(heapq.heappop(pending)[2])
                    continue
                timeout = min(timeout, wait - 0.0005)
            for key, _ in sel.select(timeout=timeout):
                if key.data == "serial":
                    data = transport.read() if isinstance(transport, PtyTransport) else _recv(transport, sel)
                    if data:
                        t = time.perf_counter()
                        if pace_baud:
                            t += 10.0 * len(data) / pace_baud
                            _spin_until(t)
                        # the replies to one request follow each other; replies to different
                        # requests are not queued behind each other (a late one is just late)
                        for reply in bus.receive(data):
                            t += reply.delay
                            if pace_baud:
                                t += 10.0 * len(reply.data) / pace_baud
                            heapq.heappush(pending, (t, next(order), reply.data))
                elif key.data == "accept":
                    conn, _ = transport.listener.accept()
                    conn.setblocking(True)
                    conn.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
                    if transport.conn is not None:
                        sel.unregister(transport.conn)
                        transport.conn.close()
                    transport.conn = conn
                    pending.clear()  # a new client does not get the old one's replies
                    sel.register(conn, selectors.EVENT_READ, "serial")
                elif key.data == "control":
                    chunk = os.read(control.fileno(), 4096)  # type: ignore[union-attr]
                    if not chunk:
                        return
                    ctl_buf += chunk
                    while b"\n" in ctl_buf:
                        line, ctl_buf = ctl_buf.split(b"\n", 1)
                        if line.strip():
                            print(bus.control(line.decode(errors="replace")), file=out, flush=True)
    finally:
        transport.close()


def _recv(transport: TcpTransport, sel: selectors.BaseSelector) -> bytes:
    conn = transport.conn
    if conn is None:
        return b""
    try:
        data = conn.recv(4096)
    except OSError:
        data = b""
    if not data:
        sel.unregister(conn)
        conn.close()
        transport.conn = None
    return data


def _spin_until(t: float) -> None:
    """Busy-wait the last fraction of a millisecond (Return Delay Time is in us)."""
    while time.perf_counter() < t:
        pass
