"""Hardware-in-the-loop suite: one set of tests for every target the firmware runs on.

  --target posix            (default) build/host/ports/posix/stride_fw, or --fw PATH / $STRIDE_FW
                            (e.g. a sanitizer build), against `stride mock-servos` on a PTY
  --target qemu             the STM32F4 image (build/stm32f4/stride_fw.elf) in
                            qemu-system-arm -M netduinoplus2 against `stride mock-servos --tcp`
  --target serial:/dev/ttyACM0[@BAUD]   a real board on its host-link USART, real servos
  --target can:slcan:/dev/ttyACM0@115200 (any `stride console` CAN link string): the same on CAN
  --target tcp:HOST:PORT    a board whose link comes over TCP (a serial-to-TCP bridge, or the
                            image that `stride qemu` runs: its LINK line)

For posix and qemu the suite starts the firmware itself, with mock servos on its bus; on a
real board it connects to the running firmware. Tests that move a real robot run only with
--allow-motion (on the emulated targets the mock servos stand in, so they always run); the
others (boot, heartbeat, commands and refusals, watchdog, error reporting, servo scan) are
safe on a powered robot with its servos unloaded. A test that a target cannot run is skipped
with the reason (e.g. CAN on QEMU, which has no CAN model)."""

from __future__ import annotations

import os
import subprocess
from pathlib import Path

import pytest

from stride import native
from stride.dxl.testing import MockServos
from stride.link import catalogue as cat
from stride.link.client import LinkClient
from stride.procs import link_spec, start_firmware_on_mock, stop

REPO = Path(__file__).resolve().parents[1]
REF = REPO / "models" / "ref_biped"


def pytest_addoption(parser):
    g = parser.getgroup("stride hil")
    g.addoption("--target", default="posix", help="posix | qemu | serial:DEVICE[@BAUD] | can:INTERFACE:CHANNEL | tcp:HOST:PORT")
    g.addoption("--allow-motion", action="store_true", help="run the tests that move a real robot")
    g.addoption("--fw", default=None, help="POSIX firmware executable (default $STRIDE_FW or the build's stride_fw)")


class Target:
    """A running board: its link(s), and the mock servos when it has them."""

    kind = "hardware"
    mock: MockServos | None = None
    transports: tuple[str, ...] = ("serial",)

    def __init__(self, link: str) -> None:
        self._link = link
        self.transports = ("can",) if link.startswith("can:") else ("serial",)

    def link(self, transport: str | None = None) -> str:
        return self._link

    def connect(self, transport: str | None = None, **kw) -> LinkClient:
        kw.setdefault("ack_timeout", 3.0)
        c = LinkClient.open(self.link(transport), **kw)
        if self.kind == "hardware":
            # a board that keeps running between tests and runs: the last test's (or run's)
            # host going away latched host_lost, which is the suite's own doing, not the
            # board's. Clear that bit alone; any other latched error stays for the tests to see
            try:
                if int(c.wait_heartbeat(3.0)["errors"]) & HOST_LOST:
                    c.clear_errors(HOST_LOST)
                    c.wait_heartbeat(3.0)
            except BaseException:
                c.close()
                raise
        return c

    @property
    def emulated(self) -> bool:
        return self.mock is not None

    def servo(self, dxl_id: int, field: str) -> int:
        assert self.mock is not None
        return self.mock.get(dxl_id, field)

    def ids(self) -> list[int]:
        assert self.mock is not None
        return [int(i) for i in self.mock.control("ids").split()]

    def close(self) -> None:
        pass


class PosixTarget(Target):
    kind = "posix"
    transports = ("serial", "can")

    def __init__(self, fw: Path) -> None:
        if not fw.exists():
            pytest.fail(f"{fw} missing: run `make build` (or give --fw)")
        self.mock = MockServos("--model", str(REF), "--seed", "3")
        self.mock.__enter__()
        self.proc: subprocess.Popen[str] | None = None
        try:
            self.proc, self.names = start_firmware_on_mock(str(fw), self.mock.path)
        except BaseException:
            self.close()
            raise

    def link(self, transport: str | None = None) -> str:
        return link_spec(self.names, transport or "serial")

    def close(self) -> None:
        stop(self.proc)
        self.proc = None
        if self.mock is not None:
            self.mock.close()


class QemuTarget(Target):
    kind = "qemu"
    transports = ("serial",)

    def __init__(self, mode: int = 0) -> None:
        from stride.qemu import QemuBoard

        self.mock = MockServos("--model", str(REF), "--seed", "3", "--tcp", "127.0.0.1:0")
        self.mock.__enter__()
        self.board = None
        try:
            self.board = QemuBoard(self.mock.path, mode=mode)
            self.board.read_until("READY")
        except BaseException:
            self.close()
            raise

    def link(self, transport: str | None = None) -> str:
        return self.board.link

    def close(self) -> None:
        if self.board is not None:
            self.board.close()
        if self.mock is not None:
            self.mock.close()


BOARD_LINKS = ("serial:", "can:", "tcp:")  # a running board's link (`stride console --link` strings)
# the heartbeat's error bit for a silent host
HOST_LOST = 1 << next(b for b, name in cat.ERROR_BITS.items() if name == "host_lost")


@pytest.fixture(scope="session", autouse=True)
def hardware_settings_kept(request):
    """A real board keeps its parameters between runs (the emulated ones start fresh each
    test): what the suite changes (telemetry rates, the host timeout) is put back as it was
    found when the run ends, and the host loss its own disconnect latches is cleared."""
    t = request.config.getoption("--target")
    if not t.startswith(BOARD_LINKS):
        yield
        return
    from stride.link.params import table

    tgt = Target(t)
    with tgt.connect() as c:
        found = {p.name: c.param_get(p.name) for p in table()}
    yield
    with tgt.connect() as c:
        for name, value in found.items():
            if c.param_get(name) != value:
                c.param_set(name, value)


def make_target(config, mode: int = 0) -> Target:
    t = config.getoption("--target")
    if t == "posix":
        fw = config.getoption("--fw") or os.environ.get("STRIDE_FW") or str(native.posix_firmware())
        return PosixTarget(Path(fw))
    if t == "qemu":
        from stride.qemu import QemuError, image_path, qemu_binary

        if qemu_binary() is None:
            pytest.skip("qemu-system-arm not installed")
        if not image_path().exists():
            pytest.fail(f"{image_path()} missing: run `make firmware`")
        try:
            return QemuTarget(mode)
        except QemuError as exc:
            pytest.fail(str(exc))
    if t.startswith(BOARD_LINKS):
        return Target(t)
    raise pytest.UsageError(f"--target '{t}': posix, qemu, serial:DEVICE, can:INTERFACE:CHANNEL or tcp:HOST:PORT")


@pytest.fixture
def board(request):
    tgt = make_target(request.config)
    try:
        yield tgt
    finally:
        tgt.close()


@pytest.fixture
def motion(request, board):
    """Marks a test that moves the robot: on a real board only with --allow-motion."""
    if not board.emulated and not request.config.getoption("--allow-motion"):
        pytest.skip("moves the robot: run with --allow-motion (robot lifted or on the floor, clear of people)")
    return True


@pytest.fixture
def target_kind(request) -> str:
    t = request.config.getoption("--target")
    return t.split(":", 1)[0]
