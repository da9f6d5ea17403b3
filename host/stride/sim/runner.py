"""Runs the real POSIX firmware against a MuJoCo robot through the mock Dynamixel bus, in
lockstep: the physics advances one control period each time the firmware's goal-position
SYNC_WRITE arrives, and the read that follows returns the new state. The firmware's clock is
then virtual (stride_fw --lockstep), so runs are deterministic and faster than real time.
The host side speaks to the firmware over its real link (TCP) with the real LinkClient,
driven tick by tick instead of by threads. With realtime=True the firmware and the physics
follow the wall clock instead, for interactive use with `stride console`."""

from __future__ import annotations

import os
import select
import socket
import subprocess
import tempfile
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..dxl import protocol as P
from ..dxl.bus import Bus
from ..dxl.control_table import table
from ..dxl.faults import Faults
from ..dxl.server import PtyTransport
from ..dxl.servo import EmulatedServo
from ..link import catalogue as cat
from ..link.client import LinkClient
from ..link.transports import LinkSpecError, TcpTransport
from ..model.compiler import pack
from ..model.spec import RobotDescription
from ..native import posix_firmware
from ..procs import stop
from .faults import GoalAudit
from .referee import Referee
from .servos import MujocoServos
from .world import SimWorld

GOAL_POSITION = 116
INDIRECT_DATA = 224      # the driver's sequence-checked goal window (Indirect Data 1)
HEARTBEAT_PERIOD = 0.1   # s of simulated time between host heartbeats


class SimError(RuntimeError):
    pass


class LockstepBus(Bus):
    """The mock bus whose clock is the simulation's: a goal write advances it one period."""

    def __init__(self, servos, backend, period: float, faults: Faults, on_tick: Callable[[], None]) -> None:
        self.vtime = 0.0
        self.period = period
        self.on_tick = on_tick
        self.ticked = False
        self.observers: list[Callable[[P.Packet], None]] = []   # see every instruction (sim/faults.py)
        super().__init__(servos, backend=backend, clock=lambda: self.vtime, faults=faults)

    def handle(self, pkt: P.Packet):
        for fn in self.observers:
            fn(pkt)
        if pkt.inst == P.Inst.SYNC_WRITE and len(pkt.params) >= 2:
            addr = pkt.params[0] | (pkt.params[1] << 8)
            if addr in (GOAL_POSITION, INDIRECT_DATA):
                self.on_tick()             # the firmware waits for our reply: a safe boundary
                self.vtime += self.period
                self.ticked = True
        return super().handle(pkt)


