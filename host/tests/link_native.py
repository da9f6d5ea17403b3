"""ctypes access to the firmware's link endpoint (libstride.so, bind_link.c) for tests."""

from __future__ import annotations

import ctypes as C

from stride.native import lib

CMD_KINDS = ["none", "estop", "stop", "torque", "clear_errors", "posture", "footprint", "walk_to",
             "walk_velocity", "path", "load", "force"]


def _setup(L: C.CDLL) -> C.CDLL:
    if getattr(L, "_link_ready", False):
        return L
    L.stride_bind_link_size.restype = C.c_size_t
    L.stride_bind_params_size.restype = C.c_size_t
    L.stride_bind_link_init.argtypes = [C.c_void_p, C.c_void_p, C.c_int, C.c_int, C.c_int]
    L.stride_bind_link_rx.argtypes = [C.c_void_p, C.c_int, C.c_char_p, C.c_int, C.c_uint32]
    L.stride_bind_link_rx_bytes.argtypes = [C.c_void_p, C.c_char_p, C.c_int, C.c_uint32]
    L.stride_bind_link_pop.argtypes = [C.c_void_p, C.POINTER(C.c_int), C.POINTER(C.c_int), C.POINTER(C.c_int),
                                       C.POINTER(C.c_float)]
    L.stride_bind_link_ack.argtypes = [C.c_void_p, C.c_int, C.c_int, C.c_int, C.c_int]
    L.stride_bind_link_tx.argtypes = [C.c_void_p, C.POINTER(C.c_int), C.c_char_p]
    L.stride_bind_link_tx_serial.argtypes = [C.c_void_p, C.c_char_p, C.c_int]
    L.stride_bind_link_send.argtypes = [C.c_void_p, C.c_int, C.POINTER(C.c_float), C.c_uint32]
    L.stride_bind_link_host_lost.argtypes = [C.c_void_p, C.c_uint32]
    L.stride_bind_param_info.argtypes = [C.c_int, C.POINTER(C.c_int), C.POINTER(C.c_char_p), C.POINTER(C.c_char_p),
                                         C.POINTER(C.c_float), C.POINTER(C.c_float), C.POINTER(C.c_float)]
    L.stride_bind_frame_encode.argtypes = [C.c_int, C.c_char_p, C.c_int, C.c_char_p]
    L._link_ready = True
    return L


class CLink:
    def __init__(self, node: int = 1, n_joints: int = 21, n_bodies: int = 22) -> None:
        self.L = _setup(lib())
        self._mem = C.create_string_buffer(self.L.stride_bind_link_size())
        self._params = C.create_string_buffer(self.L.stride_bind_params_size())
        self.ptr = C.cast(self._mem, C.c_void_p)
        self.L.stride_bind_link_init(self.ptr, C.cast(self._params, C.c_void_p), node, n_joints, n_bodies)

    def rx(self, can_id: int, data: bytes, now_ms: int = 0) -> None:
        self.L.stride_bind_link_rx(self.ptr, can_id, bytes(data), len(data), now_ms)

    def rx_bytes(self, data: bytes, now_ms: int = 0) -> None:
        self.L.stride_bind_link_rx_bytes(self.ptr, bytes(data), len(data), now_ms)

    def pop(self) -> tuple[str, int, int, list[float]] | None:
        kind, seq, mtype = C.c_int(), C.c_int(), C.c_int()
        out = (C.c_float * 80)()
        if not self.L.stride_bind_link_pop(self.ptr, C.byref(kind), C.byref(seq), C.byref(mtype), out):
            return None
        return CMD_KINDS[kind.value], seq.value, mtype.value, list(out)

    def ack(self, msg_type: int, seq: int, result: int, detail: int = 0) -> None:
        self.L.stride_bind_link_ack(self.ptr, msg_type, seq, result, detail)

    def tx(self) -> tuple[int, bytes] | None:
        cid = C.c_int()
        buf = C.create_string_buffer(8)
        n = self.L.stride_bind_link_tx(self.ptr, C.byref(cid), buf)
        return None if n < 0 else (cid.value, buf.raw[:n])

    def tx_all(self) -> list[tuple[int, bytes]]:
        out = []
        while (f := self.tx()) is not None:
            out.append(f)
        return out

    def tx_serial(self, max_bytes: int = 65536) -> bytes:
        buf = C.create_string_buffer(max_bytes)
        n = self.L.stride_bind_link_tx_serial(self.ptr, buf, max_bytes)
        return buf.raw[:n]

    def send(self, msg_type: int, values: list[float], now_ms: int = 0) -> int:
        arr = (C.c_float * 16)(*values)
        return self.L.stride_bind_link_send(self.ptr, msg_type, arr, now_ms)

    def host_lost(self, now_ms: int) -> bool:
        return bool(self.L.stride_bind_link_host_lost(self.ptr, now_ms))


def c_param_table() -> list[tuple]:
    L = _setup(lib())
    rows = []
    for i in range(L.stride_bind_param_count()):
        pid, name, unit = C.c_int(), C.c_char_p(), C.c_char_p()
        lo, hi, de = C.c_float(), C.c_float(), C.c_float()
        L.stride_bind_param_info(i, C.byref(pid), C.byref(name), C.byref(unit), C.byref(lo), C.byref(hi), C.byref(de))
        rows.append((pid.value, name.value.decode(), unit.value.decode(), lo.value, hi.value, de.value))
    return rows


def c_frame_encode(can_id: int, data: bytes) -> bytes:
    L = _setup(lib())
    out = C.create_string_buffer(32)
    n = L.stride_bind_frame_encode(can_id, bytes(data), len(data), out)
    return out.raw[:n]
