"""Instruction budget of the STM32F4 image: the bench image (build/stm32f4/stride_fw_bench.elf,
the shipped image plus the per-stage probe, built by `make firmware`) runs in QEMU with
`-icount shift=0` (virtual time advances 1 ns per instruction, so its TIM5 counts
instructions) in lockstep + bench mode against `stride mock-servos`; it stands, gets a
backpack of 45 % of the robot's mass declared (as bench_tick) and walks to a goal far
ahead. Each walking tick the stages are timed inside the real tick (firmware/bench/
stride_tick_probe: link-time wrappers around the stage functions stride_ctl_tick calls) and
the image prints mean/max (and window medians) per stage on its console every 200 walking
ticks; the figures are those after WALK_TICKS of them. The mock servos' time moves one control
period at each cycle's goal write (`stride mock-servos --cycle-clock`), not with the wall
clock, so they follow as at the tick rate however fast the emulator runs, and a run that walks
as far reports the same figures (to a few instructions: the host's commands still land on
whichever tick they reach). Target: the whole
tick, static torques included, at most 30,000 instructions (a 1 kHz loop with room on a
168 MHz Cortex-M4F). The firmware reads the servos at its feedback_rate (50 Hz: every 4th
cycle, and the cycle before each landing; goals go out every cycle); the same walk reading
every cycle is measured and printed beside it. Prints figures; asserts nothing.
docs/performance.md explains them.

Stages: gait = stride_gait_tick (leg IK included); dynamics = from the gait tick's return to
balance control (kinematics, derivatives, inverse dynamics with static and dynamic torques,
strength check); balance and comfort = their update + apply; other = the rest of
stride_ctl_tick; controller = stride_ctl_tick; app = stride_app_tick (commands, controller,
the bus cycle start, telemetry); bus I/O = the servo driver's work of a tick (the
stride_dxl_poll calls that send or take bytes in, and the servo USART's interrupts), without
the wire time; the polls that only wait are printed apart."""

from __future__ import annotations

import re
import statistics
import time
from pathlib import Path

from ..dxl.testing import MockServos
from ..link.client import LinkClient, LinkError
from ..link import catalogue as cat
from ..model import load_robot
from ..sim.scenarios import backpack_position
from ..qemu import MODE_BENCH, MODE_LOCKSTEP, QemuBoard, QemuError, bench_image_path, qemu_binary

REF = Path(__file__).resolve().parents[3] / "models" / "ref_biped"
BUDGET = 30_000
LOAD = 0.45  # share of the robot's mass, as bench_tick (the load-45 scenario's backpack)
CPU_HZ = 168e6
WALK_TICKS = 2000  # walking ticks measured: 10 s of the reference robot's walk at 200 Hz


def _wait_state(c: LinkClient, want: str, timeout: float) -> None:
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if cat.state_name(int(c.wait_heartbeat(30.0)["state"])) == want:
            return
    raise QemuError(f"the board never reported {want}")


