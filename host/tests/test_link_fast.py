"""The link's fast paths held to their definitions: catalogue.decode (shift and mask per
signal) against cantools' Message.decode, crc16_ccitt (binascii) against the bitwise CRC,
Deframer.feed (split at zeros) against the byte-by-byte decoder."""

from __future__ import annotations

import math
import random

from stride.link import catalogue as cat
from stride.link.framing import Deframer, cobs_encode, crc16_ccitt, crc16_ccitt_bitwise, encode_frame


def _same(a, b) -> bool:
    return type(a) is type(b) and (a == b or (isinstance(a, float) and math.isnan(a) and math.isnan(b)))


def test_fast_decode_equals_cantools_for_every_message():
    rng = random.Random(11)
    for msg in cat.database().messages:
        n = msg.length
        samples = [bytes(n), b"\xff" * n, b"\x80" * n, b"\x7f" * n] + \
            [bytes(rng.randrange(256) for _ in range(n)) for _ in range(200)]
        for data in samples:
            fast, ref = cat.decode(msg.frame_id | 3, data), cat.decode_reference(msg.frame_id | 3, data)
            assert (fast.name, fast.node, list(fast.signals)) == (ref.name, ref.node, list(ref.signals))
            for k, v in ref.signals.items():
                assert _same(fast.signals[k], v), (msg.name, k, data.hex(), fast.signals[k], v)
        # wrong lengths and unknown IDs are refused by both
        assert cat.decode(msg.frame_id | 3, bytes(n + 1)) is None
        assert cat.decode_reference(msg.frame_id | 3, bytes(n + 1)) is None
    assert cat.decode(0x7F0 | 1, bytes(8)) is None and cat.decode_reference(0x7F0 | 1, bytes(8)) is None


def test_crc_equals_bitwise_definition():
    rng = random.Random(12)
    assert crc16_ccitt(b"123456789") == crc16_ccitt_bitwise(b"123456789") == 0x29B1
    for _ in range(500):
        data = bytes(rng.randrange(256) for _ in range(rng.randrange(0, 16)))
        init = rng.randrange(0x10000)
        assert crc16_ccitt(data, init) == crc16_ccitt_bitwise(data, init)


def test_deframer_split_equals_bytewise_on_noisy_streams():
    rng = random.Random(13)
    stream = bytearray()
    for _ in range(400):
        kind = rng.randrange(6)
        can_id = rng.randint(0, 0x7FF)
        data = bytes(rng.choice([0, rng.randint(0, 255)]) for _ in range(rng.randint(0, 8)))
        if kind == 0:    # garbage without zeros, some runs longer than a record
            stream += bytes(rng.randint(1, 255) for _ in range(rng.randint(1, 40)))
        elif kind == 1:  # a bad CRC
            rec = bytes([can_id & 0xFF, can_id >> 8, len(data)]) + data
            crc = crc16_ccitt(rec) ^ 0x0400
            stream += b"\x00" + cobs_encode(rec + bytes([crc & 0xFF, crc >> 8])) + b"\x00"
        elif kind == 2:  # stray zeros
            stream += b"\x00" * rng.randint(1, 3)
        else:
            stream += encode_frame(can_id, data)
    fast, slow = Deframer(), Deframer()
    got, want = [], []
    i = 0
    while i < len(stream):
        n = rng.choice([1, 2, 5, 13, 64, 500])
        got += fast.feed(bytes(stream[i:i + n]))
        want += slow.feed_bytewise(bytes(stream[i:i + n]))
        i += n
        assert (fast.frames_ok, fast.bad_crc, fast.malformed) == (slow.frames_ok, slow.bad_crc, slow.malformed)
        assert (bytes(fast._buf), fast._overflow) == (bytes(slow._buf), slow._overflow)
    assert got == want and len(got) > 150 and fast.bad_crc > 0 and fast.malformed > 0


def test_cobs_decode_equals_the_definition():
    from stride.link.framing import cobs_decode, cobs_decode_reference
    rng = random.Random(14)
    for _ in range(3000):
        kind = rng.randrange(3)
        if kind == 0:
            data = cobs_encode(bytes(rng.choice([0, rng.randrange(256)]) for _ in range(rng.randrange(0, 300))))
        else:   # garbage, with or without zeros and 0xFF codes
            data = bytes(rng.choice([0, 0xFF, 1, 2, rng.randrange(256)]) for _ in range(rng.randrange(0, 20)))
        assert cobs_decode(data) == cobs_decode_reference(data), data.hex()


def test_every_message_has_the_fast_decode():
    """The shipped DBC is all Intel, unmultiplexed: no message falls back to cantools."""
    assert all(isinstance(d, cat._FastDecoder) for d in cat._fast_decoders().values())