@dataclass
class SimRunner:
    robot: RobotDescription
    world: SimWorld
    faults: Faults = field(default_factory=Faults)
    fw_args: list[str] = field(default_factory=list)
    on_tick: list[Callable[["SimRunner"], None]] = field(default_factory=list)
    target: str = "posix"   # "qemu": the STM32F4 image in QEMU, lockstep mode (stride.qemu)

    def __post_init__(self) -> None:
        self.period = 1.0 / self.robot.gait["control_rate_hz"]
        self.referee = Referee(self.world)
        self.backend = MujocoServos(self.world, self.robot)
        servos = []
        q0 = self.world.joint_positions()
        for j in self.robot.joints:
            s = EmulatedServo(j.servo.id, table(j.servo.model), position=self.backend.servo_angle(j.index, q0[j.index]))
            servos.append(s)
        self.bus = LockstepBus(servos, self.backend, self.period, self.faults, self._boundary)
        self.goal_audit = GoalAudit(self.robot, lambda: self.bus.vtime)
        self.bus.observers.append(self.goal_audit)
        self.host_heartbeats = True     # False: the host goes silent (fault injection)
        # the bus runs over loopback TCP here: a PTY's line discipline costs more per byte than
        # the rest of a tick (the firmware's UART HAL takes tcp:HOST:PORT as a serial port)
        self.listener = socket.create_server(("127.0.0.1", 0))
        self.bus_sock: socket.socket | None = None
        self.sync_sock: socket.socket | None = None
        self._sync_held: int | None = None
        self.tmp = tempfile.TemporaryDirectory(prefix="stride-sim-")
        blob = Path(self.tmp.name) / "model.stridemodel"
        blob.write_bytes(pack(self.robot))
        bus_addr = "tcp:127.0.0.1:%d" % self.listener.getsockname()[1]
        self.board = None
        self.link_spec = None
        if self.target == "qemu":
            from ..qemu import MODE_LOCKSTEP, QemuBoard

            # the machine starts once its link has a host (wait_for_link), so no output is lost
            self.board = QemuBoard(bus_addr[4:], mode=MODE_LOCKSTEP, model_blob=blob.read_bytes(), wait_for_link=True)
            self.proc = self.board.proc
            self.link_spec = self.board.link
        elif self.target == "posix":
            # --lockstep-sync: a second connection where we tell the firmware how many
            # instructions we have answered (so a reply we drop on purpose costs no real-time wait)
            cmd = [str(posix_firmware()), "--model", str(blob), "--bus", bus_addr, "--link", "tcp:127.0.0.1:0",
                   "--lockstep", "--lockstep-sync", bus_addr, *self.fw_args]
            self.proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        else:
            raise SimError(f"unknown target '{self.target}' (posix or qemu)")
        try:
            self.listener.settimeout(10.0)
            try:
                self.bus_sock, _ = self.listener.accept()
            except TimeoutError:
                raise SimError(f"the firmware did not open its servo bus: {self.proc.stderr.read().strip()}") from None
            self.bus_sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
            if self.target == "posix":
                self.sync_sock, _ = self.listener.accept()
                self.sync_sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
            if self.board is not None:
                self.client = LinkClient(_connect(self.link_spec[4:]), node=1, heartbeat_period=0,
                                         ack_timeout=1.0, driver=self.drive)
                self.client.joint_names = [j.name for j in self.robot.joints]
                self.board.read_until("READY")
            else:
                while True:
                    line = self.proc.stdout.readline()
                    if not line:
                        raise SimError(f"firmware exited at start: {self.proc.stderr.read().strip()}")
                    if line.startswith("LINK "):
                        self.link_spec = "tcp:" + line.split()[2]
                    if line.startswith("READY"):
                        break
                self.client = LinkClient(TcpTransport(self.link_spec[4:]), node=1, heartbeat_period=0,
                                         ack_timeout=1.0, driver=self.drive)
                self.client.joint_names = [j.name for j in self.robot.joints]
        except BaseException:
            self.close()
            raise
        self._pending: list[bytes] = []
        self.cycles = 0
        self._hb_seq = 0
        self._next_hb = 0.0
        self.ticks = 0
        self.wall_start = time.perf_counter()

    # --- the lockstep loop ---------------------------------------------------------------
    @property
    def sim_time(self) -> float:
        return self.bus.vtime

    def _boundary(self) -> None:
        """Inside the goal write, before the physics step: all firmware output of the tick
        that wrote it is read (up to its TickMark); host traffic sent now is read by the
        firmware at the start of the next tick."""
        self.cycles += 1
        sock = self.client.transport.sock
        while True:
            self.client.poll()
            mark = self.client.latest.get(("TickMark",))
            if mark is not None and int(mark["cycles"]) >= self.cycles:
                break
            if not select.select([sock], [], [], 5.0)[0]:
                raise SimError(f"no TickMark for bus cycle {self.cycles} from the firmware within 5 s")
        if self.host_heartbeats and self.bus.vtime >= self._next_hb:
            self._hb_seq = (self._hb_seq + 1) & 0xFF
            self.client.send("HostHeartbeat", seq=self._hb_seq, protocol=cat.PROTOCOL_VERSION)
            self._next_hb = self.bus.vtime + HEARTBEAT_PERIOD

    def tick(self) -> None:
        """Advance one control period."""
        sock = self.bus_sock
        if self._pending:
            sock.sendall(b"".join(self._pending))
        self._pending = []
        if self._sync_held is not None and self.sync_sock is not None:
            self.sync_sock.sendall(bytes([self._sync_held]))
        self._sync_held = None
        self.bus.ticked = False
        while not self.bus.ticked:
            r, _, _ = select.select([sock], [], [], 5.0)
            data = sock.recv(65536) if r else b""
            if not data:
                if self.proc.poll() is not None:
                    raise SimError(f"firmware exited: {self.proc.stderr.read().strip()}")
                raise SimError("firmware sent nothing on the servo bus for 5 s")
            out = []
            for reply in self.bus.receive(data):
                if self.bus.ticked:
                    self._pending.append(reply.data)   # held until the host has had its say
                else:
                    out.append(reply.data)
            if out:
                sock.sendall(b"".join(out))
            # after the replies: every instruction so far answered (held with the replies)
            count = self.bus.instructions & 0xFF
            if self.bus.ticked:
                self._sync_held = count
            elif self.sync_sock is not None:
                self.sync_sock.sendall(bytes([count]))
        for sid in sorted(self.backend.overloaded):
            self.bus.raise_hardware_error(sid, "overload")
        self.backend.overloaded.clear()
        self.ticks += 1
        self.referee.observe(self.period)
        for fn in self.on_tick:
            fn(self)

    def drive(self, done: Callable[[], bool], timeout: float) -> bool:
        # frames are read only at tick boundaries (up to a TickMark): reading them at any
        # other moment would make what the script sees depend on timing
        end = self.sim_time + timeout
        while not done():
            if self.sim_time >= end:
                return done()
            self.tick()
        return True

    def run_for(self, seconds: float) -> None:
        end = self.sim_time + seconds
        while self.sim_time < end - 1e-9:
            self.tick()

    @property
    def wall_seconds(self) -> float:
        return time.perf_counter() - self.wall_start

    def close(self) -> None:
        if getattr(self, "client", None) is not None:
            try:
                self.client.close()
            except Exception:
                pass
        if getattr(self, "board", None) is not None:
            self.board.close()
        else:
            stop(self.proc)
        for s in (self.bus_sock, self.sync_sock):
            if s is not None:
                s.close()
        self.listener.close()
        self.tmp.cleanup()

    def __enter__(self) -> "SimRunner":
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def _connect(target: str, timeout: float = 10.0) -> TcpTransport:
    """A TcpTransport to a listener that may not be up yet (QEMU opens it while starting)."""
    end = time.monotonic() + timeout
    while True:
        try:
            return TcpTransport(target)
        except LinkSpecError:
            if time.monotonic() > end:
                raise SimError(f"nothing listens on the firmware's link {target}") from None
            time.sleep(0.05)


