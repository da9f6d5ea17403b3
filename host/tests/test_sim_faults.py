"""Faults in the lockstep simulation, against the unchanged POSIX firmware (docs/reliability.md):
servo bus replies dropped and corrupted during a 12-step walk, a servo that goes silent and one
that reports overload mid-walk, the host's heartbeat lost mid-step, garbage at full link rate
for 60 s of simulated time between valid commands, a flood of footprints beyond both queues,
and two faulted runs that must give identical telemetry. Every run's goal writes are audited
on the wire (GoalAudit): each servo goal finite and inside its joint's limits."""

from __future__ import annotations

import random

import pytest

from stride.dxl import control_table as ct
from stride.dxl.faults import Faults
from stride.link import catalogue as cat
from stride.sim import scenarios
from stride.sim.faults import FaultPlan, hardware_error, host_silent, silence
from stride.sim.session import Session, scenario_session

pytestmark = pytest.mark.timeout(300)

STAND = ["torque on", "stand", "wait-idle 10", "wait 0.5"]
SERVO_FAULT_NO_REPLY, SERVO_FAULT_HARDWARE = 0x08, 0x10


def rows(s: Session, name: str, after: float = -1.0) -> list[tuple[float, dict]]:
    return [(t, sig) for t, n, sig in s.telemetry.rows if n == name and t >= after]


def heartbeats(s: Session, after: float = -1.0) -> list[tuple[float, str, list[str]]]:
    return [(t, cat.state_name(sig["state"]), cat.error_names(sig["errors"])) for t, sig in rows(s, "Heartbeat", after)]


def after_steps(s: Session, n: int, delay: float):
    """A FaultPlan condition: `delay` s after the n-th step landed (mid-step for ~0.4 s)."""
    mark: list[float] = []

    def cond(r) -> bool:
        if not mark and len(s.steps_done()) >= n:
            mark.append(r.sim_time)
        return bool(mark) and r.sim_time >= mark[0] + delay
    return cond


def assert_goals_safe(s: Session) -> None:
    audit = s.runner.goal_audit
    assert audit.writes > 100
    assert audit.violations == [], audit.violations[:5]


def test_dropped_and_corrupted_replies_walk_completes(ref_robot):
    # (the firmware reads at its feedback rate, every 4th tick, so a quarter as many replies
    # as ticks can be lost: 3 % of them, against 1 % when every tick read)
    faults = Faults(drop=0.03, corrupt=0.03, seed=7)
    with Session(ref_robot, scenarios.script("straight", ref_robot), name="lossy", faults=faults) as s:
        summary = s.run()
        assert not summary["fell"]
        assert summary["steps_completed"] == 12
        assert faults.dropped > 10 and faults.corrupted > 10
        stats = rows(s, "BusStats")[-1][1]
        # every dropped reply timed out, every corrupted one failed its CRC (or, a header byte
        # hit, timed out), and each was retried: the bus sent more than its goal writes and
        # feedback reads
        lost = faults.dropped + faults.corrupted
        assert stats["timeouts"] >= 0.8 * faults.dropped and stats["timeouts"] + stats["crc_errors"] >= 0.8 * lost
        assert stats["crc_errors"] >= 0.5 * faults.corrupted
        audit = s.runner.goal_audit
        assert stats["packets"] - (audit.writes + audit.reads) >= 0.8 * lost
        # a retried reply is no fault: the controller never saw an error
        assert all(not errs for _, _, errs in heartbeats(s))
        assert_goals_safe(s)


def _servo_fault_run(robot, fault, joint: int):
    lines = scenarios.script("straight", robot) + ["wait 3"]
    s = Session(robot, lines, name="servo-fault")
    plan = FaultPlan().at(after_steps(s, 3, 0.4), fault)
    s.runner.on_tick.append(plan)
    s.runner.goal_audit.keep_history = True
    try:
        summary = s.run()
    except BaseException:
        s.close()
        raise
    return s, summary, plan.fired[0][0]


