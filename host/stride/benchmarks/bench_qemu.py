"""Instruction budget of the STM32F4 image: the image runs in QEMU with `-icount shift=0`
(virtual time advances 1 ns per instruction, so its TIM5 counts instructions) in lockstep +
bench mode against `stride mock-servos`, stands and walks; each walking tick it times the
controller's stages as stride_ctl_tick calls them (on a copy of its state) and prints
mean/max per stage on its console. Target: the whole tick at most 30,000 instructions
(a 1 kHz loop with room on a 168 MHz Cortex-M4F). Prints figures; asserts nothing.

Stages: gait = stride_gait_tick; dynamics = stride_kin_forward, the derivative push,
stride_dyn_plan_soles, stride_dyn_tick (static and dynamic torques) and
stride_strength_check; controller = stride_ctl_tick as a whole; bus I/O = the servo driver's
work of a tick (stride_dxl_poll: sending the goal write, parsing the fast sync read reply),
without the wire time; tick = stride_app_tick (commands, controller, the bus cycle start,
telemetry). Balance and comfort stages appear here once the controller has them."""

from __future__ import annotations

import re
import time
from pathlib import Path

from ..dxl.testing import MockServos
from ..link.client import LinkClient, LinkError
from ..link import catalogue as cat
from ..qemu import MODE_BENCH, MODE_LOCKSTEP, QemuBoard, QemuError, image_path, qemu_binary

REF = Path(__file__).resolve().parents[3] / "models" / "ref_biped"
BUDGET = 30_000
CPU_HZ = 168e6


def _wait_state(c: LinkClient, want: str, timeout: float) -> None:
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if cat.state_name(int(c.wait_heartbeat(30.0)["state"])) == want:
            return
    raise QemuError(f"the board never reported {want}")


def measure(walk_s: float = 40.0) -> dict[str, tuple[int, int]]:
    """{stage: (mean, max)} instructions from the last BENCH line after walking walk_s."""
    with MockServos("--model", str(REF), "--tcp", "127.0.0.1:0") as mock:
        with QemuBoard(mock.path, mode=MODE_LOCKSTEP | MODE_BENCH, icount=True) as board:
            board.read_until("READY")
            with LinkClient.open(board.link, ack_timeout=30.0) as c:
                c.param_set("heartbeat_timeout", 10.0)  # virtual time runs at its own pace
                c.torque(True)
                c.posture(True)
                _wait_state(c, "standing", 120)
                c.velocity(0.05, 0.0, 0.1)
                end = time.monotonic() + walk_s
                line = None
                while time.monotonic() < end:
                    line = board.read_until("BENCH", timeout=30)
                c.stop()
    if line is None:
        raise QemuError("no BENCH line")
    return {k: (int(a), int(b)) for k, a, b in re.findall(r"(\w+)=(\d+)/(\d+)", line)}


def run() -> None:
    if qemu_binary() is None or not image_path().exists():
        print("skipped: needs qemu-system-arm and build/stm32f4/stride_fw.elf (make firmware)")
        return
    try:
        st = measure()
    except (QemuError, LinkError) as exc:
        # known open problem: the image's bench mode stalls once torque is on (see the report)
        print(f"failed: {exc}")
        return
    rows = [("gait", "gait (stride_gait_tick)"), ("dynamics", "dynamics (kinematics, torques, strength)"),
            ("balance", "balance"), ("comfort", "comfort"), ("ctl", "controller (stride_ctl_tick)"),
            ("bus", "bus I/O (stride_dxl_poll, per tick)"), ("tick", "whole tick (stride_app_tick)")]
    print(f"STM32F4 image in QEMU -icount shift=0, reference robot walking")
    print(f"{'stage':44s} {'mean':>8s} {'max':>8s}  instructions (us at 168 MHz, 1 instr/cycle)")
    for key, label in rows:
        if key not in st:
            print(f"{label:44s} {'-':>8s} {'-':>8s}  (not in the controller yet)")
            continue
        mean, mx = st[key]
        print(f"{label:44s} {mean:8d} {mx:8d}  ({mean / CPU_HZ * 1e6:.0f} / {mx / CPU_HZ * 1e6:.0f} us)")
    whole = st["tick"][1] + st["bus"][1]
    print(f"whole tick incl. bus I/O, worst: {whole} instructions = {whole / BUDGET:.2f} x the 30,000 budget")
