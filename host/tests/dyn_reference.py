"""Shared helpers of the dynamics tests: the reference model and a variant (different
lengths and masses, no arms, no waist) through load_robot + pack + CoreModel, and the
Pinocchio side of the comparisons (state conversion, wrench transport)."""

from __future__ import annotations

import shutil
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pinocchio as pin
import yaml

from stride.core import CoreModel
from stride.dynamics import BaseMotion, Dynamics
from stride.model import compiler, load_robot
from stride.native import REPO_ROOT

REF_DIR = REPO_ROOT / "models" / "ref_biped"


def make_variant(dst: Path) -> Path:
    """A legs-only biped: longer legs (x1.25), heavier links (x1.4), the torso welded to the
    pelvis (no waist), no arms, a pitched knee origin, a reversed ankle-roll axis and an off-diagonal thigh inertia."""
    dst.mkdir(parents=True, exist_ok=True)
    tree = ET.parse(REF_DIR / "robot.urdf")
    robot = tree.getroot()
    drop_links = {ln.get("name") for ln in robot.findall("link")
                  if any(k in ln.get("name") for k in ("shoulder", "upper_arm", "forearm", "waist"))}
    for j in list(robot.findall("joint")):
        name = j.get("name")
        child = j.find("child").get("link")
        if child in drop_links or name.startswith("waist"):
            robot.remove(j)
    for ln in list(robot.findall("link")):
        if ln.get("name") in drop_links:
            robot.remove(ln)
    weld = ET.SubElement(robot, "joint", name="torso_weld", type="fixed")
    ET.SubElement(weld, "parent", link="pelvis")
    ET.SubElement(weld, "child", link="torso")
    ET.SubElement(weld, "origin", xyz="0 0 0.05", rpy="0 0 0")
    for ln in robot.findall("link"):
        ine = ln.find("inertial")
        if ine is None:
            continue
        m = ine.find("mass")
        m.set("value", f"{float(m.get('value')) * 1.4:.6g}")
        I = ine.find("inertia")
        for k in ("ixx", "iyy", "izz"):
            I.set(k, f"{float(I.get(k)) * 1.4:.6g}")
        if ln.get("name").endswith("thigh"):
            I.set("ixy", f"{0.1 * min(float(I.get('ixx')), float(I.get('iyy'))):.6g}")
    for j in robot.findall("joint"):
        name = j.get("name")
        o = j.find("origin")
        if any(k in name for k in ("knee", "ankle_pitch")):
            x, y, z = (float(v) for v in o.get("xyz").split())
            o.set("xyz", f"{x} {y} {z * 1.25}")
        if name.endswith("knee"):
            o.set("rpy", "0 0.1 0")
        if name == "r_ankle_roll":  # an axis against its coordinate axis: the general path
            j.find("axis").set("xyz", "-1 0 0")
    tree.write(dst / "robot.urdf")
    doc = yaml.safe_load((REF_DIR / "robot.yaml").read_text())
    doc["name"] = "variant_biped"
    for k in ("waist", "torso", "arms"):
        doc.pop(k, None)
    legs = {v for side in doc["legs"].values() for v in side.values()}
    doc["servos"] = {k: v for k, v in doc["servos"].items() if k in legs}
    doc["poses"]["rest"] = {k: v for k, v in doc["poses"]["rest"].items() if k in legs}
    doc["gait"]["pelvis_height"] = 0.34
    (dst / "robot.yaml").write_text(yaml.safe_dump(doc))
    return dst


class Model:
    """One robot seen by both sides: our CoreModel + Dynamics and Pinocchio."""

    def __init__(self, folder: Path):
        self.folder = Path(folder)
        self.robot = load_robot(folder)
        self.core = CoreModel(compiler.pack(self.robot))
        self.dyn = Dynamics(self.core)
        self.names = self.robot.joint_names
        self.n = len(self.names)
        self.pin = pin.buildModelFromUrdf(str(self.folder / self.robot.raw["urdf"]), pin.JointModelFreeFlyer())
        self.data = self.pin.createData()
        self.jid = [self.pin.getJointId(nm) for nm in self.names]
        self.iv = np.array([self.pin.joints[j].idx_v for j in self.jid])
        self.iq = np.array([self.pin.joints[j].idx_q for j in self.jid])
        self.foot_jid = [self.jid[self.core.legs[s][5]] for s in (0, 1)]
        self.lower = np.array([j.body.joint.lower for j in self.robot.joints])
        self.upper = np.array([j.body.joint.upper for j in self.robot.joints])

    def body_jid(self, body: int) -> int:
        """Pinocchio joint id of our body index (0 = root = the free flyer)."""
        return 1 if body == 0 else self.jid[body - 1]

    def pin_state(self, R, p, q, qd, qdd, base: BaseMotion):
        qp = np.zeros(self.pin.nq)
        vp = np.zeros(self.pin.nv)
        ap = np.zeros(self.pin.nv)
        qp[:3] = p
        qp[3:7] = pin.Quaternion(np.asarray(R)).normalized().coeffs()
        vl, wl = R.T @ base.v, R.T @ base.omega
        vp[:3], vp[3:6] = vl, wl
        # free-flyer acceleration is the derivative of the local spatial velocity
        ap[:3] = R.T @ base.a - np.cross(wl, vl)
        ap[3:6] = R.T @ base.alpha
        qp[self.iq], vp[self.iv], ap[self.iv] = q, qd, qdd
        return qp, vp, ap

    def base_world_wrench(self, tau: np.ndarray, R, p) -> np.ndarray:
        """Pinocchio's root generalized force (local frame, about the root origin) as a
        world wrench (f, n about the world origin): the wrench the ground must supply."""
        f = R @ tau[:3]
        n = R @ tau[3:6] + np.cross(p, f)
        return np.concatenate([f, n])

    def foot_force(self, side: int, wrench_world: np.ndarray) -> pin.Force:
        """A world wrench (about the world origin) as a pin.Force in a foot joint's frame."""
        M = self.data.oMi[self.foot_jid[side]]
        return M.actInv(pin.Force(wrench_world[:3], wrench_world[3:]))

    def sole_z(self, R, p, q, side: int) -> float:
        return float(self.core.fk(R, p, q)[2][side][1][2])


