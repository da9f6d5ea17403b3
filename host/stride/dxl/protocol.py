"""Dynamixel Protocol 2.0 packet codec (ROBOTIS e-manual, protocol2): CRC-16, byte
stuffing, instruction and status packets, and a streaming decoder that resynchronises
after garbage, partial packets and bad checksums. Pure Python; shared by the mock servo
bus, the `stride servos` tool's tests and the benchmarks (the firmware has its own C
codec in firmware/drivers/stride_dxl_proto.c, tested against the same examples)."""

from __future__ import annotations

import struct
from collections.abc import Callable

import numpy as np
from dataclasses import dataclass, field
from enum import IntEnum

HEADER = b"\xff\xff\xfd\x00"
BROADCAST_ID = 0xFE
MAX_ID = 252
STATUS_INST = 0x55
# Largest LEN field the decoder accepts (the SDK's RXPACKET_MAX_LEN is 1024 bytes total).
MAX_LENGTH = 1024


class Inst(IntEnum):
    PING = 0x01
    READ = 0x02
    WRITE = 0x03
    REG_WRITE = 0x04
    ACTION = 0x05
    FACTORY_RESET = 0x06
    REBOOT = 0x08
    CLEAR = 0x10
    STATUS = 0x55
    SYNC_READ = 0x82
    SYNC_WRITE = 0x83
    FAST_SYNC_READ = 0x8A
    BULK_READ = 0x92
    BULK_WRITE = 0x93
    FAST_BULK_READ = 0x9A


class Err(IntEnum):
    """Error numbers of the status packet's ERR byte (low 7 bits)."""
    NONE = 0
    RESULT_FAIL = 1
    INSTRUCTION = 2
    CRC = 3
    DATA_RANGE = 4
    DATA_LENGTH = 5
    DATA_LIMIT = 6
    ACCESS = 7


ALERT = 0x80

_CRC_TABLE: list[int] = []
for _i in range(256):
    _c = _i << 8
    for _ in range(8):
        _c = ((_c << 1) ^ 0x8005) if _c & 0x8000 else (_c << 1)
    _CRC_TABLE.append(_c & 0xFFFF)

# The same CRC, 16 bits per step: the register is 16 bits wide, so after two bytes b0 b1
# nothing of the old register is left but its XOR with them, and the new register is a
# function of that word alone: _CRC_TABLE16[crc ^ (b0 << 8 | b1)] (two byte steps folded
# into one lookup). Half the Python loop iterations; 65536 entries, built in ~15 ms.
_CRC_TABLE16: list[int] = []
for _hi in range(256):
    _c = _CRC_TABLE[_hi]
    _base, _ch = (_c << 8) & 0xFFFF, _c >> 8
    _CRC_TABLE16.extend([_base ^ _CRC_TABLE[_ch ^ _lo] for _lo in range(256)])
_WORD_UNPACKERS: dict[int, Callable[..., tuple[int, ...]]] = {}  # word count -> Struct(">nH").unpack_from


def _crc16_span(buf: bytes | bytearray | memoryview, start: int, end: int, crc: int) -> int:
    """crc continued over buf[start:end] (no slice copied)."""
    if (end - start) & 1:  # the odd byte first, one byte step, so the rest is whole words
        crc = ((crc << 8) & 0xFFFF) ^ _CRC_TABLE[(crc >> 8) ^ buf[start]]
        start += 1
    words = (end - start) >> 1
    unpack_from = _WORD_UNPACKERS.get(words)
    if unpack_from is None:
        unpack_from = _WORD_UNPACKERS[words] = struct.Struct(f">{words}H").unpack_from
    table = _CRC_TABLE16
    for w in unpack_from(buf, start):
        crc = table[crc ^ w]
    return crc


def crc16(data: bytes | bytearray | memoryview, crc: int = 0) -> int:
    """CRC-16/BUYPASS (poly 0x8005, init 0, no reflection); check("123456789") = 0xFEE8.
    `crc` continues a CRC: crc16(a + b) == crc16(b, crc16(a))."""
    return _crc16_span(data, 0, len(data), crc)


def crc16_bytewise(data: bytes | bytearray | memoryview, crc: int = 0) -> int:
    """crc16 one byte per step: the textbook table algorithm, the reference for tests."""
    for b in data:
        crc = ((crc << 8) ^ _CRC_TABLE[((crc >> 8) ^ b) & 0xFF]) & 0xFFFF
    return crc


_STUFF_PATTERN = b"\xff\xff\xfd"


def stuff(body: bytes) -> bytes:
    """Insert FD after every FF FF FD in `body` (instruction byte .. last parameter).

    Per the e-manual the pattern is searched with the header's FF FF FD as history only
    from the instruction byte on: stuffing applies to the body alone."""
    if _STUFF_PATTERN not in body:
        return bytes(body)  # nothing to stuff (the usual case): skip the byte loop
    out = bytearray()
    for b in body:
        out.append(b)
        if b == 0xFD and len(out) >= 3 and out[-2] == 0xFF and out[-3] == 0xFF:
            out.append(0xFD)
    return bytes(out)


