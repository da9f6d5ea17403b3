"""The MuJoCo world of a robot, built from the same URDF and robot.yaml the firmware's
model comes from (MuJoCo's URDF import through its model-editing API): a floor with
friction, box soles from the YAML's sole rectangles, a free-floating pelvis, one position
servo per joint whose torque limit falls with speed (the servo's torque-speed line),
armature, damping and friction of a geared servo; loads as real masses and external forces
on bodies. It also measures the ground truth the tests judge by: centre of pressure per
foot from contact forces, pelvis height, torso tilt, falls."""

from __future__ import annotations

import math
import re
from dataclasses import dataclass
from pathlib import Path

import mujoco
import numpy as np

from .. import servo_data
from ..model.spec import RobotDescription
from ..model.urdf import rpy_matrix

SOLE_THICKNESS = 0.004   # m: the rubber pad the sole rectangle stands for
GRAVITY = 9.81


@dataclass(frozen=True)
class ServoDynamics:
    """Per-joint servo behaviour in the physics (scaled from the XM430-W350 by stall torque);
    the position loop's stiffness is the joint's (JointInfo.stiffness, from its P gain)."""
    kv: float            # N.m.s/rad
    stall: float         # N.m at the supply voltage
    noload: float        # rad/s
    armature: float      # kg.m^2, reflected rotor inertia through the gear
    damping: float       # N.m.s/rad, viscous loss
    frictionloss: float  # N.m, gear friction


def servo_dynamics(model_name: str, voltage: float = 12.0) -> ServoDynamics:
    spec = servo_data.servo(model_name)
    s = voltage / spec.voltage
    stall = spec.stall_torque * s
    k = stall / 4.1   # relative to the XM430-W350
    # the motor's back-EMF makes torque fall with speed at any PWM (the torque-speed line),
    # which acts as viscous damping of stall torque over no-load speed
    return ServoDynamics(kv=stall / (spec.noload_speed * s), stall=stall,
                         noload=spec.noload_speed * s, armature=0.012 * k, damping=0.05 * k, frictionloss=0.03 * k)


def _as_index(idx: np.ndarray):
    """idx as a slice when it is a run of consecutive indices, else idx itself."""
    if len(idx) and np.array_equal(idx, np.arange(idx[0], idx[0] + len(idx))):
        return slice(int(idx[0]), int(idx[0]) + len(idx))
    return idx


@dataclass
class FootContact:
    force: np.ndarray      # total contact force on the foot, world axes (N)
    cop: np.ndarray | None # centre of pressure on the floor (x, y), None without contact
    in_contact: bool


# The physics step: the longest that divides the control period and is at most 2.5 ms (two
# steps a tick at 200 Hz). Replaying a recorded walk's servo targets open loop at 2.5 ms and
# at 1 ms, the pelvis stays within 0.6 mm, every joint within 0.1 degree and the foot
# forces within 1 % (docs/simulation.md, the figures and the check); 5 ms drifts three
# times that.
MAX_TIMESTEP = 0.0025


def physics_timestep(period: float) -> float:
    """The physics step for a control period (s): period / n, n the fewest steps of at most
    MAX_TIMESTEP (so a tick is a whole number of steps)."""
    return period / math.ceil(period / MAX_TIMESTEP - 1e-9)


