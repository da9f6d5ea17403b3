"""The host codec against the e-manual's examples and check values; stuffing and the
streaming decoder's resynchronisation; control tables cross-checked with the per-model
files shipped in dynamixel-sdk 4.x (dynamixel_easy_sdk/control_table, ROBOTIS's own)."""

from __future__ import annotations

from pathlib import Path

import dynamixel_easy_sdk
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from stride.dxl import protocol as P
from stride.dxl.control_table import table

PING = bytes.fromhex("FF FF FD 00 01 03 00 01 19 4E")
PING_REPLY = bytes.fromhex("FF FF FD 00 01 07 00 55 00 06 04 26 65 5D")


def test_crc_check_value_and_spec_examples():
    assert P.crc16(b"123456789") == 0xFEE8
    assert P.instruction(1, P.Inst.PING) == PING
    assert P.status(1, 0, bytes((0x06, 0x04, 0x26))) == PING_REPLY


def test_stuffing_on_the_wire():
    pkt = P.instruction(1, P.Inst.WRITE, P.write_params(224, b"\xff\xff\xfd\x01"))
    assert b"\xff\xff\xfd\xfd\x01" in pkt
    assert pkt[5] | pkt[6] << 8 == len(pkt) - 7             # LEN counts the stuffed bytes
    d = P.Decoder()
    d.feed(pkt)
    got = d.next()
    assert got is not None and got.params == P.write_params(224, b"\xff\xff\xfd\x01")


@settings(max_examples=300, deadline=None, derandomize=True)
@given(st.binary(max_size=64), st.integers(0, 252))
def test_stuff_roundtrip(body, dxl_id):
    assert P.unstuff(P.stuff(body)) == body
    d = P.Decoder()
    d.feed(P.status(dxl_id, 0, body))
    got = d.next()
    assert got is not None and got.params == body and got.id == dxl_id


@settings(max_examples=200, deadline=None, derandomize=True)
@given(st.binary(max_size=40), st.binary(max_size=30), st.integers(0, 252))
def test_decoder_resyncs_after_garbage_and_partial(garbage, body, dxl_id):
    good = P.status(dxl_id, 0, body)
    partial = P.status(7, 0, b"\x01\x02\x03\x04\x05")[:9]
    d = P.Decoder()
    for chunk in (garbage, partial, good[:5], good[5:]):
        d.feed(chunk)
    found = list(d.packets())
    assert found and found[-1].id == dxl_id and found[-1].params == body


def test_decoder_counts_crc_errors_and_finds_next():
    bad = bytearray(P.status(3, 0, b"\x10\x20"))
    bad[-1] ^= 0xFF
    d = P.Decoder()
    d.feed(bytes(bad) + P.status(4, 0, b"\x30"))
    found = list(d.packets())
    assert [p.id for p in found] == [4] and d.crc_errors == 1


def test_fast_reply_layout():
    pkt = P.fast_status([(1, 0, b"\x01\x02"), (2, 0x80, b"\x03\x04")])
    assert pkt[4] == 0xFE and pkt[5] | pkt[6] << 8 == 1 + 2 * (2 + 4)
    # first servo's CRC is the CRC of the packet up to its data
    first_end = 8 + 2 + 2
    assert int.from_bytes(pkt[first_end:first_end + 2], "little") == P.crc16(pkt[:first_end])
    d = P.Decoder()
    d.feed(pkt)
    got = d.next()
    assert got is not None and got.id == 0xFE
    parts = P.parse_fast_status(bytes([got.error]) + got.params, [2, 2])
    assert parts == [(1, 0, b"\x01\x02"), (2, 0x80, b"\x03\x04")]


def _sdk_model(name: str) -> set[tuple[int, int]]:
    path = Path(dynamixel_easy_sdk.__file__).parent / "control_table" / f"{name}.model"
    rows = set()
    section = ""
    for line in path.read_text().splitlines():
        if line.startswith("["):
            section = line
            continue
        parts = line.split("\t")
        if section == "[control table]" and len(parts) >= 3 and parts[0].isdigit():
            rows.add((int(parts[0]), int(parts[1])))
    return rows


@pytest.mark.parametrize("model", ["xm430-w350", "xl430-w250", "xm540-w270"])
def test_tables_match_robotis_model_files(model):
    ours = table(model)
    theirs = _sdk_model(model.replace("-", "_"))
    for addr, size in theirs:
        f = ours.at(addr)
        if addr in (168, 224, 578, 634):                     # indirect blocks listed by first entry
            assert f is not None
            continue
        assert f is not None and f.addr == addr and f.size == size, f"{model}: {addr}/{size} vs {f}"
    listed = {a for a, _ in theirs}
    for f in ours.fields:
        if not f.name.startswith("Indirect"):
            assert f.addr in listed, f"{model}: {f.name} at {f.addr} is not in ROBOTIS's file"