def measure(walk_s: float = 40.0, walk_ticks: int | None = None, backpack: bool = True,
            feedback_rate: float | None = None) -> tuple[dict[str, tuple[int, int]], dict[str, int]]:
    """({stage: (mean, max)} over all walking ticks from the last BENCH line,
    {stage: median}: the median of the 200-tick windows' medians) after walking walk_ticks
    control ticks (the board reports every 200), or for walk_s of wall time when walk_ticks is None.
    The mock servos' time moves one control period a cycle (--cycle-clock), so the servos follow
    as at the tick rate however fast the emulator runs, and a run that walks as far reports the same.
    backpack False: the robot alone, at full strength (comfort control then has nothing to do).
    feedback_rate: the firmware's parameter (Hz) for the walk; None leaves the default (50 Hz:
    every 4th cycle reads the servos, and the cycle before each landing)."""
    robot = load_robot(REF)
    period = 1.0 / robot.gait["control_rate_hz"]
    with MockServos("--model", str(REF), "--tcp", "127.0.0.1:0", "--cycle-clock", repr(period)) as mock:
        with QemuBoard(mock.path, mode=MODE_LOCKSTEP | MODE_BENCH, icount=True,
                       image=bench_image_path()) as board:
            board.read_until("READY")
            with LinkClient.open(board.link, ack_timeout=30.0) as c:
                c.param_set("heartbeat_timeout", 10.0)  # virtual time runs at its own pace
                if feedback_rate is not None:
                    c.param_set("feedback_rate", feedback_rate)
                # walking comfortably, as bench_tick: at full strength the backpack stays inside
                # the servos and comfort control would have nothing to do
                if backpack:
                    c.param_set("strength_scale", 0.85)
                c.torque(True)
                c.posture(True)
                _wait_state(c, "standing", 120)
                if backpack:
                    c.load(0, robot.torso_body, LOAD * robot.total_mass, backpack_position(robot))
                c.walk_to(400 * robot.gait["step_length"], 0.0, 0.0)  # far ahead, as bench_tick
                end = time.monotonic() + (walk_s if walk_ticks is None else 30.0 * walk_ticks * period + 120.0)
                line, meds, walked = None, [], 0
                while time.monotonic() < end and (walk_ticks is None or walked < walk_ticks):
                    got = board.read_until("BENCH", timeout=30)
                    if got.startswith("BENCHMED"):
                        meds.append({k: int(v) for k, v in re.findall(r"(\w+)=(\d+)", got)})
                    else:
                        line = got
                        m = re.search(r"walked=(\d+)", got)
                        walked = int(m.group(1)) if m else walked
                c.stop()
    if walk_ticks is not None and walked < walk_ticks:
        raise QemuError(f"the board walked {walked} ticks, not {walk_ticks}, in the time given")
    if line is None:
        raise QemuError("no BENCH line")
    stats = {k: (int(a), int(b)) for k, a, b in re.findall(r"(\w+)=(\d+)/(\d+)", line)}
    for key in ("over", "walked"):  # counts (no mean and max): walking ticks over the budget, walking ticks
        got = re.search(rf"\b{key}=(\d+)(?!/)", line)
        if got:
            stats[key] = (int(got.group(1)), int(got.group(1)))
    med = {k: int(statistics.median(m[k] for m in meds)) for k in (meds[0] if meds else {}) if k != "n"}
    return stats, med


def _whole(st: dict[str, tuple[int, int]]) -> tuple[int, int]:
    """(mean, max) of the whole tick, app tick + bus I/O: each tick's sum as the image measured
    it (an image without it: the means' sum, and the maxima's)."""
    if "whole" in st:
        return st["whole"]
    return st["app"][0] + st["bus"][0], st["app"][1] + st["bus"][1]


