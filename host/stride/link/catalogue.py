"""The message catalogue on the host: cantools over firmware/protocol/stride.dbc, the same
file the firmware's codec is generated from. Frame ID = (message type << 4) | node; value
tables of the DBC give the words for result codes, states and feet."""

from __future__ import annotations

import struct
from dataclasses import dataclass
from functools import lru_cache
from typing import Any

import cantools
from cantools.database.conversion import IdentityConversion, LinearConversion, LinearIntegerConversion

from ..native import REPO_ROOT

DBC_PATH = REPO_ROOT / "firmware" / "protocol" / "stride.dbc"
PROTOCOL_VERSION = 1  # must equal STRIDE_LINK_PROTOCOL_VERSION in firmware/drivers/stride_link.h
NODE_MASK = 0x0F
BROADCAST = 0
FIRST_TELEMETRY_TYPE = 0x20

# Heartbeat error bits (stride_error_bit in stride_link.h)
ERROR_BITS = {
    0: "estop", 1: "host_lost", 2: "servo", 3: "bus", 4: "strength", 5: "balance",
    6: "overrun", 7: "voltage", 8: "temperature", 9: "ik", 10: "numeric",
}

RESULT_TEXT = {
    "ok": "accepted",
    "unknown_message": "the board does not know this message",
    "bad_length": "the frame has the wrong length for this message",
    "out_of_range": "a value is out of range",
    "queue_full": "the board's queue is full",
    "wrong_state": "not possible in the board's current state",
    "unknown_parameter": "no such parameter",
    "incomplete": "parts of a multi-frame command are missing",
    "bad_index": "no such link or joint on this robot",
    "unreachable": "the target cannot be reached",
    "fault": "the board is in fault: clear errors first",
    "torque_off": "servo torque is off: turn torque on first",
    "overloaded": "the robot with its declared loads needs more than the leg servos can give: lighten the load",
}


@lru_cache(maxsize=1)
def database() -> cantools.database.can.Database:
    return cantools.database.load_file(str(DBC_PATH))


def message(name: str):
    return database().get_message_by_name(name)


def message_type(name: str) -> int:
    return message(name).frame_id >> 4


def frame_id(name: str, node: int) -> int:
    return message(name).frame_id | (node & NODE_MASK)


def encode(name: str, node: int, **signals: Any) -> tuple[int, bytes]:
    """Encode with range checks (cantools strict): raises ValueError naming the signal."""
    msg = message(name)
    try:
        data = msg.encode(signals, scaling=True, strict=True)
    except (cantools.database.EncodeError, KeyError) as exc:
        raise ValueError(f"{name}: {exc}") from None
    return msg.frame_id | (node & NODE_MASK), data


@dataclass
class Decoded:
    name: str
    node: int
    signals: dict[str, Any]

    def __getitem__(self, key: str) -> Any:
        return self.signals[key]


def decode_reference(can_id: int, data: bytes) -> Decoded | None:
    """decode() through cantools' own Message.decode: the reference the fast path is tested against."""
    try:
        msg = database().get_message_by_frame_id(can_id & ~NODE_MASK)
    except KeyError:
        return None
    if len(data) != msg.length:
        return None
    values = msg.decode(data, decode_choices=False, scaling=True)
    return Decoded(msg.name, can_id & NODE_MASK, dict(values))


_FLOAT = {32: struct.Struct("<f"), 64: struct.Struct("<d")}


