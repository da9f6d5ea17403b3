"""Python binding of the firmware's inverse dynamics (firmware/core/stride_dynamics.c and
friends, through libstride.so): one control tick's joint torques (dynamic and static), the
required ground wrench, weight shares, ZMP and balance vector; the load/force table; the
derivative estimators; the strength check. SI units, world axes (REP-103: x forward,
y left, z up)."""

from __future__ import annotations

import ctypes as C
from dataclasses import dataclass

import numpy as np

from .core import CoreModel, f32, pose_to12
from .native import lib as native_lib

_F = C.POINTER(C.c_float)
_I32 = C.POINTER(C.c_int32)
_U8 = C.POINTER(C.c_uint8)

SUPPORT = {"none": 0, "left": 1, "right": 2, "both": 3}
SUPPORT_NAMES = {v: k for k, v in SUPPORT.items()}
FORCE_FRAMES = {"world": 0, "body": 1}


class PayloadError(ValueError):
    """A load or force the firmware's table refused (message from the firmware)."""


def _setup(L: C.CDLL) -> C.CDLL:
    if getattr(L, "_stride_dyn_ready", False):
        return L
    L.stride_bind_sizeof_dyn.restype = C.c_size_t
    L.stride_bind_sizeof_payload.restype = C.c_size_t
    L.stride_bind_payload_clear.argtypes = [C.c_void_p]
    L.stride_bind_load_attach.argtypes = [C.c_void_p, C.c_void_p, C.c_int, C.c_float, _F, _F]
    L.stride_bind_load_attach_box.argtypes = [C.c_void_p, C.c_void_p, C.c_int, C.c_float, _F, _F]
    L.stride_bind_load_detach.argtypes = [C.c_void_p, C.c_int]
    L.stride_bind_force_apply.argtypes = [C.c_void_p, C.c_void_p, C.c_int, _F, _F, C.c_int]
    L.stride_bind_force_set.argtypes = [C.c_void_p, C.c_int, _F]
    L.stride_bind_force_remove.argtypes = [C.c_void_p, C.c_int]
    L.stride_bind_payload_error_str.restype = C.c_char_p
    L.stride_bind_base_from_stance.argtypes = [C.c_void_p, _F, _F, _F, _F, C.c_int, _F]
    L.stride_bind_dyn_tick.argtypes = [C.c_void_p, _F, _F, _F, _F, _F, C.c_int, _F, C.c_void_p, _F]
    L.stride_bind_deriv_series.argtypes = [C.c_int, C.c_int, _F, _F, _F, C.c_int, _F, _F, _F]
    L.stride_bind_deriv_gen_run.argtypes = [C.c_int, C.c_int, C.c_float, _F, _F, _F, _F, _F]
    L.stride_bind_deriv_meas_run.argtypes = [C.c_int, C.c_int, C.c_float, C.c_int, _F, _I32, _F, _F]
    L.stride_bind_strength_check.argtypes = [C.c_void_p, _F, _F, _F, _F, C.c_float, _U8, _F]
    L.stride_bind_strength_available.argtypes = [C.c_void_p, _F, _F, C.c_float, _F, _F]
    L.stride_bind_support_polygon.argtypes = [C.c_void_p, _F, _F, C.c_int, _F]
    L.stride_bind_support_shares.argtypes = [C.c_void_p, _F, _F, C.c_int, _F, _F]
    L._stride_dyn_ready = True
    return L


@dataclass
class BaseMotion:
    """Root motion, world axes: angular velocity, origin velocity, angular and (classical)
    origin acceleration, gravity not included."""
    omega: np.ndarray
    v: np.ndarray
    alpha: np.ndarray
    a: np.ndarray

    def to12(self) -> np.ndarray:
        return np.concatenate([self.omega, self.v, self.alpha, self.a]).astype(np.float64)

    @staticmethod
    def from12(f: np.ndarray) -> "BaseMotion":
        f = np.asarray(f, dtype=np.float64)
        return BaseMotion(f[0:3].copy(), f[3:6].copy(), f[6:9].copy(), f[9:12].copy())

    @staticmethod
    def zero() -> "BaseMotion":
        return BaseMotion(np.zeros(3), np.zeros(3), np.zeros(3), np.zeros(3))


@dataclass
class DynResult:
    tau: np.ndarray              # dynamic joint torque, N.m
    tau_static: np.ndarray       # same pose held still
    ground: np.ndarray           # required ground wrench (fx fy fz nx ny nz), moment about the world origin
    ground_static: np.ndarray
    foot: np.ndarray             # 2 x 6, each foot's share of the ground wrench
    share: np.ndarray            # weight share per foot
    com: np.ndarray              # whole-body centre of mass (loads included)
    floor_z: float
    zmp: np.ndarray              # x, y
    zmp_valid: bool
    zmp_margin: float            # > 0 inside the support polygon, < 0 outside (m)
    balance: np.ndarray          # balance vector b
    balance_foot: np.ndarray     # 2 x 3
    base: BaseMotion             # root motion used
    total_mass: float


