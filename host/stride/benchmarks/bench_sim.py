"""The lockstep simulation's speed: simulated seconds per wall second for the reference
robot at its default control rate walking the `straight` scenario (target: 20x real time),
side by side in one run with
- the same walk on the physics step it had before (1 ms, five MuJoCo steps a tick, instead
  of the 2.5 ms of sim/world.py physics_timestep: two),
- the same walk with the mock bus's array paths off (every servo through its own
  MotionCommand, write and read: the mock as it was before them; the link, referee and
  physics speed-ups stay),
- where the wall time of a tick goes (a second, instrumented run: physics, mock bus, host
  link, referee, and the rest: socket calls and the firmware's own tick),
- the physics alone (the walk's MuJoCo steps replayed, nothing else): the ceiling, at both
  physics steps.
Prints figures; asserts nothing."""

from __future__ import annotations

import os
import time
from collections import defaultdict

import mujoco
import numpy as np

from ..dxl.bus import Bus
from ..model import load_robot
from ..native import REPO_ROOT
from ..sim import scenarios
from ..sim.session import scenario_session
from ..sim import world as sim_world
from ..sim.world import SimWorld

SCENARIO = "straight"


def _fw_cpu(pid: int) -> float:
    """CPU seconds (user + system) the firmware process used so far."""
    with open(f"/proc/{pid}/stat") as f:
        fields = f.read().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def _timed(acc: dict, label: str, fn):
    def wrapper(*a, **k):
        t = time.perf_counter()
        try:
            return fn(*a, **k)
        finally:
            acc[label] += time.perf_counter() - t
    return wrapper


def _walk(robot, instrument: bool = False, per_servo: bool = False, record: list | None = None,
          max_timestep: float | None = None) -> dict:
    acc: dict[str, float] = defaultdict(float)
    saved = Bus._array_path, Bus._group_path, sim_world.MAX_TIMESTEP
    if max_timestep is not None:
        sim_world.MAX_TIMESTEP = max_timestep
    if per_servo:
        Bus._array_path = lambda self: None                # type: ignore[method-assign]
        Bus._group_path = lambda self, *a: None            # type: ignore[method-assign]
    try:
        with scenario_session(SCENARIO, robot) as s:
            r = s.runner
            if record is not None:
                w, step = s.world, s.world.step

                def recorded(dt: float) -> None:
                    step(dt)   # sets the limits, then steps: keep what the step used
                    record.append((w.data.ctrl.copy(), w.model.actuator_forcerange.copy()))
                w.step = recorded
            if instrument:
                s.world.step = _timed(acc, "physics", s.world.step)
                r.bus.receive = _timed(acc, "bus", r.bus.receive)
                r.referee.observe = _timed(acc, "referee", r.referee.observe)
                r.bus.on_tick = _timed(acc, "link", r.bus.on_tick)
                r.tick = _timed(acc, "tick", r.tick)
            pid = r.proc.pid
            c0, p0, t0 = _fw_cpu(pid), time.process_time(), time.perf_counter()
            out = s.run()
            wall = time.perf_counter() - t0
            host, fw = time.process_time() - p0, _fw_cpu(pid) - c0
            ticks = r.ticks
            result = {"sim": r.sim_time, "wall": wall, "ticks": ticks, "host_us": 1e6 * host / ticks,
                      "fw_us": 1e6 * fw / ticks, "fell": out["fell"], "steps": out["steps_completed"],
                      "world": s.world}
    finally:
        Bus._array_path, Bus._group_path, sim_world.MAX_TIMESTEP = saved
    result["acc"] = {k: 1e6 * v / result["ticks"] for k, v in acc.items()}
    return result


def _physics_only(robot, inputs: list, timestep: float) -> float:
    """Wall seconds for the walk's physics alone: its actuator targets and torque limits,
    recorded per tick, replayed on a fresh world from the same start (the same steps)."""
    world = SimWorld(robot, timestep=timestep, extra_bodies=scenarios.world_loads(scenarios.script(SCENARIO, robot)))
    world.reset(np.array([j.q_rest for j in robot.joints]))
    m, d = world.model, world.data
    nstep = max(1, int(round(1.0 / robot.gait["control_rate_hz"] / timestep)))
    t0 = time.perf_counter()
    for ctrl, forcerange in inputs:
        d.ctrl[:] = ctrl
        m.actuator_forcerange[:] = forcerange
        mujoco.mj_step(m, d, nstep=nstep)
    return time.perf_counter() - t0


def run() -> None:
    robot = load_robot(REPO_ROOT / "models" / "ref_biped")
    rate = robot.gait["control_rate_hz"]
    period_us = 1e6 / rate
    # best of two runs each (the machine is shared: a run that lost the CPU to others tells little)
    fast = min((_walk(robot) for _ in range(2)), key=lambda r: r["wall"])
    fine = min((_walk(robot, max_timestep=0.001) for _ in range(2)), key=lambda r: r["wall"])
    slow = min((_walk(robot, per_servo=True) for _ in range(2)), key=lambda r: r["wall"])
    inputs: list = []
    parts = _walk(robot, instrument=True, record=inputs)
    w = fast["world"]
    ts = w.model.opt.timestep
    nstep = max(1, int(round(1.0 / rate / ts)))
    phys = min(_physics_only(robot, inputs, ts) for _ in range(3))
    phys_fine = min(_physics_only(robot, inputs, 0.001) for _ in range(3))

    def line(name: str, r: dict) -> str:
        # the CPU figure: what the two processes used per tick, as a factor (less moved by
        # other load on the machine than the wall time, which includes waiting for a CPU)
        cpu = r["host_us"] + r["fw_us"]
        return (f"  {name:34s} {r['sim'] / r['wall']:5.1f}x real time  {1e6 * r['wall'] / r['ticks']:6.0f} us/tick "
                f"(host CPU {r['host_us']:4.0f} us + firmware CPU {r['fw_us']:3.0f} us = {period_us / cpu:4.1f}x)")

    print(f"lockstep sim, reference robot, '{SCENARIO}' ({fast['sim']:.1f} s simulated, {fast['ticks']} ticks at "
          f"{rate:.0f} Hz, {nstep} MuJoCo steps of {1e3 * ts:g} ms a tick; {fast['steps']} steps, fell: {fast['fell']}); target 20x "
          f"= {period_us / 20:.0f} us/tick; best of 2 runs (physics: of 3):")
    print(line("full loop", fast))
    print(line("full loop, 1 ms physics steps", fine) + f"   (2.5 ms steps: {fine['wall'] / fast['wall']:.2f}x the speed)")
    print(line("full loop, mock per-servo paths", slow) + f"   (array paths: {slow['wall'] / fast['wall']:.2f}x the speed)")
    for name, t in (("physics alone (the walk replayed)", phys), ("physics alone, 1 ms steps", phys_fine)):
        print(f"  {name:34s} {len(inputs) / rate / t:5.1f}x real time  {1e6 * t / len(inputs):6.0f} us/tick")
    a = parts["acc"]
    mock = a["bus"] - a["physics"] - a["link"]
    rest = parts["wall"] * 1e6 / parts["ticks"] - a["bus"] - a["referee"]
    print(f"  where a tick's wall time goes (instrumented run, {parts['sim'] / parts['wall']:.1f}x): "
          f"physics {a['physics']:.0f} us, mock bus {mock:.0f} us, host link {a['link']:.0f} us, "
          f"referee {a['referee']:.0f} us, sockets + firmware + script {rest:.0f} us")
