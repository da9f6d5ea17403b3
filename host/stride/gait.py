"""Python binding of the firmware's gait generator (firmware/core/stride_gait.c and its
footprint queue and path planner), over libstride.so: the very code the board runs.

`Gait(core_model)` holds one generator; `params` is the control-parameter vector (names
and ranges from the C table); `run()` advances ticks and returns one `Tick` row array."""

from __future__ import annotations

import ctypes as C
from dataclasses import dataclass

import numpy as np

from .core import CoreModel, f32

FOOT = {"left": 0, "right": 1, "auto": 2}
FOOT_NAME = {0: "left", 1: "right", 2: "auto", -1: "none"}
MODES = ("rest", "standing_up", "standing", "walking", "sitting_down")
EVENT_KINDS = ("step_done", "rejected", "cancelled", "plan_done", "plan_failed", "stood_up", "at_rest", "ik_hold")
SEQ_INTERNAL = 0xFFFFFFFF
_F = C.POINTER(C.c_float)


def _setup(L: C.CDLL) -> C.CDLL:
    if getattr(L, "_stride_gait_ready", False):
        return L
    L.stride_bind_sizeof_gait.restype = C.c_size_t
    for name in ("stride_bind_gait_param_name", "stride_bind_gait_param_unit", "stride_bind_gait_param_help",
                 "stride_bind_fp_status_name", "stride_bind_fp_status_str", "stride_bind_primitive_name"):
        getattr(L, name).restype = C.c_char_p
        getattr(L, name).argtypes = [C.c_int]
    L.stride_bind_gait_param_range.argtypes = [C.c_void_p, C.c_int, _F, _F]
    L.stride_bind_gait_params_default.argtypes = [C.c_void_p, _F]
    L.stride_bind_gait_init.argtypes = [C.c_void_p, C.c_void_p, _F, _F, C.c_int]
    L.stride_bind_gait_stand_up.argtypes = [C.c_void_p, C.c_void_p, _F]
    L.stride_bind_gait_sit_down.argtypes = [C.c_void_p, C.c_void_p]
    L.stride_bind_gait_push.argtypes = [C.c_void_p, C.c_void_p, _F, C.c_uint, C.c_int, _F]
    L.stride_bind_gait_walk_to.argtypes = [C.c_void_p, C.c_void_p, _F, _F, C.c_uint]
    L.stride_bind_gait_follow_path.argtypes = [C.c_void_p, C.c_void_p, _F, _F, C.c_int, C.c_uint]
    L.stride_bind_gait_walk_velocity.argtypes = [C.c_void_p, C.c_void_p, _F, _F, C.c_uint]
    for name in ("stride_bind_gait_stop", "stride_bind_gait_idle", "stride_bind_gait_mode", "stride_bind_gait_queue_count"):
        getattr(L, name).argtypes = [C.c_void_p]
    L.stride_bind_gait_row_width.argtypes = [C.c_void_p]
    L.stride_bind_model_control_rate.argtypes = [C.c_void_p]
    L.stride_bind_model_control_rate.restype = C.c_float
    L.stride_bind_gait_run.argtypes = [C.c_void_p, C.c_void_p, _F, C.c_int, C.c_int, _F]
    L.stride_bind_gait_pop_event.argtypes = [C.c_void_p, C.POINTER(C.c_longlong), _F]
    L.stride_bind_gait_feet.argtypes = [C.c_void_p, _F]
    L._stride_gait_ready = True
    return L


@dataclass
class ParamInfo:
    index: int
    name: str
    unit: str
    kind: str     # micro, meta, timing, style
    help: str
    lo: float
    hi: float


@dataclass
class Event:
    kind: str
    status: str
    primitive: str
    foot: str
    seq: int
    step_index: int
    tick: int
    requested: tuple[float, float, float]
    achieved: tuple[float, float, float]


