"""The firmware's C codec (through libstride.so) held against the host codec on random
packets: the same bytes on the wire, the same packets out of the same noisy stream, and the
same unit conversion as the mock uses."""

from __future__ import annotations

import ctypes
import math

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from stride import native
from stride.dxl import protocol as P
from stride.dxl.control_table import POSITION_CENTRE, POSITION_UNIT


@pytest.fixture(scope="module")
def lib():
    L = native.lib()
    L.stride_bind_dxl_sizeof_decoder.restype = ctypes.c_size_t
    L.stride_bind_dxl_crc16.restype = ctypes.c_uint16
    L.stride_bind_dxl_crc16.argtypes = [ctypes.c_char_p, ctypes.c_size_t]
    L.stride_bind_dxl_encode.restype = ctypes.c_size_t
    L.stride_bind_dxl_encode.argtypes = [ctypes.c_void_p, ctypes.c_size_t, ctypes.c_uint8, ctypes.c_uint8,
                                         ctypes.c_char_p, ctypes.c_size_t]
    L.stride_bind_dxl_decoder_push.restype = ctypes.c_size_t
    L.stride_bind_dxl_decoder_push.argtypes = [ctypes.c_void_p, ctypes.c_char_p, ctypes.c_size_t]
    L.stride_bind_dxl_decoder_next.argtypes = [ctypes.c_void_p] + [ctypes.POINTER(ctypes.c_uint8)] * 3 + [
        ctypes.c_void_p, ctypes.c_size_t, ctypes.POINTER(ctypes.c_size_t)]
    L.stride_bind_dxl_decoder_crc_errors.restype = ctypes.c_uint32
    L.stride_bind_dxl_joint_to_ticks.restype = ctypes.c_int32
    L.stride_bind_dxl_joint_to_ticks.argtypes = [ctypes.c_int, ctypes.c_float, ctypes.c_float]
    L.stride_bind_dxl_ticks_to_joint.restype = ctypes.c_float
    L.stride_bind_dxl_ticks_to_joint.argtypes = [ctypes.c_int, ctypes.c_float, ctypes.c_int32]
    return L


def c_encode(lib, dxl_id, inst, params):
    out = ctypes.create_string_buffer(2048)
    n = lib.stride_bind_dxl_encode(out, len(out), dxl_id, inst, bytes(params), len(params))
    return out.raw[:n]


def c_decode_all(lib, stream: bytes):
    dec = ctypes.create_string_buffer(lib.stride_bind_dxl_sizeof_decoder())
    lib.stride_bind_dxl_decoder_init(dec)
    found = []
    params = ctypes.create_string_buffer(1024)
    i, e, k, n = ctypes.c_uint8(), ctypes.c_uint8(), ctypes.c_uint8(), ctypes.c_size_t()
    off = 0
    while True:
        off += lib.stride_bind_dxl_decoder_push(dec, stream[off:], len(stream) - off)
        got = False
        while lib.stride_bind_dxl_decoder_next(dec, ctypes.byref(i), ctypes.byref(k), ctypes.byref(e), params,
                                               len(params), ctypes.byref(n)):
            found.append((i.value, k.value, e.value, params.raw[:n.value]))
            got = True
        if off >= len(stream) and not got:
            return found, lib.stride_bind_dxl_decoder_crc_errors(dec)


def test_crc_check_value(lib):
    assert lib.stride_bind_dxl_crc16(b"123456789", 9) == 0xFEE8


def _crc_bitwise(data: bytes) -> int:
    """The CRC's definition (polynomial 0x8005, MSB first, initial 0), bit by bit."""
    crc = 0
    for b in data:
        crc ^= b << 8
        for _ in range(8):
            crc = ((crc << 1) ^ 0x8005) & 0xFFFF if crc & 0x8000 else (crc << 1) & 0xFFFF
    return crc


@settings(max_examples=300, deadline=None, derandomize=True)
@given(st.binary(max_size=300))
def test_table_crc_equals_the_bitwise_definition(lib, data):
    """The firmware's table-driven CRC (one lookup per byte) against the definition; every
    single byte value and the table's 256 entries are covered by the one-byte inputs."""
    assert lib.stride_bind_dxl_crc16(data, len(data)) == _crc_bitwise(data)


