"""The message catalogue on the host: cantools over firmware/protocol/stride.dbc, the same
file the firmware's codec is generated from. Frame ID = (message type << 4) | node; value
tables of the DBC give the words for result codes, states and feet."""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache
from typing import Any

import cantools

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
    "overloaded": "the declared loads need more than the leg servos can give: lighten the load",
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


def decode(can_id: int, data: bytes) -> Decoded | None:
    """Decode a frame; None for IDs not in the catalogue or wrong lengths."""
    try:
        msg = database().get_message_by_frame_id(can_id & ~NODE_MASK)
    except KeyError:
        return None
    if len(data) != msg.length:
        return None
    values = msg.decode(data, decode_choices=False, scaling=True)
    return Decoded(msg.name, can_id & NODE_MASK, dict(values))


def choices(message_name: str, signal: str) -> dict[int, str]:
    sig = message(message_name).get_signal_by_name(signal)
    return {int(k): str(v) for k, v in (sig.choices or {}).items()}


def result_name(code: int) -> str:
    return choices("Ack", "result").get(int(code), f"result {code}")


def result_words(code: int) -> str:
    name = result_name(code)
    return RESULT_TEXT.get(name, name.replace("_", " "))


def state_name(code: int) -> str:
    return choices("Heartbeat", "state").get(int(code), f"state {code}")


def error_names(bits: int) -> list[str]:
    return [name for bit, name in ERROR_BITS.items() if bits & (1 << bit)] + \
        [f"bit{b}" for b in range(16) if bits & (1 << b) and b not in ERROR_BITS]


def type_name(msg_type: int) -> str:
    try:
        return database().get_message_by_frame_id(msg_type << 4).name
    except KeyError:
        return f"type 0x{msg_type:02x}"
