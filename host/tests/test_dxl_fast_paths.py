"""The mock bus's fast paths (cached Indirect Data plans, compiled write checks, the
command cache, the 16-bit CRC, the continued fast-read CRC) against the straightforward
code they replace (stride.dxl.reference): the same random packet stream, firmware ticks
among them, into both, and every reply, every byte of every servo's memory, every motion
state and every motion command compared after each packet."""

from __future__ import annotations

import random
import struct
from pathlib import Path

import pytest

from stride.dxl import protocol as P
from stride.dxl.bus import Bus
from stride.dxl.config import load_servo_map
from stride.dxl.control_table import table
from stride.dxl.faults import Faults
from stride.dxl.motion import FirstOrderServo
from stride.dxl.reference import ReferenceBus, ReferenceServo
from stride.dxl.servo import EmulatedServo

REF = Path(__file__).resolve().parents[2] / "models" / "ref_biped"
FEEDBACK = 126  # Present Current/Load: the firmware's read window starts there


class Clock:
    def __init__(self) -> None:
        self.t = 0.0

    def __call__(self) -> float:
        return self.t


def _servo_list() -> list[tuple[int, str]]:
    servos = [(e.id, e.model) for e in load_servo_map(REF)]
    # the other layouts too: no current sensing (XL430, Present Load), external ports (XM540)
    return servos + [(101, "xl430-w250"), (102, "xm540-w270"), (103, "xm430-w210")]


def _pair(faults: dict) -> tuple[Bus, Clock, ReferenceBus, Clock]:
    servos = _servo_list()
    ca, cb = Clock(), Clock()
    fast = Bus([EmulatedServo(i, table(m), position=0.01 * i) for i, m in servos], backend=FirstOrderServo(),
               clock=ca, faults=Faults(**faults))
    ref = ReferenceBus([ReferenceServo(i, table(m), position=0.01 * i) for i, m in servos], backend=FirstOrderServo(),
                       clock=cb, faults=Faults(**faults))
    return fast, ca, ref, cb


def _firmware_map() -> bytes:
    """Indirect Address 1..15 as the firmware's boot writes them (stride_dxl.c B_INDIRECT)."""
    return b"".join(struct.pack("<H", 116 + k if k < 4 else 228 if k == 4 else FEEDBACK + k - 5) for k in range(15))