class Ticks:
    """Rows from Gait.run(): column groups as attributes (numpy views)."""

    def __init__(self, rows: np.ndarray, n_joints: int, rate: float):
        self.rows = rows
        n = n_joints
        self.q = rows[:, :n]
        self.base = rows[:, n:n + 12]
        self.sole_left = rows[:, n + 12:n + 24]
        self.sole_right = rows[:, n + 24:n + 36]
        t = rows[:, n + 36:]
        self.support = t[:, 0].astype(int)
        self.mode = t[:, 1].astype(int)
        self.primitive = t[:, 2].astype(int)
        self.swing = t[:, 3].astype(int)
        self.phase = t[:, 4]
        self.zmp = t[:, 5:7]
        self.step_index = t[:, 7].astype(int)
        self.micro_scale = t[:, 8]
        self.tick = t[:, 9].astype(np.int64)
        self.t = (self.tick - 1) / rate  # tick 1 is t = 0

    def __len__(self) -> int:
        return self.rows.shape[0]


class Gait:
    """One gait generator on a loaded model (CoreModel)."""

    def __init__(self, model: CoreModel, origin: tuple[float, float, float] = (0.0, 0.0, 0.0), standing: bool = True):
        self.model = model
        self.lib = _setup(model.lib)
        self._buf = C.create_string_buffer(self.lib.stride_bind_sizeof_gait())
        self.count = self.lib.stride_bind_gait_param_count()
        self.info = self._param_info()
        self.params = self.default_params()
        self.rate = self._rate()
        self._pending: list[Event] = []
        o, op = f32(origin)
        pa, pp = f32(self.params)
        self.lib.stride_bind_gait_init(model.ptr, self.ptr, pp, op, int(standing))

    @property
    def ptr(self) -> C.c_void_p:
        return C.cast(self._buf, C.c_void_p)

    def _param_info(self) -> list[ParamInfo]:
        kinds = ("micro", "meta", "timing", "style")
        out = []
        for i in range(self.count):
            lo, hi = C.c_float(), C.c_float()
            self.lib.stride_bind_gait_param_range(self.model.ptr, i, C.byref(lo), C.byref(hi))
            out.append(ParamInfo(i, self.lib.stride_bind_gait_param_name(i).decode(),
                                 self.lib.stride_bind_gait_param_unit(i).decode(),
                                 kinds[self.lib.stride_bind_gait_param_kind(i)],
                                 self.lib.stride_bind_gait_param_help(i).decode(), float(lo.value), float(hi.value)))
        return out

    def _rate(self) -> float:
        return float(self.lib.stride_bind_model_control_rate(self.model.ptr))

    def default_params(self) -> np.ndarray:
        v, vp = f32(np.zeros(self.count))
        self.lib.stride_bind_gait_params_default(self.model.ptr, vp)
        return v.astype(np.float64)

    def param_index(self, name: str) -> int:
        for p in self.info:
            if p.name == name:
                return p.index
        raise KeyError(f"unknown gait parameter '{name}' (known: {', '.join(p.name for p in self.info)})")

    def set_param(self, name: str, value: float) -> None:
        p = self.info[self.param_index(name)]
        if not np.isfinite(value) or value < p.lo or value > p.hi:
            raise ValueError(f"gait parameter {name} = {value} outside [{p.lo:g}, {p.hi:g}] {p.unit}")
        self.params[p.index] = value

    def _pp(self):
        return f32(self.params)

    def stand_up(self) -> bool:
        pa, pp = self._pp()
        return bool(self.lib.stride_bind_gait_stand_up(self.model.ptr, self.ptr, pp))

    def sit_down(self) -> bool:
        return bool(self.lib.stride_bind_gait_sit_down(self.model.ptr, self.ptr))

    def push(self, x: float, y: float, yaw: float, foot: str | int = "auto", seq: int = 0,
             duration: float = 0.0, clearance: float = 0.0) -> str:
        """Queue a footprint; returns 'ok' or the reason name."""
        f = FOOT[foot] if isinstance(foot, str) else int(foot)
        pa, pp = self._pp()
        d, dp = f32([x, y, yaw, duration, clearance])
        st = self.lib.stride_bind_gait_push(self.model.ptr, self.ptr, pp, seq, f, dp)
        return status_name(self.lib, st)

    def walk_to(self, x: float, y: float, yaw: float, seq_base: int = 0) -> str:
        pa, pp = self._pp()
        g, gp = f32([x, y, yaw])
        return status_name(self.lib, self.lib.stride_bind_gait_walk_to(self.model.ptr, self.ptr, pp, gp, seq_base))

    def follow_path(self, points: np.ndarray, seq_base: int = 0) -> str:
        pts = np.asarray(points, dtype=np.float64).reshape(-1, 2)
        pa, pp = self._pp()
        a, ap = f32(pts.reshape(-1))
        return status_name(self.lib, self.lib.stride_bind_gait_follow_path(self.model.ptr, self.ptr, pp, ap, len(pts), seq_base))

    def walk_velocity(self, vx: float, vy: float, wz: float, seq_base: int = 0) -> str:
        pa, pp = self._pp()
        v, vp = f32([vx, vy, wz])
        return status_name(self.lib, self.lib.stride_bind_gait_walk_velocity(self.model.ptr, self.ptr, pp, vp, seq_base))

    def stop(self) -> None:
        self.lib.stride_bind_gait_stop(self.ptr)

    @property
    def idle(self) -> bool:
        return bool(self.lib.stride_bind_gait_idle(self.ptr))

    @property
    def mode(self) -> str:
        return MODES[self.lib.stride_bind_gait_mode(self.ptr)]

    @property
    def queued(self) -> int:
        return int(self.lib.stride_bind_gait_queue_count(self.ptr))

    def feet(self) -> np.ndarray:
        """4 x 3: left now, right now, left planned, right planned (x, y, yaw)."""
        f, fp = f32(np.zeros(12))
        self.lib.stride_bind_gait_feet(self.ptr, fp)
        return f.reshape(4, 3).astype(np.float64)

    def run(self, n: int, until_idle: int = 0, chunk: int = 16) -> Ticks:
        """Advance up to n ticks (stop after `until_idle` idle ticks in a row when > 0).
        Events are drained every `chunk` ticks (fewer than the C event FIFO's depth can
        arrive in that time) and kept for events()."""
        w = self.lib.stride_bind_gait_row_width(self.model.ptr)
        rows, rp = f32(np.zeros(n * w))
        pa, pp = self._pp()
        done = 0
        while done < n:
            k = min(chunk, n - done)
            ptr = C.cast(C.addressof(rp.contents) + 4 * done * w, _F)
            got = self.lib.stride_bind_gait_run(self.model.ptr, self.ptr, pp, k, until_idle, ptr)
            self._pending.extend(self._drain())
            done += got
            if got < k:  # idle for `until_idle` ticks in a row (counted within one chunk)
                break
        return Ticks(rows.reshape(n, w)[:done].astype(np.float64), self.model.n_joints, self.rate)

    def events(self) -> list[Event]:
        out, self._pending = self._pending + self._drain(), []
        return out

    def _drain(self) -> list[Event]:
        out = []
        iv = (C.c_longlong * 7)()
        fv, fp = f32(np.zeros(6))
        while self.lib.stride_bind_gait_pop_event(self.ptr, iv, fp):
            out.append(Event(EVENT_KINDS[iv[0]], status_name(self.lib, iv[1]),
                             self.lib.stride_bind_primitive_name(iv[2]).decode(), FOOT_NAME.get(iv[3], "none"),
                             int(iv[4]), int(iv[5]), int(iv[6]),
                             (float(fv[0]), float(fv[1]), float(fv[2])), (float(fv[3]), float(fv[4]), float(fv[5]))))
        return out


def status_name(lib: C.CDLL, st: int) -> str:
    _setup(lib)
    return lib.stride_bind_fp_status_name(st).decode()


def status_text(lib: C.CDLL, name: str) -> str:
    _setup(lib)
    for i in range(16):
        if lib.stride_bind_fp_status_name(i).decode() == name:
            return lib.stride_bind_fp_status_str(i).decode()
    return name


def primitive_name(lib: C.CDLL, p: int) -> str:
    _setup(lib)
    return lib.stride_bind_primitive_name(p).decode()