def run_realtime(robot: RobotDescription, announce=print) -> None:
    """Interactive simulation: the firmware on its real-time clock, the mock bus on the wall
    clock stepping the physics by the time that passed, until interrupted. Announces the
    host link as `LINK tcp:HOST:PORT` first, for `stride console --link`."""
    import signal

    from ..dxl.server import serve

    # 1 ms physics steps here: the wall-clock bus steps by the time that passed, in whole
    # steps (at least one a packet), so a fine step keeps that rounding small
    world = SimWorld(robot, timestep=0.001)
    world.reset(np.array([j.q_rest for j in robot.joints]))
    backend = MujocoServos(world, robot)
    q0 = world.joint_positions()
    servos = [EmulatedServo(j.servo.id, table(j.servo.model), position=backend.servo_angle(j.index, q0[j.index]))
              for j in robot.joints]
    bus = Bus(servos, backend=backend)
    pty = PtyTransport()
    with tempfile.TemporaryDirectory(prefix="stride-sim-") as tmp:
        blob = Path(tmp) / "model.stridemodel"
        blob.write_bytes(pack(robot))
        proc = subprocess.Popen([str(posix_firmware()), "--model", str(blob), "--bus", pty.path,
                                 "--link", "tcp:127.0.0.1:0"], stdout=subprocess.PIPE, text=True)

        def on_sigterm(*_):
            raise KeyboardInterrupt

        old = signal.signal(signal.SIGTERM, on_sigterm)
        try:
            link = None
            for line in proc.stdout:
                if line.startswith("LINK "):
                    link = "tcp:" + line.split()[2]
                if line.startswith("READY"):
                    break
            if link is None:
                raise SimError("the firmware did not open its link")
            announce(f"LINK {link}")
            with open(os.devnull, "w") as devnull:
                serve(bus, pty, control=None, out=devnull)
        except KeyboardInterrupt:
            pass
        finally:
            signal.signal(signal.SIGTERM, old)
            stop(proc)
            pty.close()