def unstuff(body: bytes) -> bytes:
    """Remove the FD that follows each FF FF FD in a stuffed body."""
    if _STUFF_PATTERN not in body:
        return bytes(body)  # no pattern, so no stuffing byte: skip the byte loop
    out = bytearray()
    i = 0
    n = len(body)
    while i < n:
        b = body[i]
        out.append(b)
        if b == 0xFD and len(out) >= 3 and out[-2] == 0xFF and out[-3] == 0xFF and i + 1 < n and body[i + 1] == 0xFD:
            i += 1  # skip the stuffing byte
        i += 1
    return bytes(out)


def _frame(dxl_id: int, body: bytes, stuffing: bool = True) -> bytes:
    if not 0 <= dxl_id <= 0xFE:
        raise ValueError(f"Dynamixel ID {dxl_id} out of range 0..254")
    wire = stuff(body) if stuffing else body
    length = len(wire) + 2
    if length > 0xFFFF:
        raise ValueError(f"packet body of {len(wire)} bytes is too long")
    pkt = HEADER + bytes((dxl_id, length & 0xFF, length >> 8)) + wire
    return pkt + struct.pack("<H", crc16(pkt))


def instruction(dxl_id: int, inst: int, params: bytes = b"") -> bytes:
    """An instruction packet, stuffed and with its CRC."""
    return _frame(dxl_id, bytes((inst,)) + bytes(params))


def status(dxl_id: int, error: int, params: bytes = b"") -> bytes:
    """A status (reply) packet, stuffed and with its CRC."""
    return _frame(dxl_id, bytes((STATUS_INST, error & 0xFF)) + bytes(params))


def fast_status(parts: list[tuple[int, int, bytes]]) -> bytes:
    """The single reply of FAST_SYNC_READ / FAST_BULK_READ: ID 0xFE,
    `55 | ERR ID data CRC | ERR ID data CRC ...`, each CRC the running CRC of the packet
    so far (the last one is the packet CRC). Not byte-stuffed. parts = (id, err, data)."""
    if not parts:
        raise ValueError("fast status needs at least one servo")
    length = 1 + sum(len(d) + 4 for _, _, d in parts)
    pkt = bytearray(HEADER + bytes((BROADCAST_ID, length & 0xFF, length >> 8, STATUS_INST)))
    # Each CRC covers the packet so far, the CRCs before it included: continue the running
    # CRC over what was added since the last one (previous CRC bytes + this segment)
    # instead of recomputing it from the header (quadratic in the number of servos).
    crc = 0
    done = 0
    for dxl_id, err, data in parts:
        pkt.append(err & 0xFF)
        pkt.append(dxl_id)
        pkt += data
        crc = _crc16_span(pkt, done, len(pkt), crc)
        pkt += crc.to_bytes(2, "little")
        done = len(pkt) - 2
    return bytes(pkt)


class _FastStatusTables:
    """CRC-16/BUYPASS is linear (init 0, no final XOR): the register after a message is the
    XOR of each byte's own contribution, and continuing from a register r over bytes m is
    (r over zeros) XOR (0 over m). For a fast reply with segments of one size S (ERR, ID,
    data), the running CRC after segment k+1 is therefore F(R_k) ^ c_{k+1}: F(r) = r
    continued over its own two CRC bytes and S zeros, itself linear in r, so the XOR of a
    table for its low byte and one for its high byte (F_lo, F_hi: 256 entries each, built in
    well under a millisecond); c = the segment's CRC from zero, for all segments at once
    from Z[i][b] (byte b at position i of a segment, followed by S-1-i zeros). Two lookups
    per servo instead of a CRC loop over its bytes."""

    def __init__(self, seg: int) -> None:
        table = np.array(_CRC_TABLE, dtype=np.int64)

        def step(r, b):
            return ((r << 8) & 0xFFFF) ^ table[((r >> 8) ^ b) & 0xFF]

        def f_of(r):
            f = step(step(r, r & 0xFF), r >> 8)
            for _ in range(seg):
                f = step(f, 0)
            return f

        byte = np.arange(256, dtype=np.int64)
        self.F_lo = f_of(byte).tolist()
        self.F_hi = f_of(byte << 8).tolist()
        # Z[seg-1][b] = b from a zero register; each position further from the end adds a zero byte
        z = np.zeros((seg, 256), dtype=np.int64)
        z[seg - 1] = table[byte]
        for i in range(seg - 2, -1, -1):
            z[i] = step(z[i + 1], 0)
        self.Z = z
        self.cols = np.arange(seg)
        self.seg = seg
        self._heads: dict[int, tuple[bytes, int]] = {}

    def head(self, n: int) -> tuple[bytes, int]:
        """The reply's first 8 bytes for n servos, and their CRC register continued over
        `seg` zero bytes (what the first segment's own CRC is XORed onto)."""
        got = self._heads.get(n)
        if got is None:
            total = 1 + n * (self.seg + 2)
            head = HEADER + bytes((BROADCAST_ID, total & 0xFF, total >> 8, STATUS_INST))
            got = self._heads[n] = (head, _crc_shift(_crc16_span(head, 0, len(head), 0), self.seg))
        return got