def test_table_crc_every_byte(lib):
    """Every entry of the four slicing tables: a value at each place of a four-byte step
    (zeros elsewhere pick entry 0 of the other tables), and behind a prefix that leaves the
    step a non-zero state to mix in."""
    for v in range(256):
        assert lib.stride_bind_dxl_crc16(bytes([v]), 1) == _crc_bitwise(bytes([v]))
        assert lib.stride_bind_dxl_crc16(bytes([0xA5, v]), 2) == _crc_bitwise(bytes([0xA5, v]))
        for pos in range(4):
            step = bytearray(4)
            step[pos] = v
            for data in (bytes(step), bytes([0x3C, 0xE1, 0x07, 0x99]) + bytes(step)):
                assert lib.stride_bind_dxl_crc16(data, len(data)) == _crc_bitwise(data), (v, pos, data)


@settings(max_examples=300, deadline=None, derandomize=True)
@given(st.integers(0, 0xFE), st.sampled_from([int(x) for x in P.Inst if x != P.Inst.STATUS]),
       st.binary(max_size=80))
def test_encoders_agree(lib, dxl_id, inst, params):
    assert c_encode(lib, dxl_id, inst, params) == P.instruction(dxl_id, inst, params)


@settings(max_examples=300, deadline=None, derandomize=True)
@given(st.integers(0, 0xFE), st.sampled_from([int(x) for x in P.Inst if x != P.Inst.STATUS]),
       st.lists(st.sampled_from([0xFF, 0xFD, 0x00, 0x01]), max_size=40).map(bytes))
def test_encoders_agree_where_stuffing_is_likely(lib, dxl_id, inst, params):
    """Parameters of FF, FD and little else: FF FF FD at every place (across the C encoder's
    four-byte steps, straight after the instruction, twice running) and lone FDs that need
    no stuffing, both sides of its quick path."""
    assert c_encode(lib, dxl_id, inst, params) == P.instruction(dxl_id, inst, params)


@settings(max_examples=200, deadline=None, derandomize=True)
@given(st.lists(st.tuples(st.integers(0, 252), st.integers(0, 255), st.binary(max_size=40)), min_size=1, max_size=4),
       st.binary(max_size=30), st.integers(0, 2**32 - 1))
def test_decoders_agree_on_noisy_streams(lib, packets, noise, seed):
    import random

    rng = random.Random(seed)
    stream = bytearray(noise)
    for dxl_id, err, body in packets:
        pkt = bytearray(P.status(dxl_id, err, body))
        if rng.random() < 0.2:                                   # some corrupted
            pkt[rng.randrange(len(pkt))] ^= 0x40
        if rng.random() < 0.2:                                   # some cut short
            pkt = pkt[: rng.randrange(1, len(pkt))]
        stream += pkt + bytes(rng.randrange(3))
    d = P.Decoder()
    d.feed(bytes(stream))
    py = [(p.id, p.inst, p.error or 0, p.params) for p in d.packets()]
    c, _ = c_decode_all(lib, bytes(stream))
    assert c == py


@settings(max_examples=300, deadline=None, derandomize=True)
@given(st.sampled_from([1, -1]), st.floats(-1.0, 1.0), st.floats(-3.0, 3.0))
def test_unit_conversion_matches_the_mock(lib, direction, offset, q):
    ticks = lib.stride_bind_dxl_joint_to_ticks(direction, offset, q)
    angle = direction * q + offset
    assert abs(ticks - (POSITION_CENTRE + angle / POSITION_UNIT)) <= 0.5 + 1e-3
    back = lib.stride_bind_dxl_ticks_to_joint(direction, offset, ticks)
    assert math.isclose(back, q, abs_tol=POSITION_UNIT)


def test_resync_past_a_truncated_packet_and_a_bad_header(lib):
    """Regression (found by hypothesis): a truncated packet, then a header with an
    impossible length, then a valid status packet: both decoders must find the last one."""
    stream = bytes.fromhex("fffffd0000094055000000000000e4da0000fffffd000044005500da8c"
                           "fffffd0000fffffd000004005500da8c0000")
    d = P.Decoder()
    d.feed(stream)
    py = [(p.id, p.inst, p.error or 0, p.params) for p in d.packets()]
    c, _ = c_decode_all(lib, stream)
    assert py == c == [(0, 0x55, 0, b"")]