def run() -> None:
    if qemu_binary() is None or not bench_image_path().exists():
        print("skipped: needs qemu-system-arm and build/stm32f4/stride_fw_bench.elf (make firmware)")
        return
    try:
        st, med = measure(walk_ticks=WALK_TICKS)
    except (QemuError, LinkError) as exc:
        print(f"failed: {exc}")
        return
    rows = [("gait", "gait (stride_gait_tick, leg IK)"), ("dynamics", "dynamics (kinematics, torques, strength)"),
            ("balance", "balance"), ("comfort", "comfort"), ("other", "other (params, compliance)"),
            ("ctl", "controller (stride_ctl_tick)"), ("app", "app tick (commands, ctl, telemetry)"),
            ("bus", "bus I/O (stride_dxl_poll, per tick)")]
    print(f"STM32F4 bench image in QEMU -icount shift=0 (1 instruction = 1 TIM5 count), reference robot "
          f"walking with a {LOAD:.0%} backpack declared, {WALK_TICKS} walking ticks (the mock servos' time "
          f"moves a control period a cycle); instructions per walking tick")
    print(f"{'stage':42s} {'median':>8s} {'mean':>8s} {'max':>8s}  mean / budget")
    for key, label in rows:
        mean, mx = st[key]
        m = med.get(key)
        print(f"{label:42s} {m if m is not None else '-':>8} {mean:8d} {mx:8d}  {mean / BUDGET:6.2f}")
    whole, worst = _whole(st)
    print(f"whole tick (app tick + bus I/O, static torques included): mean {whole} instructions = "
          f"{whole / BUDGET:.2f} x the 30,000 budget, worst {worst} = {worst / BUDGET:.2f} x "
          f"({whole / CPU_HZ * 1e6:.0f} / {worst / CPU_HZ * 1e6:.0f} us at 168 MHz, 1 instruction per cycle)")
    if "over" in st:
        walked = st.get("walked", (WALK_TICKS, WALK_TICKS))[0]
        print(f"  each tick whole: median {med.get('whole', 0)} (of the 200-tick windows' medians), "
              f"{st['over'][0]} of {walked} walking ticks ({st['over'][0] / max(walked, 1):.1%}) over 30,000")
    polls, nbytes = st["buspolls"][0], st["busbytes"][0]
    isr = st.get("busisr", (0, 0))[0]
    print(f"bus I/O: {polls} polls that moved bytes per tick for {nbytes} bytes received, "
          f"{(st['bus'][0] - isr) / max(polls, 1):.0f} instructions per poll, plus {isr} in the USART "
          f"interrupts ({isr / max(nbytes, 1):.0f} per byte received)")
    if "buswaitpolls" in st:
        wp, wi = st["buswaitpolls"][0], st["buswait"][0]
        print(f"  not counted above: {wp} polls a tick that only waited (an empty ring, or the reply "
              f"still landing), {wi / max(wp, 1):.0f} instructions each: spin time, not work")
    if "link" in st:
        lm, lx = st["link"]
        print(f"  not counted above: the host link's I/O between ticks (commands in; telemetry and the "
              f"lockstep tick mark framed and written to its UART), mean {lm}, max {lx} instructions a tick")
    bc = st["balance"][0] + st["comfort"][0]
    print(f"balance + comfort: {bc} instructions = {bc / st['ctl'][0]:.1%} of the controller tick "
          f"(gait alone {st['gait'][0]}, controller without them {st['ctl'][0] - bc})")
    # side by side: the same walk with the servos read every cycle (feedback_rate at the
    # control rate), as before the feedback rate
    rate = load_robot(REF).gait["control_rate_hz"]
    try:
        full, _ = measure(walk_ticks=WALK_TICKS, feedback_rate=rate)
    except (QemuError, LinkError) as exc:
        print(f"feedback read every cycle: failed: {exc}")
    else:
        fw = _whole(full)[0]
        print(f"the same walk reading the servos every cycle (feedback_rate {rate:.0f} Hz): whole tick mean {fw} = "
              f"{fw / BUDGET:.2f} x the budget, bus I/O {full['bus'][0]} ({full['busbytes'][0]} bytes received a "
              f"tick), app tick {full['app'][0]}; the default's whole tick / this: {whole / fw:.2f}, bus I/O "
              f"{st['bus'][0] / max(full['bus'][0], 1):.2f}")
    # the same walk by the robot alone: issue 9 names "the reference robot", the table above
    # adds the backpack (its bodies, its loads, comfort's work)
    try:
        plain, _ = measure(walk_ticks=WALK_TICKS, backpack=False)
    except (QemuError, LinkError) as exc:
        print(f"without the backpack: failed: {exc}")
        return
    pw, px = _whole(plain)
    print(f"the same walk without the backpack (strength 1.0): whole tick mean {pw} = {pw / BUDGET:.2f} x the "
          f"budget, worst {px} = {px / BUDGET:.2f} x; controller {plain['ctl'][0]}, bus I/O {plain['bus'][0]}")