class Payload:
    """The firmware's load / external-force table (stride_payload)."""

    def __init__(self, model: CoreModel):
        self.model = model
        self.lib = _setup(model.lib)
        self._buf = C.create_string_buffer(self.lib.stride_bind_sizeof_payload())
        self.lib.stride_bind_payload_clear(self._buf)

    @property
    def ptr(self) -> C.c_void_p:
        return C.cast(self._buf, C.c_void_p)

    def _check(self, r: int) -> int:
        if r < 0:
            raise PayloadError(self.lib.stride_bind_payload_error_str(r).decode())
        return r

    def attach(self, body: int, mass: float, pos, inertia=None) -> int:
        """A load on `body`: point mass at pos (body frame), or with inertia (Ixx Iyy Izz
        Ixy Ixz Iyz about its own centre, body axes). Returns the slot."""
        pa, pp = f32(pos)
        ip = None
        if inertia is not None:
            ia, ip = f32(inertia)
        return self._check(self.lib.stride_bind_load_attach(self._buf, self.model.ptr, body, mass, pp, ip))

    def attach_box(self, body: int, mass: float, pos, size) -> int:
        pa, pp = f32(pos)
        sa, sp = f32(size)
        return self._check(self.lib.stride_bind_load_attach_box(self._buf, self.model.ptr, body, mass, pp, sp))

    def detach(self, slot: int) -> None:
        self._check(self.lib.stride_bind_load_detach(self._buf, slot))

    def force(self, body: int, point, force, frame: str = "world") -> int:
        pa, pp = f32(point)
        fa, fp = f32(force)
        return self._check(self.lib.stride_bind_force_apply(self._buf, self.model.ptr, body, pp, fp,
                                                            FORCE_FRAMES[frame]))

    def set_force(self, slot: int, force) -> None:
        fa, fp = f32(force)
        self._check(self.lib.stride_bind_force_set(self._buf, slot, fp))

    def remove_force(self, slot: int) -> None:
        self._check(self.lib.stride_bind_force_remove(self._buf, slot))


class Dynamics:
    """Inverse dynamics of a loaded model (the same C code as the board's tick)."""

    def __init__(self, model: CoreModel):
        self.model = model
        self.lib = _setup(model.lib)
        self.n = model.n_joints
        self._fixed = int(self.lib.stride_bind_dyn_out_fixed())

    def base_from_stance(self, R, p, q, qd, qdd, side: int) -> BaseMotion:
        b, bp = f32(pose_to12(R, p))
        qa, qp = f32(q)
        va, vp = f32(qd)
        aa, ap = f32(qdd)
        out, op = f32(np.zeros(12))
        self.lib.stride_bind_base_from_stance(self.model.ptr, bp, qp, vp, ap, side, op)
        return BaseMotion.from12(out)

    def tick(self, R, p, q, qd=None, qdd=None, base: BaseMotion | None = None, support: str = "both",
             zmp_plan=None, payload: Payload | None = None) -> DynResult:
        """One tick at root pose (R, p) and joint state q, qd, qdd. base None: the root
        moves so that the stance foot stays fixed (left foot for 'both')."""
        n = self.n
        qa, qp = f32(q)
        if qa.shape != (n,):
            raise ValueError(f"q has {qa.size} entries, the model has {n} joints")
        va, vp = f32(np.zeros(n) if qd is None else qd)
        aa, ap = f32(np.zeros(n) if qdd is None else qdd)
        b, bp = f32(pose_to12(R, p))
        mp = None
        if base is not None:
            ma, mp = f32(base.to12())
        zp = None
        if zmp_plan is not None:
            za, zp = f32(np.asarray(zmp_plan, dtype=np.float64).reshape(6))
        out, op = f32(np.zeros(2 * n + self._fixed))
        self.lib.stride_bind_dyn_tick(self.model.ptr, bp, qp, vp, ap, mp, SUPPORT[support], zp,
                                      payload.ptr if payload is not None else None, op)
        o = out.astype(np.float64)
        x = o[2 * n:]
        return DynResult(o[:n].copy(), o[n:2 * n].copy(), x[0:6].copy(), x[6:12].copy(),
                         x[12:24].reshape(2, 6).copy(), x[24:26].copy(), x[26:29].copy(), float(x[29]),
                         x[30:32].copy(), bool(x[32] > 0.5), float(x[33]), x[34:37].copy(),
                         x[37:43].reshape(2, 3).copy(), BaseMotion.from12(x[43:55]), float(x[55]))

    def strength_check(self, q, qd, tau, scale: float = 1.0, tau_static=None) -> tuple[np.ndarray, np.ndarray]:
        """(violation 0/1 per joint, excess torque N.m per joint): tau against the strength at
        qd and, given tau_static, the pose held still against the strength at rest."""
        qa, qp = f32(q)
        va, vp = f32(qd)
        ta, tp = f32(tau)
        sa, sp = f32(tau_static) if tau_static is not None else (None, None)
        viol = (C.c_uint8 * self.n)()
        ex, ep = f32(np.zeros(self.n))
        self.lib.stride_bind_strength_check(self.model.ptr, qp, vp, tp, sp, scale, viol, ep)
        return np.array(viol[:], dtype=np.uint8), ex.astype(np.float64)

    def strength_available(self, q, qd, scale: float = 1.0) -> tuple[np.ndarray, np.ndarray]:
        qa, qp = f32(q)
        va, vp = f32(qd)
        pa, pp = f32(np.zeros(self.n))
        na, np_ = f32(np.zeros(self.n))
        self.lib.stride_bind_strength_available(self.model.ptr, qp, vp, scale, pp, np_)
        return pa.astype(np.float64), na.astype(np.float64)

    def support_polygon(self, R, p, q, support: str) -> np.ndarray:
        b, bp = f32(pose_to12(R, p))
        qa, qp = f32(q)
        xy, xp = f32(np.zeros(16))
        k = self.lib.stride_bind_support_polygon(self.model.ptr, bp, qp, SUPPORT[support], xp)
        return xy[:2 * k].reshape(k, 2).astype(np.float64)

    def support_shares(self, R, p, q, support: str, com) -> np.ndarray:
        b, bp = f32(pose_to12(R, p))
        qa, qp = f32(q)
        ca, cp = f32(com)
        sh, sp = f32(np.zeros(2))
        self.lib.stride_bind_support_shares(self.model.ptr, bp, qp, SUPPORT[support], cp, sp)
        return sh.astype(np.float64)


