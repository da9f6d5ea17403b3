"""The unchanged POSIX firmware drives the MuJoCo robot through the mock Dynamixel bus in
lockstep: it boots the bus, stands the robot up from rest without falling, an emergency
stop takes the servos' torque off within a tick, and two runs of one script give
identical telemetry (the virtual clock makes runs deterministic)."""

from __future__ import annotations

import pytest

from stride.link.params import lookup
from stride.sim.session import ScriptError, Session

STAND = ["torque on", "stand", "wait-idle 10", "wait 0.5"]


def test_firmware_stands_the_robot_up(ref_robot):
    with Session(ref_robot, STAND, name="stand") as s:
        summary = s.run()
        w = s.world
        assert not summary["fell"]
        assert s._state() == "standing"
        # the pelvis is where the gait puts it, carried by both feet
        assert w.pelvis_height() == pytest.approx(ref_robot.gait["pelvis_height"], abs=0.015)
        feet = w.foot_contacts()
        assert all(f.in_contact for f in feet)
        assert sum(f.force[2] for f in feet) == pytest.approx(ref_robot.total_mass * 9.81, rel=0.05)
        # the bus ran every tick: goal writes and feedback reads, no timeouts
        stats = [r[2] for r in s.telemetry.rows if r[1] == "BusStats"]
        assert len(stats) >= 2 and stats[-1]["timeouts"] == 0
        # stats come once a second: one goal write a tick, one feedback read at the feedback
        # rate (standing: no landing to read for)
        per_second = stats[-1]["packets"] - stats[-2]["packets"]
        reads = lookup("feedback_rate").default
        assert per_second == pytest.approx(ref_robot.gait["control_rate_hz"] + reads, rel=0.05)
        assert summary["sim_seconds"] > 1.0 and summary["realtime_factor"] > 0


def test_estop_takes_torque_off_within_one_tick(ref_robot):
    with Session(ref_robot, STAND, name="estop") as s:
        s.run()
        backend = s.runner.backend
        assert backend.torque_on.all()
        ticks0 = s.runner.ticks
        s.client.estop()                      # returns once the board has acknowledged it
        acked = s.runner.ticks
        s.runner.tick()                       # the torque-off write reaches the servos
        assert not backend.torque_on.any(), "servo torque still on a tick after the estop ack"
        assert acked - ticks0 <= 2
        s.runner.run_for(0.2)
        assert s._state() == "fault"
        assert "estop" in [e for e in s.client.status()["errors"]]


def test_two_runs_give_identical_telemetry(ref_robot):
    L, w = ref_robot.gait["step_length"], ref_robot.gait["step_width"] / 2
    lines = STAND + [f"step {L} {w} 0 --foot left", f"step {2 * L} {-w} 0 --foot right", "wait 2"]
    runs = []
    for _ in range(2):
        with Session(ref_robot, lines, name="det") as s:
            s.run()
            runs.append((s.telemetry.rows, s.world.data.qpos.copy(), s.runner.ticks))
    (rows_a, q_a, n_a), (rows_b, q_b, n_b) = runs
    assert n_a == n_b
    assert len(rows_a) > 100
    assert rows_a == rows_b
    assert (q_a == q_b).all()


def test_bad_script_line_is_named(ref_robot):
    with Session(ref_robot, ["torque on", "jump 3"], name="bad") as s:
        with pytest.raises(ScriptError, match="unknown command 'jump'"):
            s.run()


@pytest.mark.parametrize("lockstep", [False, True])
def test_firmware_exits_when_the_servo_bus_goes_away(lockstep):
    """A simulator or mock that closes the TCP servo bus ends the firmware (an orphan would
    spin on the dead socket)."""
    import socket
    import subprocess

    from stride.native import posix_firmware

    srv = socket.create_server(("127.0.0.1", 0))
    srv.settimeout(10)
    cmd = [str(posix_firmware()), "--bus", f"tcp:127.0.0.1:{srv.getsockname()[1]}", "--link", "tcp:127.0.0.1:0"]
    if lockstep:
        cmd.append("--lockstep")
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    host = None
    try:
        conn, _ = srv.accept()
        if lockstep:   # the lockstep run starts when its host is there
            for line in proc.stdout:
                if line.startswith("LINK "):
                    host = socket.create_connection(("127.0.0.1", int(line.split()[2].rsplit(":", 1)[1])))
                    break
        conn.recv(64)  # the firmware talks to its servos
        conn.close()
        assert proc.wait(timeout=10) == 0
        err = proc.stderr.read()
        assert "servo bus" in err and "closed" in err, err
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
        if host is not None:
            host.close()
        srv.close()


def _opening(name, robot, seconds=2.0):
    """A scenario's script up to and including its first walking command, then `seconds` of
    walking (every scenario, shortened so each can run twice in make test)."""
    from stride.sim import scenarios

    lines = scenarios.script(name, robot)
    out = []
    for line in lines:
        if line.startswith("wait-idle") and out and out[-1].startswith(("step", "walk-to", "path")):
            break
        out.append(line)
        if line.startswith(("walk-to", "path")):
            break
    return out + [f"wait {seconds}"]


@pytest.mark.parametrize("name", __import__("stride.sim.scenarios", fromlist=["SCENARIOS"]).SCENARIOS)
def test_every_scenario_runs_bit_identically_twice(name, ref_robot):
    """Bit-identical telemetry and physics state over two runs of each scenario's opening
    (its loads and forces, stand-up and the first walking seconds)."""
    lines = _opening(name, ref_robot)
    runs = []
    for _ in range(2):
        with Session(ref_robot, lines, name=name) as s:
            s.run()
            runs.append((s.telemetry.rows, s.world.data.qpos.tobytes(), s.runner.ticks))
    (rows_a, q_a, n_a), (rows_b, q_b, n_b) = runs
    assert n_a == n_b > 0
    assert len(rows_a) > 100
    assert rows_a == rows_b
    assert q_a == q_b