class Packets:
    """Random instruction packets leaning on what the fast paths depend on: Indirect
    Address writes (valid, pointing into Indirect Data, out of range), Indirect Data
    reads and writes of every length, goals near the limits, torque and EEPROM."""

    def __init__(self, rng: random.Random, ids: list[int]) -> None:
        self.rng = rng
        self.ids = ids

    def addr(self) -> int:
        r = self.rng
        return r.choice([
            r.randrange(224, 252), r.randrange(634, 662), r.randrange(168, 224), r.randrange(578, 634),
            r.randrange(100, 124), r.randrange(120, 148), r.choice((64, 11, 48, 52, 44, 38, 36, 20, 24, 7, 68, 9)),
            r.randrange(0, 662)])

    def data(self, addr: int, n: int) -> bytes:
        r = self.rng
        if 168 <= addr < 224 or 578 <= addr < 634:
            words = [r.choice((r.randrange(64, 662), r.randrange(224, 252), r.randrange(634, 662),
                               r.randrange(100, 148), r.randrange(0, 64), r.randrange(662, 65536)))
                     for _ in range((n + 1) // 2)]
            return b"".join(struct.pack("<H", w) for w in words)[:n]
        if r.random() < 0.5:
            v = r.choice((2048 + r.randrange(-300, 300), r.randrange(0, 4096), 1, 0, r.randrange(-5000, 5000)))
            return P.le(v, 4)[:n].ljust(n, b"\x00")
        if r.random() < 0.1:
            return (b"\xff\xff\xfd" + r.randbytes(max(0, n - 3)))[:n]  # byte stuffing on the wire
        return r.randbytes(n)

    def one(self) -> bytes:
        r = self.rng
        some_id = r.choice(self.ids + [P.BROADCAST_ID, 200])
        k = r.random()
        if k < 0.30:
            a, n = self.addr(), r.choice((1, 2, 4, 5, r.randrange(1, 16)))
            return P.instruction(some_id, P.Inst.WRITE, P.write_params(a, self.data(a, n)))
        if k < 0.45:
            a, n = self.addr(), r.choice((1, 2, 4, 11, r.randrange(0, 30)))
            return P.instruction(some_id, P.Inst.READ, P.read_params(a, n))
        if k < 0.60:
            a, n = self.addr(), r.choice((4, 5, r.randrange(1, 8)))
            sel = r.sample(self.ids, r.randrange(1, len(self.ids)))
            return P.instruction(P.BROADCAST_ID, P.Inst.SYNC_WRITE,
                                 P.sync_write_params(a, n, {i: self.data(a, n) for i in sel}))
        if k < 0.75:
            a, n = self.addr(), r.choice((11, 4, r.randrange(1, 14)))
            inst = r.choice((P.Inst.FAST_SYNC_READ, P.Inst.SYNC_READ))
            sel = r.sample(self.ids + [200], r.randrange(1, len(self.ids)))
            return P.instruction(P.BROADCAST_ID, inst, P.sync_read_params(a, n, sel))
        if k < 0.82:
            items = [(r.choice(self.ids + [200]), self.addr(), r.randrange(1, 12)) for _ in range(r.randrange(1, 6))]
            inst = r.choice((P.Inst.FAST_BULK_READ, P.Inst.BULK_READ))
            return P.instruction(P.BROADCAST_ID, inst, P.bulk_read_params(items))
        if k < 0.87:
            items = []
            for _ in range(r.randrange(1, 5)):
                a = self.addr()
                items.append((r.choice(self.ids), a, self.data(a, r.randrange(1, 6))))
            return P.instruction(P.BROADCAST_ID, P.Inst.BULK_WRITE, P.bulk_write_params(items))
        if k < 0.90:
            a = self.addr()
            return P.instruction(some_id, P.Inst.REG_WRITE, P.write_params(a, self.data(a, r.randrange(1, 5))))
        if k < 0.92:
            return P.instruction(some_id, P.Inst.ACTION)
        if k < 0.94:
            return P.instruction(some_id, P.Inst.PING)
        if k < 0.95:
            return P.instruction(r.choice(self.ids), P.Inst.REBOOT)
        if k < 0.96:
            return P.instruction(r.choice(self.ids), P.Inst.CLEAR, bytes((0x01, 0x44, 0x58, 0x4C, 0x22)))
        if k < 0.97:
            return P.instruction(r.choice(self.ids), P.Inst.FACTORY_RESET, bytes((r.choice((0x01, 0x02)),)))
        pkt = bytearray(P.instruction(some_id, P.Inst.READ, P.read_params(self.addr(), 4)))
        pkt[r.randrange(len(pkt))] ^= r.randrange(1, 256)  # a bad CRC (or garbage) on the wire
        return bytes(pkt)


def _firmware_tick(ids: list[int], tag: int, rng: random.Random) -> list[bytes]:
    goals = {i: struct.pack("<iB", 2048 + rng.randrange(-200, 200), tag) for i in ids}
    return [P.instruction(P.BROADCAST_ID, P.Inst.SYNC_WRITE, P.sync_write_params(224, 5, goals)),
            P.instruction(P.BROADCAST_ID, P.Inst.FAST_SYNC_READ, P.sync_read_params(228, 11, ids))]


def _same(fast: Bus, ref: ReferenceBus, where: str) -> None:
    assert sorted(fast.servos) == sorted(ref.servos), where
    for sid, s in fast.servos.items():
        r = ref.servos[sid]
        assert s.mem == r.mem, f"{where}: servo {sid} memory differs at " \
            f"{[a for a in range(len(s.mem)) if s.mem[a] != r.mem[a]]}"
        assert s.state == r.state, f"{where}: servo {sid} motion state"
        assert s.registered == r.registered, f"{where}: servo {sid} registered instruction"
        assert s.command() == r.command(), f"{where}: servo {sid} motion command"
    assert (fast.decoder.crc_errors, fast.decoder.discarded) == (ref.decoder.crc_errors, ref.decoder.discarded), where


@pytest.mark.parametrize("seed,faults", [(2, {}), (2, {}), (3, {"drop": 0.2, "corrupt": 0.2, "seed": 7})])
def test_fast_paths_match_the_reference(seed, faults):
    rng = random.Random(seed)
    fast, ca, ref, cb = _pair(faults)
    ids = sorted(fast.servos)
    fw_ids = [e.id for e in load_servo_map(REF)]
    gen = Packets(rng, ids)
    boot = [P.instruction(i, P.Inst.WRITE, P.write_params(168, _firmware_map())) for i in fw_ids] + \
        [P.instruction(P.BROADCAST_ID, P.Inst.SYNC_WRITE, P.sync_write_params(64, 1, {i: b"\x01" for i in fw_ids}))]
    stream: list[bytes] = list(boot)
    for k in range(700):
        if rng.random() < 0.4:
            stream += _firmware_tick(fw_ids, k & 0xFF, rng)
        else:
            stream.append(gen.one())
    for k, pkt in enumerate(stream):
        dt = rng.choice((0.0, 0.0, 0.005, 0.001, rng.random() * 0.02))
        ca.t += dt
        cb.t += dt
        pieces = [pkt]
        if rng.random() < 0.1:  # a packet split across two reads
            cut = rng.randrange(1, len(pkt))
            pieces = [pkt[:cut], pkt[cut:]]
        a = [x for piece in pieces for x in fast.receive(piece)]
        b = [x for piece in pieces for x in ref.receive(piece)]
        assert [(x.delay, x.data) for x in a] == [(x.delay, x.data) for x in b], f"packet {k}: {pkt.hex()}"
        _same(fast, ref, f"after packet {k} ({pkt.hex()})")
    assert fast.instructions == ref.instructions


def test_firmware_ticks_give_the_reference_replies():
    """The hot path exactly as the firmware drives it, with no other traffic."""
    rng = random.Random(5)
    fast, ca, ref, cb = _pair({})
    fw_ids = [e.id for e in load_servo_map(REF)]
    for i in fw_ids:
        for bus in (fast, ref):
            bus.receive(P.instruction(i, P.Inst.WRITE, P.write_params(168, _firmware_map())))
            bus.receive(P.instruction(i, P.Inst.WRITE, P.write_params(64, b"\x01")))
    for k in range(60):
        ca.t += 0.005
        cb.t += 0.005
        for pkt in _firmware_tick(fw_ids, k & 0xFF, rng):
            a, b = fast.receive(pkt), ref.receive(pkt)
            assert [(x.delay, x.data) for x in a] == [(x.delay, x.data) for x in b]
        (reply,) = a
        assert len(reply.data) == 8 + len(fw_ids) * 15      # one answer for all 21 servos
        _same(fast, ref, f"tick {k}")


def test_crc16_words_equal_bytewise():
    rng = random.Random(11)
    assert P.crc16(b"123456789") == P.crc16_bytewise(b"123456789") == 0xFEE8
    for _ in range(500):
        data = rng.randbytes(rng.randrange(0, 400))
        start = rng.randrange(0x10000)
        assert P.crc16(data, start) == P.crc16_bytewise(data, start)
        assert P.crc16(bytearray(data)) == P.crc16(memoryview(data)) == P.crc16_bytewise(data)
        cut = rng.randrange(len(data) + 1)
        assert P.crc16(data[cut:], P.crc16(data[:cut])) == P.crc16_bytewise(data)


def test_fast_status_running_crc_equals_recomputed():
    rng = random.Random(12)
    for _ in range(300):
        parts = [(rng.randrange(253), rng.randrange(256), rng.randbytes(rng.randrange(0, 14)))
                 for _ in range(rng.randrange(1, 25))]
        assert P.fast_status(parts) == P.fast_status_reference(parts)


def _stuff_naive(body: bytes) -> bytes:
    out = bytearray()
    for b in body:
        out.append(b)
        if b == 0xFD and out[-3:] == b"\xff\xff\xfd":
            out.append(0xFD)
    return bytes(out)


def test_stuffing_shortcut_equals_the_byte_loop():
    rng = random.Random(13)
    for _ in range(500):
        body = bytes(rng.choice((0xFF, 0xFD, 0x00, rng.randrange(256))) for _ in range(rng.randrange(0, 40)))
        assert P.stuff(body) == _stuff_naive(body)
        assert P.unstuff(P.stuff(body)) == body


def test_decoder_gives_up_a_cut_packet_when_any_later_packet_is_complete():
    """A packet whose LEN was corrupted upwards waits for bytes that never come; a header
    after it that is itself cut short must not hide the complete packet after that (the C
    decoder finds it too: test_dxl_c_codec's noisy-stream property met this stream)."""
    good = P.status(0, 0)
    bad_len = bytearray(good)
    bad_len[5] ^= 0x40                                          # LEN 4 -> 68
    stream = P.status(0, 0, bytes(5)) + bytes(2) + bytes(bad_len) + good[:5] + good + bytes(2)
    d = P.Decoder()
    d.feed(stream)
    assert [(p.id, p.inst, p.error, p.params) for p in d.packets()] == [(0, 0x55, 0, bytes(5)), (0, 0x55, 0, b"")]


def test_fast_status_block_equals_the_definition():
    """The fast reply with its CRCs from the linear tables (fast_status_block) against the
    reply with every CRC computed from the packet's start (fast_status_reference)."""
    rng = random.Random(9)
    for _ in range(300):
        n, length = rng.randint(1, 30), rng.choice((1, 2, 4, 11, 20))
        ids = bytes(rng.randrange(253) for _ in range(n))
        errs = bytes(rng.choice((0, 0x80, 0x83, 7)) for _ in range(n))
        block = rng.randbytes(n * length)
        parts = [(ids[k], errs[k], block[k * length:(k + 1) * length]) for k in range(n)]
        assert P.fast_status_block(ids, errs, block, length) == P.fast_status_reference(parts)
    with pytest.raises(ValueError):
        P.fast_status_block(b"\x01\x02", b"\x00", b"\x00\x00", 1)


def test_group_writes_refuse_what_the_reference_refuses():
    """SYNC_WRITEs that the group path takes (the same plan for every servo), aimed at each
    rule it evaluates: goal position against the position limits in and out of position
    mode (direct and through the firmware's Indirect Data window), goal velocity and PWM
    against their absolute limits, an EEPROM limit while some servos hold torque; values on
    both sides of every bound."""
    rng = random.Random(17)
    fast, ca, ref, cb = _pair({})
    ids = [e.id for e in load_servo_map(REF)]
    setup = [P.instruction(i, P.Inst.WRITE, P.write_params(168, _firmware_map())) for i in ids]
    for i in ids[::3]:   # some servos in velocity mode, with their own position limits
        setup.append(P.instruction(i, P.Inst.WRITE, P.write_params(11, b"\x01")))
    for i in ids[1::4]:
        setup.append(P.instruction(i, P.Inst.WRITE, P.write_params(52, struct.pack("<i", 1000))))
        setup.append(P.instruction(i, P.Inst.WRITE, P.write_params(48, struct.pack("<i", 3000))))
    setup.append(P.instruction(P.BROADCAST_ID, P.Inst.SYNC_WRITE, P.sync_write_params(64, 1, {i: b"\x01" for i in ids[::2]})))
    stream = list(setup)
    near = lambda *bounds: rng.choice([b + d for b in bounds for d in (-1, 0, 1)] + [rng.randrange(-6000, 6000)])  # noqa: E731
    for k in range(300):
        kind = rng.randrange(6)
        if kind == 0:
            goals = {i: struct.pack("<i", near(0, 1000, 3000, 4095)) for i in ids}
            stream.append(P.instruction(P.BROADCAST_ID, P.Inst.SYNC_WRITE, P.sync_write_params(116, 4, goals)))
        elif kind == 1:
            goals = {i: struct.pack("<iB", near(0, 1000, 3000, 4095), k & 0xFF) for i in ids}
            stream.append(P.instruction(P.BROADCAST_ID, P.Inst.SYNC_WRITE, P.sync_write_params(224, 5, goals)))
        elif kind == 2:   # Goal Velocity against Velocity Limit (its default and negatives)
            vals = {i: struct.pack("<i", near(-265, 265, -1023, 1023)) for i in ids}
            stream.append(P.instruction(P.BROADCAST_ID, P.Inst.SYNC_WRITE, P.sync_write_params(104, 4, vals)))
        elif kind == 3:   # Goal PWM against PWM Limit
            vals = {i: struct.pack("<h", near(-885, 885)) for i in ids}
            stream.append(P.instruction(P.BROADCAST_ID, P.Inst.SYNC_WRITE, P.sync_write_params(100, 2, vals)))
        elif kind == 4:   # Velocity Limit: EEPROM (refused where torque is on), range 0..1023
            vals = {i: struct.pack("<I", near(0, 200, 1023) & 0xFFFFFFFF) for i in ids}
            stream.append(P.instruction(P.BROADCAST_ID, P.Inst.SYNC_WRITE, P.sync_write_params(44, 4, vals)))
        else:             # Profile Acceleration and Velocity in one 8-byte segment, ranges 0..32767
            vals = {i: struct.pack("<ii", near(0, 32767), near(0, 32767)) for i in ids}
            stream.append(P.instruction(P.BROADCAST_ID, P.Inst.SYNC_WRITE, P.sync_write_params(108, 8, vals)))
    for k, pkt in enumerate(stream):
        ca.t += 0.005
        cb.t += 0.005
        a, b = fast.receive(pkt), ref.receive(pkt)
        assert [(x.delay, x.data) for x in a] == [(x.delay, x.data) for x in b], f"packet {k}"
        _same(fast, ref, f"after packet {k} ({pkt.hex()})")
    taken = {key[1] for key, g in fast._groups.items() if g is not None}
    assert {116, 224, 104, 100, 44, 108} <= taken   # the group path ran for each kind
