"""Variant robots for the gait tests: the reference biped rewritten into a temporary folder
with other leg lengths and masses, optionally without waist and arms, and another control
rate, so nothing in the generator can lean on the reference robot's numbers."""

from __future__ import annotations

import copy
import xml.etree.ElementTree as ET
from pathlib import Path

import yaml

REF = Path(__file__).resolve().parents[2] / "models" / "ref_biped"
WAIST = ("waist_yaw", "waist_roll", "waist_pitch")
ARM_PREFIXES = ("l_shoulder", "l_elbow", "r_shoulder", "r_elbow")


def write_variant(dest: Path, *, thigh: float = 0.14, shank: float = 0.13, mass_scale: float = 1.4,
                  waist: bool = False, arms: bool = False, rate_hz: float = 100.0, name: str = "variant") -> Path:
    """Write dest/robot.urdf + dest/robot.yaml; return dest."""
    dest.mkdir(parents=True, exist_ok=True)
    tree = ET.parse(REF / "robot.urdf")
    root = tree.getroot()
    root.set("name", name)
    joints = {j.get("name"): j for j in root.findall("joint")}
    links = {ln.get("name"): ln for ln in root.findall("link")}
    drop_joints: set[str] = set()
    if not arms:
        drop_joints |= {n for n in joints if n.startswith(ARM_PREFIXES)}
    if not waist:
        drop_joints |= set(WAIST)
    for jn in drop_joints:
        j = joints[jn]
        child = j.find("child").get("link")
        root.remove(j)
        if not waist and jn == "waist_pitch":
            continue  # the torso stays, fixed to the pelvis below
        if child in links and not (not waist and child == "torso"):
            root.remove(links[child])
    if not waist:
        fixed = ET.SubElement(root, "joint", {"name": "torso_fixed", "type": "fixed"})
        ET.SubElement(fixed, "parent", {"link": "pelvis"})
        ET.SubElement(fixed, "child", {"link": "torso"})
        ET.SubElement(fixed, "origin", {"xyz": "0 0 0.05", "rpy": "0 0 0"})
    for side in ("l", "r"):
        joints[f"{side}_knee"].find("origin").set("xyz", f"0 0 {-thigh:.6g}")
        joints[f"{side}_ankle_pitch"].find("origin").set("xyz", f"0 0 {-shank:.6g}")
    for ln in root.findall("link"):
        m = ln.find("inertial/mass")
        if m is not None:
            m.set("value", f"{float(m.get('value')) * mass_scale:.6g}")
        inertia = ln.find("inertial/inertia")
        if inertia is not None:
            for k in ("ixx", "iyy", "izz"):
                inertia.set(k, f"{float(inertia.get(k)) * mass_scale:.6g}")
    tree.write(dest / "robot.urdf")

    doc = yaml.safe_load((REF / "robot.yaml").read_text())
    doc = copy.deepcopy(doc)
    doc["name"] = name
    kept = {j.get("name") for j in root.findall("joint") if j.get("type") != "fixed"}
    doc["servos"] = {k: v for k, v in doc["servos"].items() if k in kept}
    doc["poses"]["rest"] = {k: v for k, v in doc["poses"]["rest"].items() if k in kept}
    if not waist:
        doc.pop("waist", None)
    if not arms:
        doc.pop("arms", None)
    # gait defaults scaled from the new leg by the loader, except the rate
    doc["gait"] = {"control_rate_hz": rate_hz}
    (dest / "robot.yaml").write_text(yaml.safe_dump(doc, sort_keys=False))
    return dest
