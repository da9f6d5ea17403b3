"""Servo bus timing for the reference robot: bytes on the wire per control tick and the
highest control rate each baud rate allows, computed from the packet formats and
measured with the firmware driver (stride_dxl_probe) against `stride mock-servos`
emulating the wire at that baud. Prints figures; asserts nothing."""

from __future__ import annotations

import re
import subprocess
from dataclasses import dataclass
from pathlib import Path

from .. import native
from ..dxl.config import load_servo_map
from ..link.params import lookup

REF = Path(__file__).resolve().parents[3] / "models" / "ref_biped"
BAUDS = (1_000_000, 2_000_000, 3_000_000, 4_000_000)
FEEDBACK_LEN = 4           # Present Position: what the firmware's control loop reads each tick
FEEDBACK_LEN_FULL = 10     # Present Current/Load (2), Velocity (4), Position (4) (the driver's default)
# Assumptions behind the "computed" rate (ROBOTIS publishes no figure; see docs/servo-bus.md):
SERVO_LATENCY_US = 20.0    # each servo's reply start after its turn, Return Delay Time 0
                           # (about 20 us reported for AX-12 at RDT 0, about 50 us for MX-64/106)
TURNAROUND_US = 10.0       # the controller's direction switch per packet (the USART's TC interrupt on the board)
UTILISATION = 0.8          # share of a tick the bus may be busy: the rest is margin for a retry
FEEDBACK_RATE_HZ = lookup("feedback_rate").default  # how often the firmware reads (its parameter)


@dataclass
class Tick:
    sync_write: int
    current_write: int
    read_instruction: int
    read_reply: int

    @property
    def total(self) -> int:
        return self.sync_write + self.current_write + self.read_instruction + self.read_reply


def tick_bytes(n: int, n_current: int = 0, tag: bool = True, feedback: int = FEEDBACK_LEN) -> Tick:
    """Bytes of one tick (no stuffing), as the firmware driver sends them: SYNC_WRITE Goal
    Position (+ the sequence tag), optionally SYNC_WRITE Goal Current for n_current servos,
    FAST_SYNC_READ and its single reply (tag + feedback bytes per servo)."""
    t = 1 if tag else 0
    return Tick(14 + (5 + t) * n, (14 + 3 * n_current) if n_current else 0, 14 + n, 8 + n * (feedback + t + 4))


def tick_time_us(t: Tick, n: int, baud: int, servo_latency_us: float = SERVO_LATENCY_US) -> float:
    wire = 10.0 * t.total / baud * 1e6
    packets = sum(1 for part in (t.sync_write, t.current_write, t.read_instruction) if part)
    return wire + n * servo_latency_us + (packets + 1) * TURNAROUND_US


