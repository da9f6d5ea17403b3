"""hil_tests/ against a board it did not start, as on the bench (`--target serial:DEVICE`,
`--target can:...`): a POSIX firmware on mock servos stands in for the board, linked over
pseudo-terminals, and keeps running from one run of the suite to the next as a real board
does. The suite must pass again on the same board, over serial, CAN and TCP, and leave its
parameters as it found them."""

from __future__ import annotations

import subprocess
import sys

import pytest

from stride import native
from stride.dxl.testing import MockServos
from stride.link.client import LinkClient
from stride.link.params import table
from stride.procs import link_spec, start_firmware, stop

REPO = native.REPO_ROOT


def suite(target: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", "hil_tests",
                           "--target", target, "--allow-motion"], cwd=REPO, capture_output=True, text=True,
                          timeout=600)


@pytest.mark.timeout(900)
def test_the_suite_passes_again_on_a_board_that_keeps_running():
    fw = native.posix_firmware()
    if not fw.exists():
        pytest.fail(f"{fw} missing: run `make build`")
    with MockServos("--model", str(REPO / "models" / "ref_biped"), "--seed", "3") as mock:
        # its links as a board's: a serial port, slcan CAN, and TCP (a serial-to-TCP bridge)
        proc, names = start_firmware([str(fw), "--bus", mock.path, "--link", "pty", "--link", "slcan-pty",
                                      "--link", "tcp:127.0.0.1:0", "--reply-margin-us", "100000"])
        try:
            serial, can, tcp = link_spec(names, "serial"), link_spec(names, "can"), f"tcp:{names['tcp:127.0.0.1:0']}"
            with LinkClient.open(serial, ack_timeout=3.0) as c:  # as booted (the model sets some)
                booted = {p.name: c.param_get(p.name) for p in table()}
            for target in (serial, serial, can, tcp):
                r = suite(target)
                # the run before latched host_lost when its host went away; the board's
                # settings are the ones the last run put back
                assert r.returncode == 0, f"--target {target}:\n{r.stdout[-4000:]}\n{r.stderr[-2000:]}"
                assert " passed" in r.stdout.splitlines()[-1], r.stdout[-500:]
            with LinkClient.open(serial, ack_timeout=3.0) as c:
                now = {p.name: c.param_get(p.name) for p in table()}
            changed = {k: (booted[k], v) for k, v in now.items() if v != booted[k]}
            assert not changed, f"the suite left parameters changed (as booted, now): {changed}"
        finally:
            stop(proc)