def random_state(m: Model, rng: np.random.Generator):
    q = rng.uniform(np.maximum(m.lower, -1.5), np.minimum(m.upper, 1.5))
    qd = rng.uniform(-3.0, 3.0, m.n)
    qdd = rng.uniform(-30.0, 30.0, m.n)
    R = pin.rpy.rpyToMatrix(*rng.uniform(-0.5, 0.5, 3))
    p = rng.uniform(-2.0, 2.0, 3)
    return R, p, q, qd, qdd


def random_base(rng: np.random.Generator) -> BaseMotion:
    return BaseMotion(rng.uniform(-1, 1, 3), rng.uniform(-1, 1, 3), rng.uniform(-8, 8, 3), rng.uniform(-5, 5, 3))


def tol(ref: np.ndarray) -> np.ndarray:
    """The issue's tolerance: 1e-3 N.m or 1e-4 relative, whichever is larger."""
    return np.maximum(1e-3, 1e-4 * np.abs(ref))


__all__ = ["REF_DIR", "make_variant", "Model", "random_state", "random_base", "tol", "shutil"]


def sway_motion(m: Model, T: int, dt: float, amp_y: float = 0.02, freq: float = 0.5, height: float | None = None,
                lift: tuple[int, float, float] | None = None, arm_amp: float = 0.0):
    """A standing sway on a floor at z = 0: the pelvis moves sideways (amp_y sin 2 pi f t)
    and the leg IK keeps both soles flat where they stand. lift = (side, t0, t1) raises that
    foot smoothly by 2 cm between t0 and t1. Returns t, base R list, base p list, q (T x n)."""
    if height is None:
        height = m.robot.gait["pelvis_height"]
    sole0 = [m.core.leg_fk(s, np.zeros(6)) for s in (0, 1)]
    feet = [np.array([sole0[s][1][0], sole0[s][1][1], 0.0]) for s in (0, 1)]
    t = np.arange(T) * dt
    Rs, ps, qs = [], [], []
    for tk in t:
        p = np.array([0.0, amp_y * np.sin(2 * np.pi * freq * tk), height])
        q = np.zeros(m.n)
        for s in (0, 1):
            target = feet[s].copy()
            if lift is not None and lift[0] == s and lift[1] < tk < lift[2]:
                target[2] += 0.02 * np.sin(np.pi * (tk - lift[1]) / (lift[2] - lift[1])) ** 4  # smooth acceleration
            status, q6 = m.core.leg_ik(s, np.eye(3), target - p)
            assert status == "ok", (tk, status)
            q[m.core.legs[s]] = q6
        for arm in m.core.arms:
            if arm:
                q[arm[0]] = arm_amp * np.sin(2 * np.pi * freq * tk)
        Rs.append(np.eye(3))
        ps.append(p)
        qs.append(q)
    return t, Rs, ps, np.array(qs)


def write_motion_csv(path: Path, m: Model, t, Rs, ps, q, contact=None) -> Path:
    cols = ["t", "base_x", "base_y", "base_z", "base_qw", "base_qx", "base_qy", "base_qz"] + m.names
    if contact is not None:
        cols += ["contact_left", "contact_right"]
    lines = [",".join(cols)]
    for k in range(len(t)):
        quat = pin.Quaternion(Rs[k]).coeffs()  # x y z w
        vals = [t[k], *ps[k], quat[3], quat[0], quat[1], quat[2], *q[k]]
        if contact is not None:
            vals += list(contact[k])
        lines.append(",".join(repr(float(v)) for v in vals))
    path.write_text("\n".join(lines) + "\n")
    return path
