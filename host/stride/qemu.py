"""Runs the STM32F4 firmware image (build/stm32f4/stride_fw.elf, `make firmware`) in
`qemu-system-arm -M netduinoplus2` (an STM32F405): USART1, the servo bus, connects as a TCP
client to a mock servo bus (`stride mock-servos --tcp`, or the simulator's listener); USART2,
the host link, listens on a loopback TCP port for LinkClient (`tcp:127.0.0.1:PORT`); USART3,
the text console, goes to the process's stdout (READY, BENCH and CRASH lines).

The image's launch mode (real time, lockstep, bench, crash test) is a word QEMU writes into
the boot block at 0x20000000 before the CPU starts; a robot model other than the built-in one
goes into the flash model slot (0x08040000, sector 6: a little-endian u32 length, then the blob). Both
are the image's own interfaces (firmware/ports/stm32f4/stm32f4_port.h), not emulator tricks:
on a board the slot is flashed with st-flash and the mode word is never set.

What QEMU 7.2 models of this board (checked in its source, hw/arm/stm32f405_soc.c, and by
running the image): the Cortex-M4F with FPU, NVIC and SysTick; USART1..6 (receive interrupt;
no transmit interrupt, every write is sent at once); TIM2..TIM5 from a fixed 1 GHz clock, the
prescaler honoured; SYSCFG, EXTI, ADC, SPI. RCC, GPIO, DMA, IWDG, bxCAN and the flash
interface are unimplemented (reads 0, writes ignored): the image detects the emulator by RCC
reading 0 and reports CAN as absent."""

from __future__ import annotations

import os
import shutil
import socket
import struct
import subprocess
import tempfile
import time
from pathlib import Path

from .native import build_dir

MODE_MAGIC = 0x53540000
MODE_LOCKSTEP = 0x1
MODE_BENCH = 0x2
MODE_CRASH = 0x4
MODE_STACK = 0x8  # test only: the stack run into its MPU guard right after READY
BOOT_BLOCK = 0x20000000
MODEL_SLOT = 0x08040000  # the linker script's MODEL region (_model_slot; test_stm32f4_image checks)


class QemuError(RuntimeError):
    pass


def image_path() -> Path:
    """$STRIDE_IMAGE, else build/stm32f4/stride_fw.elf next to the host build."""
    env = os.environ.get("STRIDE_IMAGE")
    return Path(env) if env else build_dir().parent / "stm32f4" / "stride_fw.elf"


def bench_image_path() -> Path:
    """The bench image (the same firmware plus the per-stage instruction probe), built beside
    the shipped one by `make firmware`: $STRIDE_BENCH_IMAGE, else build/stm32f4/stride_fw_bench.elf."""
    env = os.environ.get("STRIDE_BENCH_IMAGE")
    return Path(env) if env else build_dir().parent / "stm32f4" / "stride_fw_bench.elf"


def qemu_binary() -> str | None:
    return shutil.which("qemu-system-arm")


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class QemuBoard:
    """One emulated board. bus: "HOST:PORT" of the servo bus server (None: no bus wired).
    model_blob: a compiled model for the flash slot (None: the image's built-in one).
    icount: run with -icount shift=0 (virtual time counts instructions: 1 ns each)."""

    def __init__(self, bus: str | None, mode: int = 0, model_blob: bytes | None = None, icount: bool = False,
                 image: Path | None = None, wait_for_link: bool = False) -> None:
        self.image = Path(image) if image else image_path()
        qemu = qemu_binary()
        if qemu is None:
            raise QemuError("qemu-system-arm not installed (scripts/setup.sh installs it)")
        if not self.image.exists():
            raise QemuError(f"{self.image} missing: run `make firmware`")
        self.tmp = tempfile.TemporaryDirectory(prefix="stride-qemu-")
        self.link_port = free_port()
        self.link = f"tcp:127.0.0.1:{self.link_port}"
        cmd = [qemu, "-M", "netduinoplus2", "-display", "none", "-monitor", "none", "-nodefaults",
               "-kernel", str(self.image)]
        if bus:
            host, _, port = bus.rpartition(":")
            cmd += ["-chardev", f"socket,id=bus,host={host},port={port},nodelay=on", "-serial", "chardev:bus"]
        else:
            cmd += ["-serial", "null"]
        wait = "on" if wait_for_link else "off"
        cmd += ["-chardev", f"socket,id=link,host=127.0.0.1,port={self.link_port},server=on,wait={wait},nodelay=on",
                "-serial", "chardev:link", "-serial", "stdio"]
        if mode:
            cmd += ["-device", f"loader,addr={BOOT_BLOCK:#x},data={MODE_MAGIC | mode:#x},data-len=4"]
        if model_blob is not None:
            slot = Path(self.tmp.name) / "model_slot.bin"
            slot.write_bytes(struct.pack("<I", len(model_blob)) + model_blob)
            cmd += ["-device", f"loader,file={slot},addr={MODEL_SLOT:#x},force-raw=on"]
        if icount:
            cmd += ["-icount", "shift=0"]
        self.cmd = cmd
        self.proc = subprocess.Popen(cmd, stdin=subprocess.DEVNULL, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                                     text=True, bufsize=1)
        self.lines: list[str] = []

    def read_until(self, prefix: str, timeout: float = 20.0) -> str:
        """Console lines up to the first that starts with prefix (kept in self.lines)."""
        import select

        assert self.proc.stdout is not None
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            if not select.select([self.proc.stdout], [], [], max(0.0, end - time.monotonic()))[0]:
                break
            line = self.proc.stdout.readline()
            if not line:
                raise QemuError(f"QEMU exited: {self.proc.stderr.read().strip() if self.proc.stderr else ''}; "
                                f"console: {self.lines[-5:]}")
            line = line.rstrip("\r\n")
            self.lines.append(line)
            if line.startswith(prefix):
                return line
        raise QemuError(f"no '{prefix}' line on the console within {timeout} s; console: {self.lines[-5:]}")

    def drain(self, quiet: float = 0.5) -> list[str]:
        """The console lines waiting now (and any that follow within `quiet` seconds of the
        last), kept in self.lines too."""
        import select

        assert self.proc.stdout is not None
        got = []
        while select.select([self.proc.stdout], [], [], quiet)[0]:
            line = self.proc.stdout.readline()
            if not line:
                break
            got.append(line.rstrip("\r\n"))
        self.lines += got
        return got

    def close(self) -> None:
        from .procs import stop

        stop(self.proc)
        self.tmp.cleanup()

    def __enter__(self) -> "QemuBoard":
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
