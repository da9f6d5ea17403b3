"""Serial framing of the host link, the Python twin of firmware/drivers/stride_link_frame.c:
each record (11-bit CAN ID, DLC, data, CRC-16/CCITT-FALSE) is COBS-encoded between 0x00
delimiters; the streaming decoder resynchronises at the next zero after noise."""

from __future__ import annotations

import binascii
from dataclasses import dataclass, field

MAX_ID = 0x7FF
COBS_MAX = 14  # record of 13 bytes plus the COBS overhead byte


def crc16_ccitt(data: bytes, crc: int = 0xFFFF) -> int:
    """CRC-16/CCITT-FALSE (poly 0x1021, init 0xFFFF, no reflection): binascii's crc_hqx is
    this CRC (in C); crc16_ccitt_bitwise is the definition it is tested against."""
    return binascii.crc_hqx(data, crc)


def crc16_ccitt_bitwise(data: bytes, crc: int = 0xFFFF) -> int:
    for b in data:
        crc ^= b << 8
        for _ in range(8):
            crc = ((crc << 1) ^ 0x1021) & 0xFFFF if crc & 0x8000 else (crc << 1) & 0xFFFF
    return crc


def cobs_encode(data: bytes) -> bytes:
    out = bytearray([0])
    code_at, code = 0, 1
    for b in data:
        if b == 0:
            out[code_at] = code
            code_at, code = len(out), 1
            out.append(0)
        else:
            out.append(b)
            code += 1
    out[code_at] = code
    return bytes(out)


def cobs_decode(data: bytes) -> bytes | None:
    """COBS-decoded `data`, None when malformed. Each code byte but the first stands for a
    zero in the result, so the common case (no 0xFF code, as in every record of the link)
    zeroes the code positions in a copy and drops the first byte: a step per zero instead
    of a slice per run. cobs_decode_reference is the definition (tested equal)."""
    out = bytearray(data)
    n = len(out)
    i = 0
    while i < n:
        code = out[i]
        if code == 0 or code == 0xFF:
            return cobs_decode_reference(data)
        out[i] = 0
        i += code
    if i != n:
        return None   # the last run claims bytes that are not there
    return bytes(out[1:])


def cobs_decode_reference(data: bytes) -> bytes | None:
    out = bytearray()
    i = 0
    while i < len(data):
        code = data[i]
        i += 1
        if code == 0 or i + code - 1 > len(data):
            return None
        out += data[i:i + code - 1]
        i += code - 1
        if code < 0xFF and i < len(data):
            out.append(0)
    return bytes(out)


def encode_frame(can_id: int, data: bytes) -> bytes:
    """One frame as it goes on the wire: 00 COBS(id_lo id_hi dlc data crc_lo crc_hi) 00."""
    if not 0 <= can_id <= MAX_ID or len(data) > 8:
        raise ValueError(f"frame id 0x{can_id:x} / {len(data)} bytes does not fit a classic 11-bit CAN frame")
    rec = bytes([can_id & 0xFF, can_id >> 8, len(data)]) + bytes(data)
    crc = crc16_ccitt(rec)
    return b"\x00" + cobs_encode(rec + bytes([crc & 0xFF, crc >> 8])) + b"\x00"


@dataclass
class Deframer:
    """Streaming decoder; feed() returns the (id, data) frames completed by the bytes."""
    frames_ok: int = 0
    bad_crc: int = 0
    malformed: int = 0
    _buf: bytearray = field(default_factory=bytearray)
    _overflow: bool = False

    def feed(self, data: bytes) -> list[tuple[int, bytes]]:
        # split at the delimiters (in C) rather than a loop per byte: the first piece continues
        # the record in progress, the last one starts the next; a run of more than COBS_MAX
        # bytes is an overflow (malformed at its closing zero), of which COBS_MAX are kept
        frames = []
        pieces = bytes(data).split(b"\x00")
        buf = self._buf
        for k, piece in enumerate(pieces):
            if len(buf) + len(piece) > COBS_MAX:
                self._overflow = True
                buf += piece[:COBS_MAX - len(buf)]
            else:
                buf += piece
            if k == len(pieces) - 1:
                break  # no zero after it yet
            if self._overflow:
                self.malformed += 1
            elif buf:
                f = self._finish(bytes(buf))
                if f:
                    frames.append(f)
            buf.clear()
            self._overflow = False
        return frames

    def feed_bytewise(self, data: bytes) -> list[tuple[int, bytes]]:
        """feed() one byte per step: the definition it is tested against."""
        frames = []
        for b in data:
            if b:
                if len(self._buf) < COBS_MAX:
                    self._buf.append(b)
                else:
                    self._overflow = True
                continue
            if self._overflow:
                self.malformed += 1
            elif self._buf:
                f = self._finish(bytes(self._buf))
                if f:
                    frames.append(f)
            self._buf.clear()
            self._overflow = False
        return frames

    def _finish(self, enc: bytes) -> tuple[int, bytes] | None:
        rec = cobs_decode(enc)
        if rec is None or len(rec) < 5 or rec[2] > 8 or len(rec) != rec[2] + 5:
            self.malformed += 1
            return None
        if crc16_ccitt(rec[:-2]) != rec[-2] | (rec[-1] << 8):
            self.bad_crc += 1
            return None
        can_id = rec[0] | (rec[1] << 8)
        if can_id > MAX_ID:
            self.malformed += 1
            return None
        self.frames_ok += 1
        return can_id, bytes(rec[3:3 + rec[2]])