class _FastDecoder:
    """One message's decode as cantools does it (decode_choices=False, scaling=True), from
    the same database: every signal of the DBC is Intel byte order and unmultiplexed, so
    a signal is a shift and mask of the frame read as one little-endian integer, then the
    signal's own conversion (the same `raw * scale + offset` expression). Several times
    faster than Message.decode, which the lockstep simulation pays for every telemetry frame."""

    def __init__(self, msg) -> None:
        self.name = msg.name
        self.length = msg.length
        self.signals = []
        for sig in msg.signals:
            if sig.byte_order != "little_endian" or sig.multiplexer_ids or sig.is_multiplexer:
                raise ValueError(f"{msg.name}.{sig.name}: only unmultiplexed Intel signals have a fast decode")
            if sig.is_float and sig.length not in _FLOAT:
                raise ValueError(f"{msg.name}.{sig.name}: float of {sig.length} bits")
            conv = sig.conversion
            if type(conv) in (LinearConversion, LinearIntegerConversion):
                kind, a, b = 1, conv.scale, conv.offset
            elif type(conv) is IdentityConversion:
                kind, a, b = 0, None, None
            else:  # named values and anything else: the conversion itself, choices not decoded
                kind, a, b = 2, conv.raw_to_scaled, None
            mask = (1 << sig.length) - 1
            self.signals.append((sig.name, sig.start, mask, sig.is_signed and not sig.is_float,
                                 _FLOAT[sig.length].unpack if sig.is_float else None, kind, a, b))

    def __call__(self, data: bytes) -> dict[str, Any]:
        word = int.from_bytes(data, "little")
        out: dict[str, Any] = {}
        for name, start, mask, signed, unpack_float, kind, a, b in self.signals:
            raw = (word >> start) & mask
            if signed and raw > mask >> 1:
                raw -= mask + 1
            elif unpack_float is not None:
                raw = unpack_float(raw.to_bytes((mask.bit_length() + 7) // 8, "little"))[0]
            if kind == 1:
                out[name] = raw * a + b
            elif kind == 0:
                out[name] = raw
            else:
                out[name] = a(raw, False)
        return out


class _CantoolsDecoder:
    """A message the fast decode does not cover (multiplexed, Motorola byte order): cantools."""

    def __init__(self, msg) -> None:
        self.name, self.length, self._msg = msg.name, msg.length, msg

    def __call__(self, data: bytes) -> dict[str, Any]:
        return dict(self._msg.decode(data, decode_choices=False, scaling=True))


@lru_cache(maxsize=1)
def _fast_decoders() -> dict[int, _FastDecoder | _CantoolsDecoder]:
    out: dict[int, _FastDecoder | _CantoolsDecoder] = {}
    for m in database().messages:
        try:
            out[m.frame_id] = _FastDecoder(m)
        except ValueError:
            out[m.frame_id] = _CantoolsDecoder(m)
    return out


def decode(can_id: int, data: bytes) -> Decoded | None:
    """Decode a frame; None for IDs not in the catalogue or wrong lengths. Same values, types
    and signal order as decode_reference (cantools), by a precomputed shift-and-mask per signal."""
    dec = _fast_decoders().get(can_id & ~NODE_MASK)
    if dec is None or len(data) != dec.length:
        return None
    return Decoded(dec.name, can_id & NODE_MASK, dec(data))


def choices(message_name: str, signal: str) -> dict[int, str]:
    return dict(_choices(message_name, signal))


@lru_cache(maxsize=None)
def _choices(message_name: str, signal: str) -> dict[int, str]:
    sig = message(message_name).get_signal_by_name(signal)
    return {int(k): str(v) for k, v in (sig.choices or {}).items()}


def result_name(code: int) -> str:
    return _choices("Ack", "result").get(int(code), f"result {code}")


def result_words(code: int) -> str:
    name = result_name(code)
    return RESULT_TEXT.get(name, name.replace("_", " "))


def state_name(code: int) -> str:
    return _choices("Heartbeat", "state").get(int(code), f"state {code}")


def error_names(bits: int) -> list[str]:
    return [name for bit, name in ERROR_BITS.items() if bits & (1 << bit)] + \
        [f"bit{b}" for b in range(16) if bits & (1 << b) and b not in ERROR_BITS]


def type_name(msg_type: int) -> str:
    try:
        return database().get_message_by_frame_id(msg_type << 4).name
    except KeyError:
        return f"type 0x{msg_type:02x}"