class SimWorld:
    def __init__(self, robot: RobotDescription, *, timestep: float | None = None, friction: float = 0.9,
                 extra_bodies: list[dict] | None = None):
        self.robot = robot
        if timestep is None:
            timestep = physics_timestep(1.0 / robot.gait["control_rate_hz"])
        urdf_path = robot.path / robot.raw["urdf"]
        text = urdf_path.read_text()
        # keep visual geometry for rendering; merge fixed links as the firmware does
        text = re.sub(r"(<robot[^>]*>)", r'\1<mujoco><compiler discardvisual="false" fusestatic="true" '
                      r'balanceinertia="false"/></mujoco>', text, count=1)
        spec = mujoco.MjSpec.from_string(text)
        spec.option.timestep = timestep
        spec.option.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
        spec.option.cone = mujoco.mjtCone.mjCONE_ELLIPTIC
        spec.option.noslip_iterations = 0
        self.voltage = float(robot.raw.get("strength", {}).get("voltage", 12.0))
        for g in spec.geoms:
            g.contype = 0
            g.conaffinity = 0
            g.group = 1
            g.rgba = [0.75, 0.75, 0.78, 1.0]
        root = spec.worldbody.first_body()
        root.add_freejoint(name="root")
        floor = spec.worldbody.add_geom(name="floor", type=mujoco.mjtGeom.mjGEOM_PLANE, size=[0, 0, 0.05],
                                        friction=[friction, 0.005, 0.0001], rgba=[0.35, 0.4, 0.45, 1])
        floor.contype = 1
        floor.conaffinity = 1
        spec.worldbody.add_light(pos=[0, 0, 3], dir=[0, 0, -1])
        self.sole_geoms: list[str] = []
        for side, leg in (("left", robot.legs["left"]), ("right", robot.legs["right"])):
            foot_link = robot.bodies[leg[5] + 1].name
            sole = robot.soles[side]
            R = rpy_matrix(*sole.rpy)
            center = sole.center + R @ np.array([0.0, 0.0, -SOLE_THICKNESS / 2])
            body = spec.body(foot_link)
            quat = np.zeros(4)
            mujoco.mju_mat2Quat(quat, R.reshape(-1))
            name = f"sole_{side}"
            g = body.add_geom(name=name, type=mujoco.mjtGeom.mjGEOM_BOX,
                              size=[sole.length / 2, sole.width / 2, SOLE_THICKNESS / 2],
                              pos=center.tolist(), quat=quat.tolist(), friction=[friction, 0.005, 0.0001],
                              rgba=[0.15, 0.15, 0.15, 1], condim=4)
            g.contype = 1
            g.conaffinity = 1
            g.group = 0
            self.sole_geoms.append(name)
        self.servo: list[ServoDynamics] = []
        for j in robot.joints:
            sd = servo_dynamics(j.servo.model, self.voltage)
            self.servo.append(sd)
            jt = spec.joint(j.name)
            jt.armature = sd.armature
            jt.damping = [sd.damping, 0.0, 0.0]
            jt.frictionloss = sd.frictionloss
            act = spec.add_actuator(name=f"servo_{j.name}", target=j.name, trntype=mujoco.mjtTrn.mjTRN_JOINT)
            # the position loop at the model's Position P Gain, which the firmware writes at
            # boot (stride_dxl, B_P_GAIN): servos.NAME.p_gain in robot.yaml, else 800
            act.set_to_position(kp=j.stiffness, kv=sd.kv)
            act.forcelimited = True
            act.forcerange = [-sd.stall, sd.stall]
            act.ctrlrange = [j.body.joint.lower, j.body.joint.upper]
            act.ctrllimited = True
        # load carriers: massless until a load is attached (mass changes need no recompile)
        self.load_bodies: list[str] = []
        for i, eb in enumerate(extra_bodies or []):
            parent = spec.body(eb["link"])
            b = parent.add_body(name=f"load_{i}", pos=list(eb.get("offset", [0, 0, 0])))
            size = eb.get("size", [0.04, 0.04, 0.04])
            b.add_geom(type=mujoco.mjtGeom.mjGEOM_BOX, size=[s / 2 for s in size], rgba=[0.8, 0.45, 0.1, 1],
                       contype=0, conaffinity=0, group=1, mass=1e-6)  # massless until world-load
            self.load_bodies.append(b.name)
        self.spec = spec
        # keep jointless bodies (fixed URDF links, load carriers) apart: the carriers' masses
        # change at run time
        spec.compiler.fusestatic = False
        self.model = spec.compile()
        self.data = mujoco.MjData(self.model)
        m = self.model
        self.qadr = np.array([m.jnt_qposadr[m.joint(j.name).id] for j in robot.joints])
        self.vadr = np.array([m.jnt_dofadr[m.joint(j.name).id] for j in robot.joints])
        self.act = np.array([m.actuator(f"servo_{j.name}").id for j in robot.joints])
        # the same indices as slices where they run contiguously (views instead of gathers)
        self._q, self._v, self._a = (_as_index(a) for a in (self.qadr, self.vadr, self.act))
        self.stall = np.array([s.stall for s in self.servo])
        self.noload = np.array([s.noload for s in self.servo])
        self.sole_ids = [m.geom(n).id for n in self.sole_geoms]
        self.floor_id = m.geom("floor").id
        self.root_body = m.body(robot.bodies[0].name).id
        self.torso_id = m.body(robot.bodies[robot.torso_body].name).id
        self.standing_height = 0.0
        self.enabled = np.ones(len(robot.joints), dtype=bool)
        self._forcerange = m.actuator_forcerange
        self._step_dt, self._nstep = None, 1
        # read once: model.opt builds a wrapper on each access (~10 us, more than a contact pass)
        self._pyramidal = m.opt.cone == mujoco.mjtCone.mjCONE_PYRAMIDAL

    # --- state -------------------------------------------------------------------------
    @property
    def time(self) -> float:
        return float(self.data.time)

    def reset(self, q: np.ndarray, base_yaw: float = 0.0, base_xy=(0.0, 0.0)) -> None:
        """Joint angles q with the robot's lowest sole corner just touching the floor."""
        d = self.data
        mujoco.mj_resetData(self.model, d)
        d.qpos[self.qadr] = q
        d.qpos[0:3] = [base_xy[0], base_xy[1], 1.0]
        d.qpos[3:7] = [math.cos(base_yaw / 2), 0, 0, math.sin(base_yaw / 2)]
        d.ctrl[self.act] = q
        mujoco.mj_kinematics(self.model, d)
        lowest = min(self._geom_lowest(g) for g in self.sole_ids)
        d.qpos[2] -= lowest
        # the firmware's floor frame starts at the mid-point between the soles: put it at base_xy
        mid = 0.5 * (self.sole_pose(0)[0] + self.sole_pose(1)[0])
        d.qpos[0] += base_xy[0] - mid[0]
        d.qpos[1] += base_xy[1] - mid[1]
        mujoco.mj_forward(self.model, d)
        self.standing_height = float(d.xpos[self.root_body][2])

    def _geom_lowest(self, gid: int) -> float:
        d, m = self.data, self.model
        R = d.geom_xmat[gid].reshape(3, 3)
        half = m.geom_size[gid]
        corners = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)]) * half
        return float((d.geom_xpos[gid] + corners @ R.T)[:, 2].min())

    def joint_positions(self) -> np.ndarray:
        return self.data.qpos[self._q].copy()

    def joint_velocities(self) -> np.ndarray:
        return self.data.qvel[self._v].copy()

    def joint_torques(self) -> np.ndarray:
        """Torque each servo produces now (N.m), from the actuator forces."""
        return self.data.actuator_force[self._a].copy()

    def set_targets(self, q_goal: np.ndarray) -> None:
        self.data.ctrl[self._a] = q_goal

    def set_torque(self, enabled: np.ndarray) -> None:
        """Per joint: servo torque on (True) or off (the joint is then only geared friction)."""
        self.enabled = np.asarray(enabled, dtype=bool).copy()

    def step(self, dt: float) -> None:
        """Advance dt seconds; each servo's torque limit follows its torque-speed line."""
        m, d = self.model, self.data
        if dt != self._step_dt:
            self._step_dt, self._nstep = dt, max(1, int(round(dt / m.opt.timestep)))
        # the limit follows the speed once per control period (a servo's own current loop
        # is not faster than that); the physics steps run in one call. min/max are np.clip
        # without its Python-level dispatch (the same values)
        speed = np.abs(d.qvel[self._v])
        lim = self.stall * np.minimum(np.maximum(1.0 - speed / self.noload, 0.05), 1.0) * self.enabled
        fr = self._forcerange
        fr[self._a, 0] = -lim
        fr[self._a, 1] = lim
        mujoco.mj_step(m, d, nstep=self._nstep)

    # --- loads and forces ----------------------------------------------------------------
    def set_load_mass(self, index: int, mass: float) -> None:
        bid = self.model.body(self.load_bodies[index]).id
        old = self.model.body_mass[bid]
        self.model.body_mass[bid] = max(mass, 1e-6)
        if old > 0:
            self.model.body_inertia[bid] *= max(mass, 1e-6) / old
        # derived constants (subtree masses) follow; mj_setConst works on a copy of the state
        # since it leaves the model's reference pose in data
        qpos, qvel, act, ctrl, t = (self.data.qpos.copy(), self.data.qvel.copy(), self.data.act.copy(),
                                    self.data.ctrl.copy(), self.data.time)
        mujoco.mj_setConst(self.model, self.data)
        self.data.qpos[:], self.data.qvel[:], self.data.act[:], self.data.ctrl[:] = qpos, qvel, act, ctrl
        self.data.time = t
        mujoco.mj_forward(self.model, self.data)

    def apply_force(self, body_name: str, force, point_world=None) -> None:
        """A steady force (N, world axes) on a body, at a world point (default its CoM)."""
        bid = self.model.body(body_name).id
        f = np.asarray(force, dtype=float)
        torque = np.zeros(3)
        if point_world is not None:
            torque = np.cross(np.asarray(point_world) - self.data.xipos[bid], f)
        self.data.xfrc_applied[bid, :3] = f
        self.data.xfrc_applied[bid, 3:] = torque

    def clear_forces(self) -> None:
        self.data.xfrc_applied[:] = 0.0

    # --- ground truth ----------------------------------------------------------------------
    def foot_contacts(self) -> list[FootContact]:
        """Per foot (left, right): contact force and centre of pressure on the floor."""
        m, d = self.model, self.data
        out = []
        f6 = np.zeros(6)
        for gid in self.sole_ids:
            F = np.zeros(3)
            mom = np.zeros(2)
            fz = 0.0
            for i in range(d.ncon):
                c = d.contact[i]
                if {c.geom1, c.geom2} != {gid, self.floor_id}:
                    continue
                mujoco.mj_contactForce(m, d, i, f6)
                frame = c.frame.reshape(3, 3)       # rows: normal, tangent1, tangent2 (world)
                fw = frame.T @ f6[:3]
                if c.geom1 == self.floor_id:        # force on geom2 = sole: keep as is
                    pass
                else:
                    fw = -fw
                # normal points from geom1 to geom2; make the force the floor's push on the foot
                if fw[2] < 0:
                    fw = -fw
                F += fw
                fz += fw[2]
                mom += fw[2] * c.pos[:2]
            cop = mom / fz if fz > 1e-6 else None
            out.append(FootContact(F, cop, fz > 1e-6))
        return out

    def foot_loads(self) -> tuple[list[float], list[tuple[float, float] | None]]:
        """Per foot (left, right): the floor's normal push (N, foot_contacts' force[2]) and
        the centre of pressure (x, y) or None, as foot_contacts finds them, for what the
        referee needs each tick: one pass over the contacts in plain floats instead of
        small arrays per contact (for an elliptic cone mj_contactForce is the contact's
        rows of efc_force, normal first)."""
        d = self.data
        fz = [0.0, 0.0]
        mx = [0.0, 0.0]
        my = [0.0, 0.0]
        n = d.ncon
        if n:
            con = d.contact
            floor = self.floor_id
            soles = self.sole_ids
            efc = d.efc_force
            pyramidal = self._pyramidal
            f6 = np.zeros(6)
            for g1, g2, adr, dim, fr, pos, i in zip(con.geom1.tolist(), con.geom2.tolist(), con.efc_address.tolist(),
                                                   con.dim.tolist(), con.frame.tolist(), con.pos.tolist(), range(n)):
                if g1 == floor:
                    other = g2
                elif g2 == floor:
                    other = g1
                else:
                    continue
                if other == soles[0]:
                    side = 0
                elif other == soles[1]:
                    side = 1
                else:
                    continue
                if adr < 0:
                    continue  # no force (mj_contactForce gives zeros)
                if pyramidal:
                    mujoco.mj_contactForce(self.model, d, i, f6)
                    f0, f1, f2 = float(f6[0]), float(f6[1]), float(f6[2])
                else:
                    f0 = float(efc[adr])
                    f1, f2 = (float(efc[adr + 1]), float(efc[adr + 2])) if dim >= 3 else (0.0, 0.0)
                # world z of the force (frame rows: normal, tangent1, tangent2); the floor's
                # push on the foot is the one pointing up
                z = abs(fr[2] * f0 + fr[5] * f1 + fr[8] * f2)
                fz[side] += z
                mx[side] += z * pos[0]
                my[side] += z * pos[1]
        cop = [(mx[k] / fz[k], my[k] / fz[k]) if fz[k] > 1e-6 else None for k in (0, 1)]
        return fz, cop

    def sole_xy_yaw(self, side: int) -> tuple[float, float, float, float]:
        """sole_pose in plain floats: (x, y, z, yaw)."""
        gid = self.sole_ids[side]
        d = self.data
        x, y, z = d.geom_xpos[gid].tolist()
        r = d.geom_xmat[gid].tolist()
        h = -SOLE_THICKNESS / 2
        return x + r[2] * h, y + r[5] * h, z + r[8] * h, math.atan2(r[3], r[0])

    def sole_corners(self, side: int) -> list[tuple[float, float]]:
        """sole_rectangle as (x, y) tuples."""
        gid = self.sole_ids[side]
        d = self.data
        cx, cy, _ = d.geom_xpos[gid].tolist()
        r = d.geom_xmat[gid].tolist()
        hx, hy = self.model.geom_size[gid][:2].tolist()
        return [(cx + r[0] * sx * hx + r[1] * sy * hy, cy + r[3] * sx * hx + r[4] * sy * hy)
                for sx, sy in ((1, 1), (-1, 1), (-1, -1), (1, -1))]

    def sole_pose(self, side: int) -> tuple[np.ndarray, float]:
        """World position of a sole's centre on its contact face and its heading (yaw)."""
        gid = self.sole_ids[side]
        R = self.data.geom_xmat[gid].reshape(3, 3)
        p = self.data.geom_xpos[gid] + R @ np.array([0, 0, -SOLE_THICKNESS / 2])
        return p.copy(), math.atan2(R[1, 0], R[0, 0])

    def sole_rectangle(self, side: int) -> np.ndarray:
        """The four floor-plane corners (x, y) of a sole."""
        gid = self.sole_ids[side]
        R = self.data.geom_xmat[gid].reshape(3, 3)
        hx, hy = self.model.geom_size[gid][:2]
        c = self.data.geom_xpos[gid]
        return np.array([(c + R @ np.array([sx * hx, sy * hy, 0]))[:2] for sx, sy in ((1, 1), (-1, 1), (-1, -1), (1, -1))])

    def pelvis_height(self) -> float:
        return float(self.data.xpos[self.root_body][2])

    def torso_tilt(self) -> float:
        """Angle between the torso's z axis and the vertical, rad."""
        R = self.data.xmat[self.torso_id].reshape(3, 3)
        return float(math.acos(max(-1.0, min(1.0, R[2, 2]))))

    def fallen(self) -> bool:
        return self.pelvis_height() < 0.6 * self.standing_height or self.torso_tilt() > math.radians(45)