def _measure(baud: int, cycles: int, pace: bool) -> float | None:
    probe = native.build_dir() / "ports" / "posix" / "stride_dxl_probe"
    if not probe.exists():
        return None
    from ..dxl.testing import MockServos

    args = ["--model", str(REF), "--return-delay", "0"] + (["--pace-baud", str(baud)] if pace else [])
    with MockServos(*args) as mock:
        p = subprocess.Popen([str(probe), "--port", mock.path, "--baud", str(baud), "--model", "default",
                              "--margin-us", "30000", "--feedback", "position"], stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
        out, _ = p.communicate("boot\ntorque on\nclear-stats\ncycles %d 0.1\nquit\n" % cycles, timeout=120)
    m = re.search(r"CYCLES .*rtt_avg_us=(\d+)", out)
    return float(m.group(1)) if m else None


def run() -> None:
    servos = load_servo_map(REF)
    n = len(servos)
    n_current = sum(1 for s in servos if s.model != "xl430-w250")
    plain, with_current, untagged = tick_bytes(n), tick_bytes(n, n_current), tick_bytes(n, tag=False)
    full = tick_bytes(n, feedback=FEEDBACK_LEN_FULL)
    print(f"reference robot: {n} servos ({', '.join(sorted({s.model for s in servos}))})")
    print(f"bytes per tick, position only: {plain.total} = SYNC_WRITE {plain.sync_write} + FAST_SYNC_READ "
          f"{plain.read_instruction} + reply {plain.read_reply} (with the driver's sequence tag; "
          f"{untagged.total} without)")
    print(f"bytes per tick, plus Goal Current for the {n_current} current-sensing servos: {with_current.total}")
    print(f"the firmware reads Present Position alone; reading current and velocity too would make it "
          f"{full.total} (reply {full.read_reply})")
    print(f"assumed: {SERVO_LATENCY_US:.0f} us per servo reply, {TURNAROUND_US:.0f} us turnaround per packet, "
          f"bus busy at most {UTILISATION:.0%} of a tick")
    print(f"{'baud':>9} {'wire ms':>8} {'tick ms':>8} {'max Hz':>7} {'at 80%':>7} {'+current':>9} "
          f"{'50us/servo':>10}  {'measured ms':>11} {'meas Hz':>8}")
    base = _measure(2_000_000, 300, pace=False)
    for baud in BAUDS:
        t_us = tick_time_us(plain, n, baud)
        tc_us = tick_time_us(with_current, n, baud)
        slow_us = tick_time_us(plain, n, baud, 50.0)
        meas = _measure(baud, 300, pace=True)
        wire_ms = 10.0 * plain.total / baud * 1e3
        meas_s = f"{meas / 1e3:11.2f} {1e6 / meas:8.0f}" if meas else f"{'n/a':>11} {'n/a':>8}"
        print(f"{baud:9d} {wire_ms:8.2f} {t_us / 1e3:8.2f} {1e6 / t_us:7.0f} {UTILISATION * 1e6 / t_us:7.0f} "
              f"{UTILISATION * 1e6 / tc_us:9.0f} {UTILISATION * 1e6 / slow_us:10.0f}  {meas_s}")
    print("tick ms: wire time plus the assumed servo latencies and turnarounds; max Hz = 1 / tick;")
    print(f"at {UTILISATION:.0%}: the highest rate keeping the bus at most {UTILISATION:.0%} busy (position only); "
          "+current: with Goal Current written too; 50us/servo: the same with slower servos.")
    print("measured: cycle round trip of the firmware driver (stride_dxl_probe) against the mock emulating the wire")
    print("at that baud over a PTY (the Python mock's processing overlaps the emulated wire time).")
    if base:
        print(f"mock service time without wire emulation: {base / 1e3:.2f} ms per cycle "
              "(a floor of the measured column; a real bus has no such cost)")
    for rate, baud in ((200, 2_000_000), (500, 4_000_000)):
        busy = tick_time_us(plain, n, baud) * rate / 1e6
        busy0 = tick_time_us(untagged, n, baud) * rate / 1e6
        print(f"default check: {rate} Hz at {baud // 1_000_000} Mbps keeps the bus {busy:.0%} busy "
              f"({busy0:.0%} without the sequence tag)")
    # the firmware reads at its feedback_rate parameter; the other cycles write goals only
    every = round(200 / FEEDBACK_RATE_HZ)
    write_only = Tick(plain.sync_write, 0, 0, 0)
    mean_bytes = plain.sync_write + (plain.read_instruction + plain.read_reply) / every
    mean_us = (tick_time_us(write_only, 0, 2_000_000) * (every - 1) + tick_time_us(plain, n, 2_000_000)) / every
    print(f"the firmware reads the servos at {FEEDBACK_RATE_HZ:.0f} Hz (feedback_rate; every {every}th cycle at 200 Hz, "
          f"and before each landing): {mean_bytes:.0f} bytes a tick on average, the bus {mean_us * 200 / 1e6:.0%} "
          f"busy at 2 Mbps; a cycle that reads still takes the {plain.total} bytes above")
