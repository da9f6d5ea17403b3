"""Runs `stride mock-servos` as a child process for tests and benchmarks: waits for its
`PTY <path>` / `TCP host:port` line, sends control lines, and always stops it (closing
its stdin ends it; kill as a last resort) so no process or pty outlives the caller."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path


class MockServos:
    def __init__(self, *args: str) -> None:
        self.args = [sys.executable, "-m", "stride", "mock-servos", *args]
        self.proc: subprocess.Popen[str] | None = None
        self.path = ""

    def __enter__(self) -> "MockServos":
        self.proc = subprocess.Popen(self.args, stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                                     stderr=subprocess.PIPE, text=True, bufsize=1,
                                     cwd=Path(__file__).resolve().parents[2])
        assert self.proc.stdout is not None
        line = self.proc.stdout.readline().split()
        if len(line) != 2 or line[0] not in ("PTY", "TCP"):
            err = self.proc.stderr.read() if self.proc.stderr else ""
            self.close()
            raise RuntimeError(f"mock-servos did not start: first line {line!r}, stderr: {err.strip()}")
        self.kind, self.path = line
        return self

    def control(self, line: str) -> str:
        """Send one control line; returns the answer without its OK; raises on ERR."""
        assert self.proc is not None and self.proc.stdin is not None and self.proc.stdout is not None
        self.proc.stdin.write(line.rstrip("\n") + "\n")
        self.proc.stdin.flush()
        answer = self.proc.stdout.readline().strip()
        if not answer.startswith("OK"):
            raise RuntimeError(f"mock-servos refused '{line}': {answer or '(no answer)'}")
        return answer[2:].strip()

    def get(self, dxl_id: int, field: str) -> int:
        return int(self.control(f"get {dxl_id} {field}"))

    def close(self) -> None:
        if self.proc is None:
            return
        try:
            if self.proc.stdin:
                self.proc.stdin.close()
            self.proc.wait(timeout=5)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            self.proc.wait()
        finally:
            for f in (self.proc.stdout, self.proc.stderr):
                if f:
                    f.close()
            self.proc = None

    def __exit__(self, *exc: object) -> None:
        self.close()