_FAST_TABLES: dict[int, _FastStatusTables] = {}


def fast_status_block(ids: bytes, errs: bytes, block: bytes, length: int) -> bytes:
    """fast_status for servos that all answer `length` bytes: ids and errs one byte per
    servo, block their data one after the other. The same bytes as fast_status (tested
    against fast_status_reference), the CRCs through _FastStatusTables."""
    n = len(ids)
    if n == 0 or len(errs) != n or len(block) != n * length:
        raise ValueError("fast status needs one ERR, ID and `length` data bytes per servo")
    seg = length + 2
    tables = _FAST_TABLES.get(seg)
    if tables is None:
        tables = _FAST_TABLES[seg] = _FastStatusTables(seg)
    rows = np.empty((n, seg + 2), dtype=np.uint8)
    rows[:, 0] = np.frombuffer(errs, np.uint8)
    rows[:, 1] = np.frombuffer(ids, np.uint8)
    rows[:, 2:seg] = np.frombuffer(block, np.uint8).reshape(n, length)
    segs = np.bitwise_xor.reduce(tables.Z[tables.cols, rows[:, :seg]], axis=1).tolist()
    head, r = tables.head(n)
    f_lo, f_hi = tables.F_lo, tables.F_hi
    crcs = [r ^ segs[0]]           # the header's register continued over the first segment
    r = crcs[0]
    for c in segs[1:]:
        r = f_lo[r & 0xFF] ^ f_hi[r >> 8] ^ c
        crcs.append(r)
    cr = np.array(crcs, dtype=np.uint16)
    rows[:, seg] = cr & 0xFF
    rows[:, seg + 1] = cr >> 8
    return head + rows.tobytes()


def _crc_shift(r: int, n: int) -> int:
    """Register r continued over n zero bytes."""
    for _ in range(n):
        r = ((r << 8) & 0xFFFF) ^ _CRC_TABLE[r >> 8]
    return r


def fast_status_reference(parts: list[tuple[int, int, bytes]]) -> bytes:
    """fast_status with every CRC computed from the packet's start (the definition)."""
    if not parts:
        raise ValueError("fast status needs at least one servo")
    length = 1 + sum(len(d) + 4 for _, _, d in parts)
    pkt = bytearray(HEADER + bytes((BROADCAST_ID, length & 0xFF, length >> 8, STATUS_INST)))
    for dxl_id, err, data in parts:
        pkt += bytes((err & 0xFF, dxl_id)) + bytes(data)
        pkt += struct.pack("<H", crc16_bytewise(pkt))
    return bytes(pkt)


def parse_fast_status(params: bytes, lengths: list[int]) -> list[tuple[int, int, bytes]]:
    """Split a fast reply's body (everything after 0x55, final CRC removed, which is how
    the decoder hands it over: ERR of the first servo, then ID, data, CRC ...) into
    (id, err, data) per servo, given each servo's data length in order."""
    out = []
    i = 0
    for k, n in enumerate(lengths):
        last = k == len(lengths) - 1
        need = 2 + n + (0 if last else 2)
        if i + need > len(params):
            raise ValueError(f"fast reply truncated at servo {k} (need {need} bytes at {i}, have {len(params) - i})")
        err, dxl_id = params[i], params[i + 1]
        out.append((dxl_id, err, bytes(params[i + 2:i + 2 + n])))
        i += need
    return out


@dataclass
class Packet:
    """A decoded packet: `inst` is 0x55 for status packets, then `error` is ERR and
    `params` the bytes after it; for instruction packets `error` is None."""
    id: int
    inst: int
    params: bytes
    error: int | None = None
    raw: bytes = field(default=b"", repr=False)

    @property
    def is_status(self) -> bool:
        return self.inst == STATUS_INST