def _check_stopped_safely(s: Session, summary: dict, t_fault: float, joint: int, want_errors: set[str]) -> None:
    assert not summary["fell"]
    # the step under way when the fault came is finished (the robot stood on one foot), every
    # queued one is reported skipped, none is started after it
    done = rows(s, "FootprintDone", t_fault)
    assert done[0][1]["outcome"] == 2 or any(d["outcome"] == 0 for _, d in done)
    finished = [d for _, d in done if d["outcome"] == 0]
    assert len(finished) == 1
    skipped = [d["seq"] for _, d in done if d["outcome"] == 2]
    assert len(skipped) == 12 - 4
    # which and why: at once, the errors in every heartbeat from then on, then FAULT
    hb = heartbeats(s, t_fault + 0.05)
    assert hb and all(want_errors <= set(errs) for _, _, errs in hb)
    t_latched = next(t for t, state, _ in hb if state == "fault")
    assert hb[-1][1] == "fault"
    # ...and the pose held from then on: every goal write the same, finite and inside limits
    held = [g for t, g in s.runner.goal_audit.history if t > t_latched + 0.01]
    assert len(held) > 200
    assert all(g == held[0] for g in held)
    assert_goals_safe(s)


def test_silent_servo_mid_walk_is_named_and_the_robot_stops_safely(ref_robot):
    joint = ref_robot.joints[3]            # the left knee, 0.4 s into a step
    s, summary, t_fault = _servo_fault_run(ref_robot, silence(joint.servo.id), joint.index)
    try:
        status = [(t, sig) for t, sig in rows(s, "ServoStatus", t_fault) if t < t_fault + 0.1]
        named = [t for t, sig in status if sig["joint"] == joint.index and sig["servo_id"] == joint.servo.id and
                 sig["fault"] & SERVO_FAULT_NO_REPLY]
        assert named
        # the feedback is read every 4th tick, and every tick once the servo missed one: it
        # faults on its 4th missed read, at most 4 + 3 ticks after it fell silent, and is
        # reported on the tick after that (docs/servo-bus.md, "Feedback rate")
        period = 1.0 / ref_robot.gait["control_rate_hz"]
        assert named[0] - t_fault <= 8 * period + 1e-9, (named[0] - t_fault)
        assert all(sig["fault"] == 0 for _, sig in status if sig["joint"] != joint.index)
        _check_stopped_safely(s, summary, t_fault, joint.index, {"bus"})
    finally:
        s.close()


def test_overloaded_servo_mid_walk_is_named_and_the_robot_stops_safely(ref_robot):
    joint = next(j for j in ref_robot.joints if j.name == "r_shoulder_roll")
    s, summary, t_fault = _servo_fault_run(ref_robot, hardware_error(joint.servo.id, "overload"), joint.index)
    try:
        status = [sig for t, sig in rows(s, "ServoStatus", t_fault) if t < t_fault + 0.1]
        mine = [sig for sig in status if sig["joint"] == joint.index]
        assert mine and mine[0]["hw_error"] & ct.HW_OVERLOAD and mine[0]["fault"] & SERVO_FAULT_HARDWARE
        _check_stopped_safely(s, summary, t_fault, joint.index, {"servo", "bus"})
    finally:
        s.close()


def test_host_heartbeat_loss_mid_step_finishes_the_step_and_stands(ref_robot):
    lines = scenarios.script("straight", ref_robot) + ["wait 2"]
    with Session(ref_robot, lines, name="host-lost") as s:
        plan = FaultPlan().at(after_steps(s, 3, 0.3), host_silent)
        s.runner.on_tick.append(plan)
        summary = s.run()
        t_fault = plan.fired[0][0]
        assert not summary["fell"]
        hb = heartbeats(s, t_fault)
        lost = [t for t, _, errs in hb if "host_lost" in errs]
        # the default heartbeat_timeout (0.5 s) after the last heartbeat, seen in the next one
        assert lost and lost[0] - t_fault <= 0.5 + 0.2
        # the step in progress lands, the rest are skipped; the robot ends standing, holding
        done = rows(s, "FootprintDone", t_fault)
        assert [d["outcome"] for _, d in done].count(0) == 1
        assert hb[-1][1] == "standing" and "host_lost" in hb[-1][2]
        assert_goals_safe(s)


