"""Variants of the reference robot written to a temporary folder, so tests exercise models
the firmware was not tuned for: other leg lengths and masses, no arms, no waist, a knee
offset, a mirrored joint axis."""

from __future__ import annotations

import shutil
import xml.etree.ElementTree as ET
from pathlib import Path

import yaml

REF = Path(__file__).resolve().parents[2] / "models" / "ref_biped"


def _subtree_links(root: ET.Element, link: str) -> set[str]:
    out = {link}
    changed = True
    while changed:
        changed = False
        for j in root.findall("joint"):
            if j.find("parent").get("link") in out and j.find("child").get("link") not in out:
                out.add(j.find("child").get("link"))
                changed = True
    return out


def make_variant(dest: Path, *, leg_scale: float = 1.0, mass_scale: float = 1.0, arms: bool = True,
                 waist: bool = True, knee_offset_x: float = 0.0, flip_right_knee: bool = False,
                 hip_width: float | None = None, name: str = "variant") -> Path:
    dest.mkdir(parents=True, exist_ok=True)
    tree = ET.parse(REF / "robot.urdf")
    root = tree.getroot()
    doc = yaml.safe_load((REF / "robot.yaml").read_text())
    doc["name"] = name
    joints = {j.get("name"): j for j in root.findall("joint")}

    def set_xyz(joint: str, f) -> None:
        o = joints[joint].find("origin")
        xyz = [float(v) for v in o.get("xyz").split()]
        o.set("xyz", " ".join(f"{v:.6g}" for v in f(xyz)))

    for s in ("l", "r"):
        for jn in (f"{s}_knee", f"{s}_ankle_pitch"):
            set_xyz(jn, lambda v: [v[0], v[1], v[2] * leg_scale])
        if knee_offset_x:
            set_xyz(f"{s}_knee", lambda v: [v[0] + knee_offset_x, v[1], v[2]])
            set_xyz(f"{s}_ankle_pitch", lambda v: [v[0] - knee_offset_x, v[1], v[2]])
        if hip_width is not None:
            sign = 1.0 if s == "l" else -1.0
            set_xyz(f"{s}_hip_yaw", lambda v: [v[0], sign * hip_width / 2, v[2]])
    for link in root.findall("link"):
        ine = link.find("inertial")
        if ine is not None:
            m = ine.find("mass")
            m.set("value", f"{float(m.get('value')) * mass_scale:.6g}")
            i = ine.find("inertia")
            for k in ("ixx", "iyy", "izz", "ixy", "ixz", "iyz"):
                i.set(k, f"{float(i.get(k)) * mass_scale:.6g}")
    if flip_right_knee:
        j = joints["r_knee"]
        j.find("axis").set("xyz", "0 -1 0")
        lim = j.find("limit")
        lo, hi = float(lim.get("lower")), float(lim.get("upper"))
        lim.set("lower", f"{-hi:.6g}")
        lim.set("upper", f"{-lo:.6g}")
        rest = doc.get("poses", {}).get("rest", {})
        if "r_knee" in rest:
            rest["r_knee"] = -rest["r_knee"]
    if not arms:
        for side in ("l", "r"):
            drop = _subtree_links(root, f"{side}_shoulder_link")
            for j in list(root.findall("joint")):
                if j.find("child").get("link") in drop:
                    doc["servos"].pop(j.get("name"), None)
                    doc.get("poses", {}).get("rest", {}).pop(j.get("name"), None)
                    root.remove(j)
            for link in list(root.findall("link")):
                if link.get("name") in drop:
                    root.remove(link)
        doc.pop("arms", None)
    if not waist:
        for jn in ("waist_yaw", "waist_roll", "waist_pitch"):
            joints[jn].set("type", "fixed")
            for tag in ("axis", "limit"):
                el = joints[jn].find(tag)
                if el is not None:
                    joints[jn].remove(el)
            doc["servos"].pop(jn, None)
            doc.get("poses", {}).get("rest", {}).pop(jn, None)
        doc.pop("waist", None)
    if "gait" in doc:
        for k in ("step_length", "max_step_length", "foot_clearance"):
            doc["gait"][k] = doc["gait"][k] * leg_scale
        doc["gait"]["pelvis_height"] = doc["gait"]["pelvis_height"] - 0.22 * (1 - leg_scale) * 0.95
        if hip_width is not None:
            doc["gait"]["step_width"] = hip_width
    tree.write(dest / "robot.urdf")
    (dest / "robot.yaml").write_text(yaml.safe_dump(doc, sort_keys=False))
    return dest


def copy_reference(dest: Path) -> Path:
    shutil.copytree(REF, dest, dirs_exist_ok=True)
    return dest
