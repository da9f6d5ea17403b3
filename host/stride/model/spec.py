"""A robot description: the URDF plus the YAML beside it (joint roles, servos, feet,
strength, gait defaults), checked and resolved into one object the compiler, the mock servo
bus and the simulation all read. The format is documented in docs/model-format.md."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from .. import servo_data
from .errors import ModelError
from .urdf import Body, Urdf

LEG_JOINTS = ("hip_yaw", "hip_roll", "hip_pitch", "knee", "ankle_pitch", "ankle_roll")
WAIST_JOINTS = ("yaw", "roll", "pitch")
SIDES = ("left", "right")
MAX_JOINTS = 32          # STRIDE_MAX_JOINTS in firmware/core/stride_model.h
MAX_ARM_JOINTS = 4       # STRIDE_MAX_ARM_JOINTS
NAME_LEN = 24            # STRIDE_NAME_LEN (including the terminating NUL)
GAIT_KEYS = ("control_rate_hz", "step_length", "step_width", "step_duration", "double_support",
             "foot_clearance", "pelvis_height", "max_step_length", "max_step_turn")


@dataclass
class Servo:
    id: int
    model: str
    model_number: int
    offset: float
    direction: int


@dataclass
class Strength:
    """Available torque of one direction: (c0 + c1 q + c2 q^2) * max(0, 1 - |qd|/speed0)."""
    c: tuple[float, float, float]
    speed0: float


@dataclass
class JointInfo:
    index: int
    name: str
    body: Body
    servo: Servo
    q_rest: float
    stiffness: float          # N.m/rad, the servo's position loop
    strength_pos: Strength
    strength_neg: Strength
    p_gain: int = int(servo_data.DEFAULT_P_GAIN)   # Position P Gain register the driver writes


@dataclass
class Sole:
    center: np.ndarray
    rpy: np.ndarray
    length: float
    width: float


@dataclass
class RobotDescription:
    name: str
    path: Path
    urdf: Urdf
    bodies: list[Body]
    joints: list[JointInfo]
    legs: dict[str, list[int]]
    waist: list[int]                  # -1 where absent
    arms: dict[str, list[int]]
    torso_body: int
    soles: dict[str, Sole]
    gait: dict[str, float]
    raw: dict[str, Any] = field(repr=False, default_factory=dict)

    def joint(self, name: str) -> JointInfo:
        for j in self.joints:
            if j.name == name:
                return j
        raise KeyError(name)

    @property
    def joint_names(self) -> list[str]:
        return [j.name for j in self.joints]

    @property
    def total_mass(self) -> float:
        return float(sum(b.inertial.mass for b in self.bodies))


def _num(v: Any, what: str, lo: float | None = None, hi: float | None = None) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(float(v)):
        raise ModelError(f"{what}: '{v}' is not a number")
    x = float(v)
    if (lo is not None and x < lo) or (hi is not None and x > hi):
        raise ModelError(f"{what}: {x} is outside [{lo}, {hi}]")
    return x


def _vec(v: Any, n: int, what: str) -> np.ndarray:
    if not isinstance(v, (list, tuple)) or len(v) != n:
        raise ModelError(f"{what}: expected a list of {n} numbers, got '{v}'")
    return np.array([_num(x, what) for x in v])


def _map(doc: dict, key: str, where: str, required: bool = True) -> dict:
    v = doc.get(key)
    if v is None:
        if required:
            raise ModelError(f"{where}: missing '{key}' section")
        return {}
    if not isinstance(v, dict):
        raise ModelError(f"{where}: '{key}' must be a mapping")
    return v


def _leg_geometry_length(bodies: list[Body], chain: list[int]) -> float:
    """Hip-to-ankle distance of a straight leg (q = 0), from the joint origins."""
    R, p = np.eye(3), np.zeros(3)
    pts = []
    for bi in chain:
        b = bodies[bi]
        p = R @ b.origin_p + p
        R = R @ b.origin_R
        pts.append(p.copy())
    return float(np.linalg.norm(pts[-1] - pts[0]))


def load_robot(path: str | Path) -> RobotDescription:
    """Read models/NAME (a folder with robot.yaml) or a YAML file; raise ModelError naming
    the offending element on any problem."""
    path = Path(path)
    yaml_path = path / "robot.yaml" if path.is_dir() else path
    if not yaml_path.exists():
        raise ModelError(f"{yaml_path}: no such file (a model folder holds robot.yaml and its URDF)")
    try:
        doc = yaml.safe_load(yaml_path.read_text())
    except yaml.YAMLError as exc:
        raise ModelError(f"{yaml_path}: not valid YAML: {exc}") from None
    if not isinstance(doc, dict):
        raise ModelError(f"{yaml_path}: top level must be a mapping")
    where = str(yaml_path)
    known = {"name", "urdf", "legs", "feet", "waist", "torso", "arms", "servos", "strength", "poses", "gait"}
    for k in doc:
        if k not in known:
            raise ModelError(f"{where}: unknown section '{k}' (known: {', '.join(sorted(known))})")
    name = str(doc.get("name") or yaml_path.parent.name)
    if len(name.encode()) >= NAME_LEN:
        raise ModelError(f"{where}: name '{name}' longer than {NAME_LEN - 1} bytes")
    urdf_rel = doc.get("urdf")
    if not isinstance(urdf_rel, str):
        raise ModelError(f"{where}: 'urdf' must name the URDF file beside it")
    urdf = Urdf.load(yaml_path.parent / urdf_rel)
    bodies = urdf.bodies()
    moving = bodies[1:]
    if len(moving) > MAX_JOINTS:
        raise ModelError(f"{urdf_rel}: {len(moving)} moving joints, more than the firmware's maximum {MAX_JOINTS}")
    by_joint = {b.joint.name: i for i, b in enumerate(bodies) if b.joint is not None}
    by_link: dict[str, int] = {}
    for i, b in enumerate(bodies):
        for ln in b.links:
            by_link[ln] = i
    for b in bodies:
        for nm in [b.name] + ([b.joint.name] if b.joint else []):
            if len(nm.encode()) >= NAME_LEN:
                raise ModelError(f"{urdf_rel}: name '{nm}' longer than {NAME_LEN - 1} bytes")

    def joint_idx(jname: Any, what: str) -> int:
        if not isinstance(jname, str):
            raise ModelError(f"{where}: {what}: expected a joint name, got '{jname}'")
        if jname not in by_joint:
            fixed = any(j.name == jname for j in urdf.joints)
            why = "is a fixed joint" if fixed else "is not a joint of the URDF"
            raise ModelError(f"{where}: {what}: '{jname}' {why}")
        return by_joint[jname] - 1

    # legs: exactly six named joints, a chain from the root
    legs_doc = _map(doc, "legs", where)
    legs: dict[str, list[int]] = {}
    for side in SIDES:
        leg = legs_doc.get(side)
        if not isinstance(leg, dict):
            raise ModelError(f"{where}: legs.{side}: missing (a leg maps {', '.join(LEG_JOINTS)} to joints)")
        extra = [k for k in leg if k not in LEG_JOINTS]
        if extra:
            raise ModelError(f"{where}: legs.{side}: unknown leg joint role '{extra[0]}' (a leg is 6-DOF: {', '.join(LEG_JOINTS)})")
        missing = [k for k in LEG_JOINTS if k not in leg]
        if missing:
            raise ModelError(f"{where}: legs.{side}: not a 6-DOF leg, missing {', '.join(missing)}")
        idx = [joint_idx(leg[k], f"legs.{side}.{k}") for k in LEG_JOINTS]
        parent = 0
        for k, ji in zip(LEG_JOINTS, idx):
            if bodies[ji + 1].parent != parent:
                pname = bodies[bodies[ji + 1].parent].name
                raise ModelError(f"{where}: legs.{side}.{k}: joint '{leg[k]}' hangs from '{pname}', "
                                 f"not from the previous joint of the leg ('{bodies[parent].name}'): not a 6-DOF chain")
            parent = ji + 1
        legs[side] = idx
    if set(legs["left"]) & set(legs["right"]):
        raise ModelError(f"{where}: legs: left and right share a joint")

    waist = [-1, -1, -1]
    wdoc = _map(doc, "waist", where, required=False)
    for k in wdoc:
        if k not in WAIST_JOINTS:
            raise ModelError(f"{where}: waist: unknown role '{k}' (yaw, roll, pitch)")
    for i, k in enumerate(WAIST_JOINTS):
        if k in wdoc:
            waist[i] = joint_idx(wdoc[k], f"waist.{k}")

    arms: dict[str, list[int]] = {}
    adoc = _map(doc, "arms", where, required=False)
    for k in adoc:
        if k not in SIDES:
            raise ModelError(f"{where}: arms: unknown side '{k}' (left, right)")
    for side in SIDES:
        lst = adoc.get(side, []) or []
        if not isinstance(lst, list) or len(lst) > MAX_ARM_JOINTS:
            raise ModelError(f"{where}: arms.{side}: a list of at most {MAX_ARM_JOINTS} joint names")
        arms[side] = [joint_idx(j, f"arms.{side}") for j in lst]

    torso_link = doc.get("torso")
    if torso_link is None:
        torso_body = waist[2] + 1 if waist[2] >= 0 else 0
    elif torso_link not in by_link:
        raise ModelError(f"{where}: torso: '{torso_link}' is not a link of the URDF")
    else:
        torso_body = by_link[torso_link]

    # feet
    fdoc = _map(doc, "feet", where)
    soles: dict[str, Sole] = {}
    for side in SIDES:
        f = fdoc.get(side)
        if not isinstance(f, dict):
            raise ModelError(f"{where}: feet.{side}: missing sole rectangle (center, length, width)")
        for k in f:
            if k not in ("center", "rpy", "length", "width"):
                raise ModelError(f"{where}: feet.{side}: unknown key '{k}'")
        if "center" not in f:
            raise ModelError(f"{where}: feet.{side}: missing 'center'")
        soles[side] = Sole(_vec(f["center"], 3, f"feet.{side}.center"),
                           _vec(f.get("rpy", [0, 0, 0]), 3, f"feet.{side}.rpy"),
                           _num(f.get("length"), f"feet.{side}.length", 1e-3, 2.0),
                           _num(f.get("width"), f"feet.{side}.width", 1e-3, 2.0))

    # strength and servos
    sdoc = _map(doc, "strength", where, required=False)
    for k in sdoc:
        if k not in ("voltage", "derating", "joints"):
            raise ModelError(f"{where}: strength: unknown key '{k}'")
    derating = _num(sdoc.get("derating", 0.5), "strength.derating", 0.01, 1.0)
    overrides = sdoc.get("joints", {}) or {}
    servos_doc = _map(doc, "servos", where)
    for jn in servos_doc:
        joint_idx(jn, "servos")
    for jn in overrides:
        joint_idx(jn, "strength.joints")
    poses = _map(doc, "poses", where, required=False)
    rest = poses.get("rest", {}) or {}
    for jn in rest:
        joint_idx(jn, "poses.rest")

    joints: list[JointInfo] = []
    used_ids: dict[int, str] = {}
    for bi, b in enumerate(bodies[1:], start=1):
        jn = b.joint.name
        sv = servos_doc.get(jn)
        if not isinstance(sv, dict):
            raise ModelError(f"{where}: servos: joint '{jn}' has no servo entry (id, model, offset, direction)")
        for k in sv:
            if k not in ("id", "model", "offset", "direction", "p_gain"):
                raise ModelError(f"{where}: servos.{jn}: unknown key '{k}'")
        sid = sv.get("id")
        if isinstance(sid, bool) or not isinstance(sid, int) or not 0 <= sid <= 252:
            raise ModelError(f"{where}: servos.{jn}.id: '{sid}' is not a bus ID 0..252")
        if sid in used_ids:
            raise ModelError(f"{where}: servos.{jn}.id: {sid} already used by '{used_ids[sid]}'")
        used_ids[sid] = jn
        try:
            spec = servo_data.servo(str(sv.get("model", "")))
        except KeyError as exc:
            raise ModelError(f"{where}: servos.{jn}.model: {exc.args[0]}") from None
        direction = sv.get("direction", 1)
        if direction not in (1, -1):
            raise ModelError(f"{where}: servos.{jn}.direction: '{direction}' must be 1 or -1")
        offset = _num(sv.get("offset", 0.0), f"servos.{jn}.offset", -math.pi, math.pi)
        volt = _num(sdoc.get("voltage", spec.voltage), "strength.voltage", 6.0, 30.0)
        scale = volt / spec.voltage
        base = Strength((spec.stall_torque * scale * derating, 0.0, 0.0), spec.noload_speed * scale)
        sp = sn = base
        ov = overrides.get(jn)
        if ov is not None:
            if not isinstance(ov, dict):
                raise ModelError(f"{where}: strength.joints.{jn}: a mapping with pos/neg polynomials and speed0")
            s0 = _num(ov.get("speed0", base.speed0), f"strength.joints.{jn}.speed0", 1e-3)
            sp = Strength(tuple(_vec(ov.get("pos", list(base.c)), 3, f"strength.joints.{jn}.pos")), s0)
            sn = Strength(tuple(_vec(ov.get("neg", list(base.c)), 3, f"strength.joints.{jn}.neg")), s0)
        q_rest = _num(rest.get(jn, 0.0), f"poses.rest.{jn}", b.joint.lower, b.joint.upper)
        p_gain = _num(sv.get("p_gain", servo_data.DEFAULT_P_GAIN), f"servos.{jn}.p_gain", 1.0, 16383.0)
        if p_gain != int(p_gain):
            raise ModelError(f"{where}: servos.{jn}.p_gain: '{p_gain}' must be a whole register value")
        joints.append(JointInfo(bi - 1, jn, b, Servo(sid, spec.name, spec.model_number, offset, int(direction)),
                                q_rest, spec.position_stiffness(p_gain, volt), sp, sn, int(p_gain)))

    # gait defaults, scaled from the leg where omitted
    gdoc = _map(doc, "gait", where, required=False)
    for k in gdoc:
        if k not in GAIT_KEYS:
            raise ModelError(f"{where}: gait: unknown key '{k}' (known: {', '.join(GAIT_KEYS)})")
    leg_len = _leg_geometry_length(bodies, [i + 1 for i in legs["left"]])
    sole_drop = float(abs(soles["left"].center[2]))
    hip_w = float(abs(bodies[legs["left"][0] + 1].origin_p[1] - bodies[legs["right"][0] + 1].origin_p[1]))
    defaults = {
        "control_rate_hz": 200.0, "step_length": 0.22 * leg_len, "step_width": hip_w,
        "step_duration": 0.5, "double_support": 0.2, "foot_clearance": 0.1 * leg_len,
        "pelvis_height": 0.92 * (leg_len + sole_drop), "max_step_length": 0.35 * leg_len,
        "max_step_turn": 0.35,
    }
    ranges = {"control_rate_hz": (10, 2000), "step_length": (0, 1), "step_width": (0, 1),
              "step_duration": (0.1, 5), "double_support": (0, 0.9), "foot_clearance": (0.001, 0.5),
              "pelvis_height": (0.01, 3), "max_step_length": (0.001, 1), "max_step_turn": (0.01, 1.6)}
    gait = {k: _num(gdoc.get(k, defaults[k]), f"gait.{k}", *ranges[k]) for k in GAIT_KEYS}

    return RobotDescription(name, yaml_path.parent, urdf, bodies, joints, legs, waist, arms,
                            torso_body, soles, gait, doc)
