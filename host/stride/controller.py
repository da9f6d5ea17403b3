"""Python binding of the whole control tick (firmware/core/stride_controller, via
firmware/bindings/bind_controller.c): the board's pipeline (gait, inverse dynamics, balance
and comfort control, compliance compensation) run tick by tick with no link and no bus, for
host tests and offline tools. Commands and parameters are the controller's own calls;
`row()` returns the tick's observables by name."""

from __future__ import annotations

import ctypes as C

import numpy as np

from .core import CoreModel
from .link import params as link_params

_F = C.POINTER(C.c_float)
FIELDS = ("state", "mode", "support", "phase", "steps", "errors", "nviol", "worst",
          "bx", "by", "bz", "zmp_err_x", "zmp_err_y", "pelvis_x", "pelvis_y", "torso_roll", "torso_pitch",
          "len_scale", "dz", "width_scale", "last_sway", "gave_up", "steps_ended", "last_viol",
          "step_length", "foot_angle", "width", "pelvis_height",
          "com_x", "com_y", "com_z", "zmp_x", "zmp_y", "zmp_valid", "base_x", "base_y", "base_z",
          "worst_joint", "overload", "ik_solves", "sync_checks", "lean", "lean_now",
          "sway_scale", "com_share", "settle_err", "hold_start", "micro_scale")


class ControllerError(RuntimeError):
    pass


def _setup(L: C.CDLL) -> C.CDLL:
    if getattr(L, "_stride_ctl_ready", False):
        return L
    L.stride_bind_sizeof_controller.restype = C.c_size_t
    L.stride_bind_sizeof_params.restype = C.c_size_t
    L.stride_bind_ctl_init.argtypes = [C.c_void_p, C.c_void_p, C.c_void_p]
    L.stride_bind_ctl_set_param.argtypes = [C.c_void_p, C.c_void_p, C.c_int, C.c_float]
    L.stride_bind_ctl_torque.argtypes = [C.c_void_p, C.c_int]
    L.stride_bind_ctl_posture.argtypes = [C.c_void_p, C.c_int]
    L.stride_bind_ctl_stop.argtypes = [C.c_void_p]
    L.stride_bind_ctl_footprint.argtypes = [C.c_void_p, C.c_int, C.c_float, C.c_float, C.c_float, C.c_uint32]
    L.stride_bind_ctl_walk_to.argtypes = [C.c_void_p, C.c_float, C.c_float, C.c_float]
    L.stride_bind_ctl_load.argtypes = [C.c_void_p, C.c_int, C.c_int, C.c_int, C.c_float, _F]
    L.stride_bind_ctl_force.argtypes = [C.c_void_p, C.c_int, C.c_int, C.c_int, _F, _F]
    L.stride_bind_ctl_tick.argtypes = [C.c_void_p, C.c_void_p]
    L.stride_bind_ctl_row_width.argtypes = [C.c_void_p]
    L.stride_bind_ctl_row.argtypes = [C.c_void_p, _F]
    L._stride_ctl_ready = True
    return L


class Controller:
    """One stride_controller on a CoreModel, booted (bus ready) with default parameters."""

    def __init__(self, model: CoreModel):
        self.model = model
        self.lib = _setup(model.lib)
        self._c = C.create_string_buffer(self.lib.stride_bind_sizeof_controller())
        self._p = C.create_string_buffer(self.lib.stride_bind_sizeof_params())
        self.lib.stride_bind_ctl_init(self._c, self._p, model.ptr)
        self.n = model.n_joints
        self._row = np.zeros(self.lib.stride_bind_ctl_row_width(model.ptr), dtype=np.float32)
        self._index = {p.name: i for i, p in enumerate(link_params.table())}

    def _check(self, what: str, r: int) -> None:
        if r != 0:
            raise ControllerError(f"{what}: refused (code {r})")

    def set_param(self, name: str, value: float) -> None:
        if name not in self._index:
            raise KeyError(f"unknown parameter '{name}'")
        self._check(f"{name} = {value}", self.lib.stride_bind_ctl_set_param(self._c, self._p, self._index[name], value))

    def torque(self, on: bool = True) -> None:
        self._check("torque", self.lib.stride_bind_ctl_torque(self._c, int(on)))

    def stand(self) -> None:
        self._check("stand", self.lib.stride_bind_ctl_posture(self._c, 1))

    def stop(self) -> None:
        self.lib.stride_bind_ctl_stop(self._c)

    def footprint(self, foot: int, x: float, y: float, yaw: float = 0.0, seq: int = 0) -> None:
        self._check("footprint", self.lib.stride_bind_ctl_footprint(self._c, foot, x, y, yaw, seq))

    def walk_to(self, x: float, y: float, yaw: float = 0.0) -> None:
        self._check("walk-to", self.lib.stride_bind_ctl_walk_to(self._c, x, y, yaw))

    def load(self, slot: int, body: int, mass: float, offset=(0.0, 0.0, 0.0), attach: bool = True) -> None:
        off = np.asarray(offset, dtype=np.float32)
        self._check("load", self.lib.stride_bind_ctl_load(self._c, slot, int(attach), body, mass, off.ctypes.data_as(_F)))

    def force(self, slot: int, body: int, force, point=(0.0, 0.0, 0.0), set: bool = True) -> None:
        f = np.asarray(force, dtype=np.float32)
        p = np.asarray(point, dtype=np.float32)
        self._check("force", self.lib.stride_bind_ctl_force(self._c, slot, int(set), body, f.ctypes.data_as(_F),
                                                            p.ctypes.data_as(_F)))

    def tick(self, n: int = 1) -> None:
        for _ in range(n):
            self.lib.stride_bind_ctl_tick(self._c, self._p)

    def row(self) -> dict:
        self.lib.stride_bind_ctl_row(self._c, self._row.ctypes.data_as(_F))
        d = {k: float(v) for k, v in zip(FIELDS, self._row)}
        k = len(FIELDS)
        d["q_target"] = self._row[k:k + self.n].astype(float)
        d["tau"] = self._row[k + self.n:k + 2 * self.n].astype(float)
        d["tau_static"] = self._row[k + 2 * self.n:k + 3 * self.n].astype(float)
        d["avail_pos"] = self._row[k + 3 * self.n:k + 4 * self.n].astype(float)
        d["avail_neg"] = self._row[k + 4 * self.n:k + 5 * self.n].astype(float)
        return d