def test_garbage_at_link_rate_between_valid_commands(ref_robot):
    """60 s of simulated time with random bytes at 115200 baud (58 bytes every 5 ms tick) on the
    host link, and valid commands among them: 20 footprints, a parameter set and get every
    0.5 s. None is lost or reordered, garbage is counted, the firmware keeps running."""
    L, w = ref_robot.gait["step_length"], ref_robot.gait["step_width"] / 2
    rng = random.Random(11)
    with Session(ref_robot, STAND, name="garbage") as s:
        s.run()
        r, client = s.runner, s.client
        acks: list[dict] = []
        client.subscribe(lambda m, t: acks.append(dict(m.signals)) if m.name == "Ack" else None)
        sock = client.transport.sock
        sent: list[tuple[int, int]] = []        # (message type, seq) in sending order
        fp_seqs: list[int] = []
        param_values: list[float] = []
        n_fp = 0
        per_tick = round(115200 / 10 * r.period)
        t_end = r.sim_time + 60.0
        k = 0
        while r.sim_time < t_end:
            sock.sendall(rng.randbytes(per_tick))
            k += 1
            if k % 100 == 0:                    # every 0.5 s
                seq = client.next_seq()
                v = round(0.5 * L + 0.01 * (k // 100 % 5), 4)
                param_values.append(v)
                client.send("ParamSet", seq=seq, id=10, value=v)
                sent.append((cat.message_type("ParamSet"), seq))
                seq = client.next_seq()
                client.send("ParamGet", seq=seq, id=10)
                sent.append((cat.message_type("ParamGet"), seq))
            if k % 200 == 50 and n_fp < 20:     # a footprint every second
                n_fp += 1
                left = n_fp % 2 == 1
                seq = client.next_seq()
                client.send("Footprint", seq=seq, foot=0 if left else 1, frame=0, x=n_fp * 0.5 * L,
                            y=w if left else -w, heading=0.0)
                sent.append((cat.message_type("Footprint"), seq))
                fp_seqs.append(seq)
            r.tick()
        r.run_for(3.0)
        got = [(a["cmd"], a["seq"]) for a in acks]
        # every valid command answered exactly once, accepted, and in the order sent
        assert sorted(got) == sorted(sent) and len(got) == len(sent)
        for typ in {t for t, _ in sent}:
            assert [q for t, q in got if t == typ] == [q for t, q in sent if t == typ]
        assert all(a["result"] == 0 for a in acks), [a for a in acks if a["result"]][:3]
        values = [sig["value"] for _, sig in rows(s, "ParamValue")]
        assert values[1::2] == pytest.approx(param_values, abs=1e-6)
        done = [sig for _, sig in rows(s, "FootprintDone")]
        assert [d["seq"] for d in done] == fp_seqs and all(d["outcome"] == 0 for d in done)
        assert not s.runner.referee.fell
        link = rows(s, "LinkStats")[-1][1]
        assert link["bad_crc"] + link["malformed"] > 1000          # the garbage, counted
        assert rows(s, "LinkStats2")[-1][1]["refused"] == 0        # ... and no command refused
        assert_goals_safe(s)


def test_footprint_flood_beyond_both_queues_every_refusal_reported(ref_robot):
    L, w = ref_robot.gait["step_length"], ref_robot.gait["step_width"] / 2
    with Session(ref_robot, STAND, name="flood") as s:
        s.run()
        r, client = s.runner, s.client
        acks: list[dict] = []
        client.subscribe(lambda m, t: acks.append(dict(m.signals)) if m.name == "Ack" else None)
        seqs: list[int] = []
        i = 0
        for _ in range(6):                      # 72 in 6 ticks: more than the gait's queue of 32
            for _ in range(12):                 # 12 in one tick: more than the link's FIFO of 8
                i += 1
                left = i % 2 == 1
                seq = client.next_seq()
                client.send("Footprint", seq=seq, foot=0 if left else 1, frame=0, x=i * 0.5 * L,
                            y=w if left else -w, heading=0.0)
                seqs.append(seq)
            r.tick()
        r.run_for(0.1)
        fp_type = cat.message_type("Footprint")
        mine = [a for a in acks if a["cmd"] == fp_type]
        assert sorted(a["seq"] for a in mine) == sorted(seqs) and len(mine) == len(seqs)
        results = {a["seq"]: cat.result_name(a["result"]) for a in mine}
        accepted = [q for q in seqs if results[q] == "ok"]
        refused = [q for q in seqs if results[q] != "ok"]
        # 12 in a tick: the link's FIFO takes 8 and refuses 4 at once (queue_full); a footprint
        # after a refused one no longer chains to the last accepted (too far, unreachable): also
        # refused, with its reason. Nothing is dropped without an answer.
        reasons = [results[q] for q in refused]
        assert reasons.count("queue_full") >= 6 * 4
        assert set(reasons) <= {"queue_full", "too_far", "unreachable", "crossing", "collision"}
        assert len(accepted) >= 8
        # stop: the queued ones are reported skipped at once, the step under way lands after
        client.send("Stop", seq=client.next_seq())
        r.run_for(3.0)
        done = [sig for _, sig in rows(s, "FootprintDone")]
        assert sorted(d["seq"] for d in done) == sorted(accepted)
        reached = [d["seq"] for d in done if d["outcome"] == 0]
        assert len(reached) >= 1 and reached == [q for q in accepted if q in reached]
        skipped = [d["seq"] for d in done if d["outcome"] == 2]
        assert skipped == [q for q in accepted if q in skipped]
        assert not s.runner.referee.fell
        assert_goals_safe(s)


def test_faulted_walk_runs_are_identical(ref_robot):
    """Determinism with faults: the seeded drops and corruption, the driver's timeouts and
    retries and the walk are the same in two runs (4 steps). The simulator tells the firmware
    when it has answered everything (stride_fw --lockstep-sync), so a dropped reply moves the
    virtual clock on at once and never depends on how fast the machine is."""
    lines = STAND + scenarios._steps(ref_robot, 4) + ["wait-idle 20"]
    runs = []
    for _ in range(2):
        with Session(ref_robot, lines, name="det-faults", faults=Faults(drop=0.02, corrupt=0.02, seed=3)) as s:
            s.run()
            runs.append((s.telemetry.rows, s.world.data.qpos.copy(), s.runner.ticks, s.runner.faults.dropped))
    (rows_a, q_a, n_a, d_a), (rows_b, q_b, n_b, d_b) = runs
    assert d_a > 10 and d_a == d_b and n_a == n_b
    assert len(rows_a) > 100 and rows_a == rows_b
    assert (q_a == q_b).all()


@pytest.mark.parametrize("name", [n for n in scenarios.SCENARIOS if n not in ("straight", "backward", "arc")])
def test_every_scenario_sends_only_goals_inside_limits(name, ref_robot):
    """Every shipped scenario (the walks judged by test_sim_scenarios.py assert the same there):
    each goal write of the whole run, decoded on the wire, finite and inside the joint limits,
    whatever the run's outcome (a refused walk or a fall included)."""
    with scenario_session(name, ref_robot) as s:
        summary = s.run()
    assert summary["goal_writes"] > 100 and summary["goal_violations"] == 0, s.runner.goal_audit.violations[:5]
