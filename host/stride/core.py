"""Python binding of firmware/core (ctypes over libstride.so): the very C code the board
runs, for host tools and tests. Poses are (R 3x3, p 3) numpy pairs in SI units."""

from __future__ import annotations

import ctypes as C
from pathlib import Path

import numpy as np

from .model.errors import ModelError
from .native import lib

_F = C.POINTER(C.c_float)
IK_STATUS = {0: "ok", 1: "unreachable", 2: "limits", 3: "no_convergence", 4: "bad_input"}


def _setup(L: C.CDLL) -> C.CDLL:
    if getattr(L, "_stride_kin_ready", False):
        return L
    L.stride_bind_sizeof_model.restype = C.c_size_t
    L.stride_bind_sizeof_kin.restype = C.c_size_t
    L.stride_bind_model_load.argtypes = [C.c_void_p, C.c_char_p, C.c_size_t, C.POINTER(C.c_int)]
    L.stride_bind_model_status_str.restype = C.c_char_p
    L.stride_bind_ik_status_str.restype = C.c_char_p
    L.stride_bind_model_n_joints.argtypes = [C.c_void_p]
    L.stride_bind_model_total_mass.argtypes = [C.c_void_p]
    L.stride_bind_model_total_mass.restype = C.c_float
    L.stride_bind_fk.argtypes = [C.c_void_p, _F, _F, _F, _F, _F]
    L.stride_bind_leg_fk.argtypes = [C.c_void_p, C.c_int, _F, _F]
    L.stride_bind_leg_ik.argtypes = [C.c_void_p, C.c_int, _F, _F]
    L.stride_bind_model_roles.argtypes = [C.c_void_p] + [C.POINTER(C.c_int)] * 4
    L._stride_kin_ready = True
    return L


def f32(a) -> C.Array:
    arr = np.ascontiguousarray(a, dtype=np.float32)
    return arr, arr.ctypes.data_as(_F)


def pose_to12(R: np.ndarray, p: np.ndarray) -> np.ndarray:
    return np.concatenate([np.asarray(R, dtype=np.float64).reshape(-1), np.asarray(p, dtype=np.float64)])


def pose_from12(f: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    f = np.asarray(f, dtype=np.float64)
    return f[:9].reshape(3, 3), f[9:12].copy()


class CoreModel:
    """A compiled model loaded by the firmware's own loader (stride_model_load)."""

    def __init__(self, blob: bytes):
        self.lib = _setup(lib())
        self._buf = C.create_string_buffer(self.lib.stride_bind_sizeof_model())
        elem = C.c_int(-1)
        status = self.lib.stride_bind_model_load(self._buf, blob, len(blob), C.byref(elem))
        if status != 0:
            msg = self.lib.stride_bind_model_status_str(status).decode()
            where = f" (element {elem.value})" if elem.value >= 0 else ""
            err = ModelError(f"firmware model loader: {msg}{where}")
            err.status, err.element = status, elem.value
            raise err
        self.blob = blob
        self.n_joints = self.lib.stride_bind_model_n_joints(self._buf)
        self.n_bodies = self.n_joints + 1
        leg, waist, arm, torso = (C.c_int * 12)(), (C.c_int * 3)(), (C.c_int * 8)(), C.c_int()
        self.lib.stride_bind_model_roles(self._buf, leg, waist, arm, C.byref(torso))
        self.legs = [list(leg[0:6]), list(leg[6:12])]
        self.waist = list(waist)
        self.arms = [[a for a in arm[0:4] if a >= 0], [a for a in arm[4:8] if a >= 0]]
        self.torso_body = torso.value

    @classmethod
    def from_file(cls, path: str | Path) -> "CoreModel":
        return cls(Path(path).read_bytes())

    @property
    def ptr(self) -> C.c_void_p:
        return C.cast(self._buf, C.c_void_p)

    @property
    def total_mass(self) -> float:
        return float(self.lib.stride_bind_model_total_mass(self._buf))

    def fk(self, base_R: np.ndarray, base_p: np.ndarray, q: np.ndarray):
        """World poses of every body, the centre of mass and both sole frames."""
        base, bp = f32(pose_to12(base_R, base_p))
        qa, qp = f32(q)
        if qa.shape != (self.n_joints,):
            raise ValueError(f"q has {qa.size} entries, the model has {self.n_joints} joints")
        bodies, bo = f32(np.zeros(12 * self.n_bodies))
        com, co = f32(np.zeros(3))
        soles, so = f32(np.zeros(24))
        self.lib.stride_bind_fk(self._buf, bp, qp, bo, co, so)
        return ([pose_from12(bodies[12 * i:12 * i + 12]) for i in range(self.n_bodies)],
                com.astype(np.float64), [pose_from12(soles[0:12]), pose_from12(soles[12:24])])

    def leg_fk(self, side: int, q6: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        qa, qp = f32(q6)
        out, op = f32(np.zeros(12))
        self.lib.stride_bind_leg_fk(self._buf, side, qp, op)
        return pose_from12(out)

    def leg_ik(self, side: int, R: np.ndarray, p: np.ndarray) -> tuple[str, np.ndarray | None]:
        """('ok', q6) or (reason, None); the reason is one of IK_STATUS's values."""
        t, tp = f32(pose_to12(R, p))
        q, qp = f32(np.zeros(6))
        status = self.lib.stride_bind_leg_ik(self._buf, side, tp, qp)
        return IK_STATUS.get(status, "unknown"), (q.astype(np.float64) if status == 0 else None)