class Decoder:
    """Streaming decoder: feed() bytes as they arrive, packets() yields every complete,
    CRC-valid packet. Garbage before a header, truncated packets (a later header inside
    an unfinished one) and CRC failures are skipped one byte at a time so a real packet
    that follows is still found. Counters: crc_errors, discarded (bytes skipped).

    A status packet from ID 0xFE is a fast-read reply and is not unstuffed."""

    crc = staticmethod(crc16)  # the checksum used (reference.py swaps in the bytewise one)

    def __init__(self, max_length: int = MAX_LENGTH) -> None:
        self.buf = bytearray()
        self.max_length = max_length
        self.crc_errors = 0
        self.discarded = 0
        self.bad_crc_ids: list[int] = []  # IDs seen in packets that failed the CRC

    def feed(self, data: bytes) -> None:
        self.buf += data

    def _drop(self, n: int) -> None:
        del self.buf[:n]
        self.discarded += n

    def next(self) -> Packet | None:
        buf = self.buf
        while True:
            idx = buf.find(HEADER)
            if idx < 0:
                # keep a possible header prefix at the end
                keep = 0
                for k in (3, 2, 1):
                    if len(buf) >= k and bytes(buf[-k:]) == HEADER[:k]:
                        keep = k
                        break
                if len(buf) > keep:
                    self._drop(len(buf) - keep)
                return None
            if idx:
                self._drop(idx)
            if len(buf) < 7:
                return None
            length = buf[5] | (buf[6] << 8)
            if length < 3 or length > self.max_length:
                self._drop(1)
                continue
            total = 7 + length
            if len(buf) < total:
                # a packet that never completes is given up when a complete packet after it
                # proves it truncated: any later header, not only the first (a header inside
                # the cut packet may itself be cut short), as the C decoder does
                nxt = buf.find(HEADER, 1)
                while nxt > 0 and not self._complete_candidate(nxt):
                    nxt = buf.find(HEADER, nxt + 1)
                if nxt > 0:
                    self._drop(nxt)
                    continue
                return None
            raw = bytes(buf[:total])
            if self.crc(raw[:-2]) != (raw[-2] | (raw[-1] << 8)):
                self.crc_errors += 1
                self.bad_crc_ids.append(raw[4])
                self._drop(1)
                continue
            del buf[:total]
            dxl_id, inst = raw[4], raw[7]
            body = raw[8:-2]
            if not (inst == STATUS_INST and dxl_id == BROADCAST_ID):
                body = unstuff(body)
            if inst == STATUS_INST:
                if not body:
                    continue  # status without ERR byte: malformed
                return Packet(dxl_id, inst, bytes(body[1:]), body[0], raw)
            return Packet(dxl_id, inst, bytes(body), None, raw)

    def _complete_candidate(self, start: int) -> bool:
        """True when a complete, CRC-valid packet starts at `start` in the buffer."""
        buf = self.buf
        if len(buf) < start + 7:
            return False
        length = buf[start + 5] | (buf[start + 6] << 8)
        end = start + 7 + length
        if length < 3 or length > self.max_length or len(buf) < end:
            return False
        raw = bytes(buf[start:end])
        return self.crc(raw[:-2]) == (raw[-2] | (raw[-1] << 8))

    def packets(self):
        while True:
            p = self.next()
            if p is None:
                return
            yield p


# --- little helpers for building instruction parameters -------------------------------------

def u16(v: int) -> bytes:
    return struct.pack("<H", v & 0xFFFF)


def le(value: int, size: int) -> bytes:
    """`value` as `size` little-endian bytes (two's complement for negatives)."""
    if size not in (1, 2, 4):
        raise ValueError(f"data size {size} is not 1, 2 or 4 bytes")
    return (value & ((1 << (8 * size)) - 1)).to_bytes(size, "little")


def from_le(data: bytes, signed: bool = False) -> int:
    return int.from_bytes(data, "little", signed=signed)


def read_params(addr: int, length: int) -> bytes:
    return u16(addr) + u16(length)


def write_params(addr: int, data: bytes) -> bytes:
    return u16(addr) + bytes(data)


def sync_read_params(addr: int, length: int, ids: list[int]) -> bytes:
    return u16(addr) + u16(length) + bytes(ids)


def sync_write_params(addr: int, length: int, data: dict[int, bytes]) -> bytes:
    out = bytearray(u16(addr) + u16(length))
    for dxl_id, d in data.items():
        if len(d) != length:
            raise ValueError(f"sync write data for ID {dxl_id} is {len(d)} bytes, expected {length}")
        out += bytes((dxl_id,)) + d
    return bytes(out)


def bulk_read_params(items: list[tuple[int, int, int]]) -> bytes:
    out = bytearray()
    for dxl_id, addr, length in items:
        out += bytes((dxl_id,)) + u16(addr) + u16(length)
    return bytes(out)


def bulk_write_params(items: list[tuple[int, int, bytes]]) -> bytes:
    out = bytearray()
    for dxl_id, addr, data in items:
        out += bytes((dxl_id,)) + u16(addr) + u16(len(data)) + bytes(data)
    return bytes(out)


def wire_bits(n_bytes: int) -> int:
    """Bits on the wire for n bytes of 8N1 serial (start + 8 data + stop)."""
    return 10 * n_bytes