def derivatives_series(t: np.ndarray, q: np.ndarray, base12: np.ndarray, central: bool = False):
    """qd, qdd (T x n) and root motion (T x 12) of a recorded series by the firmware's
    3-point stencils (backward = causal, as on the board; central = offline)."""
    L = _setup(native_lib())
    T, n = q.shape
    if T < 3:
        raise ValueError("at least 3 samples are needed for the 3-point stencils")
    h = np.diff(np.asarray(t, dtype=np.float64))  # steps in double, then float32
    ha, hp = f32(h)
    # Derivatives ignore constant offsets: removing the first sample in double keeps the
    # float32 stencil from amplifying the rounding of large absolute positions.
    q = np.asarray(q, dtype=np.float64)
    qa, qp = f32(q - q[0])
    b = np.array(base12, dtype=np.float64)
    b[:, 9:12] -= b[0, 9:12]
    ba, bp = f32(b)
    qd, qdp = f32(np.zeros((T, n)))
    qdd, qddp = f32(np.zeros((T, n)))
    mo, mop = f32(np.zeros((T, 12)))
    L.stride_bind_deriv_series(n, T, hp, qp, bp, 1 if central else 0, qdp, qddp, mop)
    return qd.astype(np.float64), qdd.astype(np.float64), mo.astype(np.float64)


def derivatives_streaming(dt: float, q: np.ndarray, base12: np.ndarray):
    """The firmware's streaming backward estimator (stride_deriv_gen) run over a series."""
    L = _setup(native_lib())
    T, n = q.shape
    qa, qp = f32(q)
    ba, bp = f32(base12)
    qd, qdp = f32(np.zeros((T, n)))
    qdd, qddp = f32(np.zeros((T, n)))
    mo, mop = f32(np.zeros((T, 12)))
    L.stride_bind_deriv_gen_run(n, T, dt, qp, bp, qdp, qddp, mop)
    return qd.astype(np.float64), qdd.astype(np.float64), mo.astype(np.float64)


def derivatives_measured(dt: float, ticks: np.ndarray, rad_per_tick, window: int):
    """The firmware's encoder-tick estimator (stride_deriv_meas) over a series of ticks."""
    L = _setup(native_lib())
    T, n = ticks.shape
    ta = np.ascontiguousarray(ticks, dtype=np.int32)
    ra, rp = f32(rad_per_tick)
    qd, qdp = f32(np.zeros((T, n)))
    qdd, qddp = f32(np.zeros((T, n)))
    if L.stride_bind_deriv_meas_run(n, T, dt, window, rp, ta.ctypes.data_as(_I32), qdp, qddp) != 0:
        raise ValueError(f"bad estimator window {window} or dt {dt}")
    return qd.astype(np.float64), qdd.astype(np.float64)
