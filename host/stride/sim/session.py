"""One simulation run: world + lockstep runner + a script, and the run's ground-truth
summary (the `stride sim --json` object)."""

from __future__ import annotations

import argparse
import math
import shlex
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..dxl.faults import Faults
from ..link import catalogue as cat
from ..link.client import LinkError
from ..link.operations import BY_NAME
from ..model.spec import RobotDescription
from . import scenarios
from .landings import match_landings
from .runner import SimRunner
from .world import SimWorld


class ScriptError(ValueError):
    pass


@dataclass
class Telemetry:
    """Every frame the firmware sent, in order, with the simulated time it was read at."""
    rows: list[tuple[float, str, dict]] = field(default_factory=list)

    def __call__(self, msg: cat.Decoded, t: float) -> None:
        self.rows.append((self.now(), msg.name, dict(msg.signals)))

    now: Any = None


def _parser(op) -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog=op.name, add_help=False, exit_on_error=False)
    op.add_args(p)
    return p


class Session:
    def __init__(self, robot: RobotDescription, lines: list[str], name: str = "script", fw_args: list[str] | None = None,
                 target: str = "posix", faults: Faults | None = None):
        self.robot = robot
        self.name = name
        self.lines = [ln.strip() for ln in lines if ln.strip() and not ln.strip().startswith("#")]
        world = SimWorld(robot, extra_bodies=scenarios.world_loads(self.lines))
        world.reset(np.array([j.q_rest for j in robot.joints]))
        self.world = world
        self._loads_seen = 0
        self._pushes: list[tuple[float, str]] = []
        self.runner = SimRunner(robot, world, faults=faults or Faults(), fw_args=fw_args or [], on_tick=[self._tick],
                                target=target)
        self.telemetry = Telemetry()
        self.telemetry.now = lambda: self.runner.sim_time
        self.client = self.runner.client
        self.client.subscribe(self.telemetry)
        self.sent: list[tuple[float, str, dict]] = []   # the commands this session sent
        self.client.sent_hooks.append(self._sent)
        self.requested_steps = 0
        self.log: list[str] = []
        self.refused: dict | None = None   # the command the board refused, which ended the script

    def _sent(self, can_id: int, data: bytes) -> None:
        msg = cat.decode(can_id, data)
        if msg is not None and msg.name != "HostHeartbeat":
            self.sent.append((self.runner.sim_time, msg.name, dict(msg.signals)))

    def log_rows(self) -> list[dict]:
        """The run as log rows (the `stride log` format, simulated time): telemetry, the
        commands sent (`"dir": "host"`) and the referee's measured landings (SimLanding)."""
        rows = [(t, 1, {"t": round(t, 4), "msg": n, **s}) for t, n, s in self.telemetry.rows]
        rows += [(t, 0, {"t": round(t, 4), "msg": n, "dir": "host", **s}) for t, n, s in self.sent]
        rows += [(land.t, 2, {"t": round(land.t, 4), "msg": "SimLanding", "side": land.side, "x": land.x,
                              "y": land.y, "yaw": land.yaw}) for land in self.runner.referee.landings]
        rows.sort(key=lambda r: (round(r[0], 4), r[1]))
        return [r[2] for r in rows]

    def write_log(self, path: Path) -> None:
        import json

        from ..fileio import atomic_write

        rows = self.log_rows()
        atomic_write(Path(path), lambda f: f.writelines(json.dumps(r) + "\n" for r in rows))

    def _tick(self, runner: SimRunner) -> None:
        for end, body in list(self._pushes):
            if runner.sim_time >= end:
                self.world.data.xfrc_applied[self.world.model.body(body).id, :] = 0.0
                self._pushes.remove((end, body))

    # --- script ------------------------------------------------------------------------------
    def _state(self) -> str:
        hb = self.client.heartbeat
        return cat.state_name(int(hb["state"])) if hb else "unknown"

    def _idle(self) -> bool:
        hb = self.client.heartbeat
        return bool(hb) and self._state() in ("standing", "idle", "fault") and int(hb["queue_depth"]) == 0

    def run_line(self, line: str) -> None:
        words = shlex.split(line)
        cmd, args = words[0], words[1:]
        r = self.runner
        if cmd == "wait":
            r.run_for(float(args[0]))
        elif cmd == "wait-idle":
            timeout = float(args[0]) if args else 60.0
            # the board reports walking only from the tick after a command: give it time
            r.run_for(0.1)
            r.drive(lambda: self._idle() or r.referee.fell, timeout)
        elif cmd == "world-load":
            self.world.set_load_mass(self._loads_seen, float(args[1]))
            self._loads_seen += 1
        elif cmd in ("world-force", "world-push"):
            body, f = args[0], [float(v) for v in args[1:4]]
            self.world.apply_force(body, f)
            if cmd == "world-push":
                self._pushes.append((r.sim_time + float(args[4]), body))
        elif cmd in BY_NAME:
            op = BY_NAME[cmd]
            try:
                ns = _parser(op).parse_args(args)
            except (argparse.ArgumentError, SystemExit) as exc:
                raise ScriptError(f"{self.name}: '{line}': {exc}") from None
            if cmd == "step":
                self.requested_steps += 1
            self.log.append(f"{r.sim_time:8.3f} {line}: {op.run(self.client, ns)}")
        else:
            raise ScriptError(f"{self.name}: unknown command '{cmd}' in '{line}' "
                              f"(console commands: {', '.join(BY_NAME)}; wait, wait-idle, world-load, world-force, world-push)")

    def run(self) -> dict:
        try:
            self.client.wait_heartbeat(2.0)
            for line in self.lines:
                if self.runner.referee.fell:
                    break
                try:
                    self.run_line(line)
                except LinkError as exc:
                    # a refusal ends the script the way it ends on hardware: the board stays
                    # where it is (standing, holding) and says why
                    self.log.append(f"{self.runner.sim_time:8.3f} {line}: refused: {exc}")
                    self.refused = {"command": line, "reason": str(exc)}
                    self.runner.run_for(1.0)
                    break
        finally:
            summary = self.summary()
        return summary

    # --- results -------------------------------------------------------------------------------
    def steps_done_timed(self) -> list[tuple[float, dict]]:
        """(time, FootprintDone) of every step that reached its footprint."""
        return [(t, s) for t, name, s in self.telemetry.rows if name == "FootprintDone" and int(s["outcome"]) == 0]

    def steps_done(self) -> list[dict]:
        return [s for _, s in self.steps_done_timed()]

    def summary(self) -> dict:
        ref = self.runner.referee
        timed = self.steps_done_timed()
        done = [s for _, s in timed]
        # each step is measured by its foot's last landing before that foot's next step
        match = match_landings([(t, int(s["foot"])) for t, s in timed], [(land.t, land.side) for land in ref.landings])
        err_m, err_deg = 0.0, 0.0
        violation_steps: list[int] = []
        for s, i in zip(done, match):
            if i is not None:
                land = ref.landings[i]
                err_m = max(err_m, math.hypot(land.x - s["x"], land.y - s["y"]))
                d = (land.yaw - s["heading"] + math.pi) % (2 * math.pi) - math.pi
                err_deg = max(err_deg, abs(math.degrees(d)))
        for _, name, s in self.telemetry.rows:
            if name == "StrengthViolation":
                k = int(s["step"])
                if k not in violation_steps:
                    violation_steps.append(k)
        comfort = [s for _, name, s in self.telemetry.rows if name == "Comfort"]
        corr = [s for _, name, s in self.telemetry.rows if name == "BalanceCorr"]
        final = {
            "step_length": comfort[-1]["step_length"] if comfort else self.robot.gait["step_length"],
            "lateral_width": comfort[-1]["lateral_width"] if comfort else self.robot.gait["step_width"],
            "pelvis_height": comfort[-1]["pelvis_height"] if comfort else self.robot.gait["pelvis_height"],
            "torso_bend": corr[-1]["torso_pitch"] if corr else 0.0,
            "pelvis_shift": corr[-1]["pelvis_x"] if corr else 0.0,
        }
        requested = self.requested_steps or len(done)
        wall = self.runner.wall_seconds
        return {
            "scenario": self.name,
            "target": self.runner.target,   # the firmware that walked: the POSIX build or the image in QEMU
            "fell": ref.fell,
            "steps_requested": requested,
            "steps_completed": len(done),
            "steps_landed": len(ref.landings),
            # touch-downs beyond one a step (a foot set down, lifted and set down again)
            "extra_touchdowns": len(ref.landings) - sum(i is not None for i in match),
            "footprint_error_m": round(err_m, 5),
            "footprint_error_deg": round(err_deg, 3),
            "zmp_inside_ratio": round(ref.zmp_inside_ratio, 4),
            "violation_steps": sorted(violation_steps),
            # every goal write audited on the wire: a goal outside its joint's limits (or a
            # non-finite target turned into ticks) is counted here (sim/faults.py GoalAudit)
            "goal_writes": self.runner.goal_audit.writes,
            # the cycles that also read the servos' positions (the feedback_rate parameter,
            # the tick before each landing, and while a servo's reply is missing)
            "feedback_reads": self.runner.goal_audit.reads,
            "goal_violations": len(self.runner.goal_audit.violations),
            "refused": self.refused,
            "errors": cat.error_names(int(self.client.heartbeat["errors"])) if self.client.heartbeat else [],
            "final_state": self._state(),
            "final": {k: round(float(v), 4) for k, v in final.items()},
            # the paper's figure 7 as data: per finished step, its violating ticks and the
            # meta parameters comfort control gave the steps after it (the Comfort message)
            "comfort_steps": [{"step": int(c["step"]), "violations": int(c["violations"]),
                               **{k: round(float(c[k]), 4) for k in ("step_length", "foot_angle", "lateral_width",
                                                                     "pelvis_height")}}
                              for c in comfort],
            "sim_seconds": round(self.runner.sim_time, 3),
            "wall_seconds": round(wall, 3),
            "realtime_factor": round(self.runner.sim_time / wall, 2) if wall > 0 else None,
        }

    def close(self) -> None:
        self.runner.close()

    def __enter__(self) -> "Session":
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def scenario_session(name: str, robot: RobotDescription, target: str = "posix") -> Session:
    return Session(robot, scenarios.script(name, robot), name=name, target=target)


def script_session(path: Path, robot: RobotDescription, target: str = "posix") -> Session:
    try:
        lines = Path(path).read_text().splitlines()
    except OSError as exc:
        raise ScriptError(f"cannot read script {path}: {exc}") from None
    return Session(robot, lines, name=Path(path).stem, target=target)
