"""Child processes of the host tools (the POSIX firmware, QEMU): start the firmware and read
the link names it announces, and stop a child for good (terminate, then kill) with its pipes
closed, so no run leaves an orphan behind."""

from __future__ import annotations

import subprocess
from collections.abc import Sequence


def stop(proc: subprocess.Popen | None, timeout: float = 3.0) -> str:
    """Terminate `proc` (kill it if it does not go within `timeout` s), close its pipes and
    return what it left on stderr (empty when stderr was not a pipe)."""
    if proc is None:
        return ""
    err = ""
    if proc.poll() is None:
        proc.terminate()
        try:
            _, err = proc.communicate(timeout=timeout)
        except subprocess.TimeoutExpired:
            proc.kill()
            _, err = proc.communicate()
    else:
        try:
            _, err = proc.communicate(timeout=timeout)
        except (ValueError, subprocess.TimeoutExpired):   # pipes already closed / still held
            pass
    for f in (proc.stdin, proc.stdout, proc.stderr):
        if f and not f.closed:
            f.close()
    return err or ""


def start_firmware(cmd: Sequence[str]) -> tuple[subprocess.Popen, dict[str, str]]:
    """Start a firmware executable whose stdout announces `LINK <spec> <name>` lines and then
    `READY`; returns the process and {spec: name}. Raises RuntimeError (with its stderr) when it
    exits before READY."""
    proc = subprocess.Popen(list(cmd), stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    names: dict[str, str] = {}
    assert proc.stdout is not None
    for line in proc.stdout:
        if line.startswith("LINK "):
            _, spec, name = line.split()
            names[spec] = name
        elif line.startswith("READY"):
            return proc, names
    err = stop(proc)
    raise RuntimeError(f"{cmd[0]} did not start: {err.strip()}")


def start_firmware_on_mock(fw: str, bus: str) -> tuple[subprocess.Popen, dict[str, str]]:
    """The POSIX firmware on a mock servo bus at `bus` (`stride mock-servos`' pseudo-terminal),
    with a pty and an slcan-pty host link (see link_spec). The mock answers from another
    process: on a busy machine a reply can be late by more than the 20 ms a pseudo-terminal
    bus gets by default, so the firmware waits 100 ms more before it counts a reply lost."""
    return start_firmware([fw, "--bus", bus, "--link", "pty", "--link", "slcan-pty", "--reply-margin-us", "100000"])


def link_spec(names: dict[str, str], transport: str) -> str:
    """The --link value of a firmware started by start_firmware_on_mock: "serial" or "can"."""
    if transport == "can":
        return f"can:slcan:{names['slcan-pty']}:sleep_after_open=0"
    return f"serial:{names['pty']}"
