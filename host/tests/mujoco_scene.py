"""MuJoCo scene for the dynamics tests: the robot's own URDF (MjSpec.from_file), a free
joint on the root link, a floor plane at z = 0, one box sole per foot from the YAML's sole
rectangles (the URDF's own collision geometry switched off, so only the soles touch), and a
position servo per joint holding a target pose. Also the total contact wrench and centre of
pressure from mj_contactForce."""

from __future__ import annotations

from pathlib import Path

import mujoco
import numpy as np

SOLE_THICKNESS = 0.01


def rpy_quat(r: float, p: float, y: float) -> np.ndarray:
    q = np.zeros(4)
    mat = np.zeros(9)
    from stride.model.urdf import rpy_matrix
    mat[:] = rpy_matrix(r, p, y).reshape(-1)
    mujoco.mju_mat2Quat(q, mat)
    return q


def build_scene(urdf: Path, robot, kp: float = 40.0, kv: float = 2.0, timestep: float = 0.001):
    spec = mujoco.MjSpec.from_file(str(urdf))
    spec.option.timestep = timestep
    # servo damping on light links is stiff: integrate it implicitly
    spec.option.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    for g in spec.geoms:  # URDF collision geometry: visual only here
        g.contype = 0
        g.conaffinity = 0
    root = spec.worldbody.first_body()
    root.add_freejoint()
    spec.worldbody.add_geom(name="floor", type=mujoco.mjtGeom.mjGEOM_PLANE, size=[5, 5, 0.1],
                            contype=1, conaffinity=1)
    for side, leg in (("left", robot.legs["left"]), ("right", robot.legs["right"])):
        foot = robot.joints[leg[5]].body.name
        sole = robot.soles[side]
        from stride.model.urdf import rpy_matrix
        R = rpy_matrix(*sole.rpy)
        # bottom face on the sole plane: the box centre sits half a thickness above it
        centre = sole.center + R @ np.array([0.0, 0.0, SOLE_THICKNESS / 2])
        body = spec.body(foot)
        body.add_geom(name=f"sole_{side}", type=mujoco.mjtGeom.mjGEOM_BOX,
                      size=[sole.length / 2, sole.width / 2, SOLE_THICKNESS / 2], pos=centre,
                      quat=rpy_quat(*sole.rpy), contype=1, conaffinity=1, mass=0.0, density=0.0)
    for j in robot.joints:
        a = spec.add_actuator(name=f"servo_{j.name}", target=j.name, trntype=mujoco.mjtTrn.mjTRN_JOINT)
        a.set_to_position(kp=kp, kv=kv)
    model = spec.compile()
    return model


class Scene:
    def __init__(self, urdf: Path, robot, **kw):
        self.robot = robot
        self.model = build_scene(urdf, robot, **kw)
        self.data = mujoco.MjData(self.model)
        m = self.model
        self.qadr = np.array([m.joint(j.name).qposadr[0] for j in robot.joints])
        self.vadr = np.array([m.joint(j.name).dofadr[0] for j in robot.joints])
        self.act = np.array([m.actuator(f"servo_{j.name}").id for j in robot.joints])
        self.floor = m.geom("floor").id

    def set_pose(self, R: np.ndarray, p: np.ndarray, q: np.ndarray) -> None:
        d = self.data
        d.qpos[:3] = p
        quat = np.zeros(4)
        mujoco.mju_mat2Quat(quat, np.asarray(R, dtype=np.float64).reshape(-1))
        d.qpos[3:7] = quat
        d.qpos[self.qadr] = q
        d.qvel[:] = 0.0
        d.ctrl[self.act] = q
        mujoco.mj_forward(self.model, d)

    def state(self):
        """(R, p, q, qd, qdd, omega, v, alpha, a) of the current state, world axes (call
        mj_forward first so qacc belongs to this state)."""
        d = self.data
        R = np.zeros(9)
        mujoco.mju_quat2Mat(R, d.qpos[3:7])
        R = R.reshape(3, 3)
        w = R @ d.qvel[3:6]
        dw = R @ d.qacc[3:6]
        return (R, d.qpos[:3].copy(), d.qpos[self.qadr].copy(), d.qvel[self.vadr].copy(), d.qacc[self.vadr].copy(),
                w, d.qvel[:3].copy(), dw, d.qacc[:3].copy())

    def contact_wrench(self) -> tuple[np.ndarray, int]:
        """Total wrench the floor applies to the robot (f, n about the world origin) and the
        number of contacts."""
        m, d = self.model, self.data
        total = np.zeros(6)
        f6 = np.zeros(6)
        for i in range(d.ncon):
            c = d.contact[i]
            if self.floor not in (c.geom1, c.geom2):
                continue
            mujoco.mj_contactForce(m, d, i, f6)
            frame = c.frame.reshape(3, 3)           # rows: normal (geom1 -> geom2), tangents
            f = frame.T @ f6[:3]
            tq = frame.T @ f6[3:]
            sign = 1.0 if c.geom1 == self.floor else -1.0  # the force on geom2 acts along +normal
            total[:3] += sign * f
            total[3:] += sign * (np.cross(c.pos, f) + tq)
        return total, d.ncon

    def contact_points(self) -> list[tuple[np.ndarray, float]]:
        """Each floor contact's position and the normal force the floor pushes with there."""
        m, d = self.model, self.data
        f6 = np.zeros(6)
        out = []
        for i in range(d.ncon):
            c = d.contact[i]
            if self.floor not in (c.geom1, c.geom2):
                continue
            mujoco.mj_contactForce(m, d, i, f6)
            out.append((c.pos.copy(), float(abs(f6[0]))))
        return out

    @staticmethod
    def cop(wrench: np.ndarray, h: float) -> np.ndarray:
        f, n = wrench[:3], wrench[3:]
        return np.array([(h * f[0] - n[1]) / f[2], (h * f[1] + n[0]) / f[2]])
