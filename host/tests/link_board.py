"""Starts the link test board (build/host/ports/posix/tools/stride_link_echo) on pty, slcan
and TCP transports, and opens LinkClients to it, for the end-to-end link tests."""

from __future__ import annotations

import subprocess
from contextlib import contextmanager

from stride.link.client import LinkClient
from stride.native import posix_dir

TRANSPORTS = ("serial", "tcp", "can")


def echo_path():
    path = posix_dir() / "tools" / "stride_link_echo"
    if not path.exists():
        raise FileNotFoundError(f"{path} not built: run `make build`")
    return path


class Board:
    def __init__(self, *extra: str, specs=("pty", "slcan-pty", "tcp:0")) -> None:
        args = [str(echo_path())]
        for s in specs:
            args += ["--link", s]
        self.proc = subprocess.Popen(args + list(extra), stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        self.names: dict[str, str] = {}
        self.lines: list[str] = []
        for line in self.proc.stdout:
            if line.startswith("LINK "):
                _, spec, name = line.split()
                self.names[spec] = name
            elif line.startswith("READY"):
                break
        else:
            raise RuntimeError(f"link board did not start: {self.proc.stderr.read()}")

    def link(self, transport: str) -> str:
        if transport == "serial":
            return f"serial:{self.names['pty']}"
        if transport == "tcp":
            return f"tcp:{self.names['tcp:0']}"
        if transport == "can":
            return f"can:slcan:{self.names['slcan-pty']}:sleep_after_open=0"
        raise KeyError(transport)

    def close(self) -> str:
        self.proc.terminate()
        try:
            out, _ = self.proc.communicate(timeout=3)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            out, _ = self.proc.communicate()
        return out


@contextmanager
def board(*extra: str, **kw):
    b = Board(*extra, **kw)
    try:
        yield b
    finally:
        b.close()


@contextmanager
def client(b: Board, transport: str, **kw):
    c = LinkClient.open(b.link(transport), **kw)
    try:
        yield c
    finally:
        c.close()
