"""URDF reading for the model compiler: links with inertials, joints with origins, axes and
limits, and the kinematic tree with fixed joints merged into their parent link (the firmware
only sees moving joints and rigid bodies)."""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .errors import ModelError


def rpy_matrix(r: float, p: float, y: float) -> np.ndarray:
    """URDF's fixed-axis roll-pitch-yaw: R = Rz(y) Ry(p) Rx(r)."""
    cr, sr, cp, sp, cy, sy = math.cos(r), math.sin(r), math.cos(p), math.sin(p), math.cos(y), math.sin(y)
    return np.array([[cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
                     [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
                     [-sp, cp * sr, cp * cr]])


@dataclass
class Inertial:
    mass: float
    com: np.ndarray            # in the link frame
    inertia: np.ndarray        # 3x3 about the com, link axes

    @staticmethod
    def zero() -> "Inertial":
        return Inertial(0.0, np.zeros(3), np.zeros((3, 3)))

    def transformed(self, R: np.ndarray, p: np.ndarray) -> "Inertial":
        """This inertial expressed in a frame where the link frame sits at (R, p)."""
        return Inertial(self.mass, R @ self.com + p, R @ self.inertia @ R.T)

    def combined(self, other: "Inertial") -> "Inertial":
        """Two rigidly joined inertials as one (parallel axis theorem)."""
        m = self.mass + other.mass
        if m <= 0.0:
            return Inertial.zero()
        c = (self.mass * self.com + other.mass * other.com) / m
        def shift(i: Inertial) -> np.ndarray:
            d = i.com - c
            return i.inertia + i.mass * (np.dot(d, d) * np.eye(3) - np.outer(d, d))
        return Inertial(m, c, shift(self) + shift(other))


@dataclass
class Joint:
    name: str
    type: str
    parent: str
    child: str
    R: np.ndarray
    p: np.ndarray
    axis: np.ndarray
    lower: float
    upper: float
    effort: float
    velocity: float


@dataclass
class Body:
    """A rigid body of the compiled tree: a moving link with its fixed children merged."""
    name: str
    parent: int                 # body index, -1 for the root
    joint: Joint | None         # joint moving this body (None for the root)
    origin_R: np.ndarray        # parent body frame -> joint frame
    origin_p: np.ndarray
    inertial: Inertial
    links: list[str] = field(default_factory=list)   # URDF links merged in (first = own)
    link_frames: dict[str, tuple[np.ndarray, np.ndarray]] = field(default_factory=dict)


def parse_floats(text: str | None, n: int, what: str) -> np.ndarray:
    if text is None:
        return np.zeros(n)
    try:
        vals = [float(v) for v in text.split()]
    except ValueError:
        raise ModelError(f"{what}: '{text}' is not {n} numbers") from None
    if len(vals) != n or not all(math.isfinite(v) for v in vals):
        raise ModelError(f"{what}: '{text}' is not {n} finite numbers")
    return np.array(vals)


def parse_origin(el: ET.Element | None, what: str) -> tuple[np.ndarray, np.ndarray]:
    if el is None:
        return np.eye(3), np.zeros(3)
    xyz = parse_floats(el.get("xyz"), 3, f"{what} origin xyz")
    rpy = parse_floats(el.get("rpy"), 3, f"{what} origin rpy")
    return rpy_matrix(*rpy), xyz


def _inertial(link: ET.Element) -> Inertial | None:
    el = link.find("inertial")
    name = link.get("name")
    if el is None:
        return None
    R, p = parse_origin(el.find("origin"), f"link '{name}' inertial")
    mass_el = el.find("mass")
    if mass_el is None or mass_el.get("value") is None:
        raise ModelError(f"link '{name}': <inertial> has no <mass value=...>")
    try:
        mass = float(mass_el.get("value"))
    except ValueError:
        raise ModelError(f"link '{name}': mass '{mass_el.get('value')}' is not a number") from None
    if not math.isfinite(mass) or mass <= 0.0:
        raise ModelError(f"link '{name}': mass {mass} is not positive")
    iel = el.find("inertia")
    if iel is None:
        raise ModelError(f"link '{name}': <inertial> has no <inertia>")
    try:
        ixx, ixy, ixz, iyy, iyz, izz = (float(iel.get(k, "nan")) for k in ("ixx", "ixy", "ixz", "iyy", "iyz", "izz"))
    except ValueError:
        raise ModelError(f"link '{name}': <inertia> has a non-numeric entry") from None
    I = np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]])
    if not np.all(np.isfinite(I)):
        raise ModelError(f"link '{name}': <inertia> needs all of ixx ixy ixz iyy iyz izz")
    ev = np.linalg.eigvalsh(I)
    if ev[0] < -1e-12 or ev[2] > ev[0] + ev[1] + 1e-9:
        raise ModelError(f"link '{name}': inertia is not physical (principal moments {ev.tolist()})")
    return Inertial(mass, p, R @ I @ R.T)


@dataclass
class Urdf:
    name: str
    root: str
    links: dict[str, ET.Element]
    inertials: dict[str, Inertial | None]
    joints: list[Joint]

    @staticmethod
    def load(path: Path) -> "Urdf":
        try:
            tree = ET.parse(path)
        except (ET.ParseError, OSError) as exc:
            raise ModelError(f"{path}: cannot read URDF: {exc}") from None
        robot = tree.getroot()
        if robot.tag != "robot":
            raise ModelError(f"{path}: root element is <{robot.tag}>, not <robot>")
        links: dict[str, ET.Element] = {}
        for link in robot.findall("link"):
            name = link.get("name")
            if not name:
                raise ModelError(f"{path}: a <link> has no name")
            if name in links:
                raise ModelError(f"{path}: link '{name}' defined twice")
            links[name] = link
        joints: list[Joint] = []
        seen_children: dict[str, str] = {}
        for el in robot.findall("joint"):
            name = el.get("name") or "?"
            jtype = el.get("type")
            parent = el.find("parent")
            child = el.find("child")
            if parent is None or child is None:
                raise ModelError(f"joint '{name}': needs <parent> and <child>")
            pl, cl = parent.get("link"), child.get("link")
            for ln in (pl, cl):
                if ln not in links:
                    raise ModelError(f"joint '{name}': unknown link '{ln}'")
            if cl in seen_children:
                raise ModelError(f"joint '{name}': link '{cl}' already has parent joint '{seen_children[cl]}'")
            seen_children[cl] = name
            if jtype not in ("revolute", "continuous", "fixed"):
                raise ModelError(f"joint '{name}': type '{jtype}' is not supported (revolute, continuous or fixed)")
            R, p = parse_origin(el.find("origin"), f"joint '{name}'")
            axis = np.array([1.0, 0.0, 0.0])
            if el.find("axis") is not None:
                axis = parse_floats(el.find("axis").get("xyz"), 3, f"joint '{name}' axis")
            if jtype != "fixed":
                n = np.linalg.norm(axis)
                if n < 1e-9:
                    raise ModelError(f"joint '{name}': axis is zero")
                axis = axis / n
            lower, upper, effort, velocity = -math.pi, math.pi, 0.0, 0.0
            lim = el.find("limit")
            if jtype == "revolute":
                if lim is None:
                    raise ModelError(f"joint '{name}': revolute joint without <limit>")
                try:
                    lower = float(lim.get("lower", "0"))
                    upper = float(lim.get("upper", "0"))
                    effort = float(lim.get("effort", "0"))
                    velocity = float(lim.get("velocity", "0"))
                except ValueError:
                    raise ModelError(f"joint '{name}': <limit> has a non-numeric attribute") from None
                if not (lower < upper):
                    raise ModelError(f"joint '{name}': limit lower {lower} is not below upper {upper}")
            joints.append(Joint(name, jtype, pl, cl, R, p, axis, lower, upper, effort, velocity))
        roots = [ln for ln in links if ln not in seen_children]
        if len(roots) != 1:
            raise ModelError(f"{path}: expected one root link, found {roots}")
        return Urdf(robot.get("name", path.stem), roots[0], links,
                    {n: _inertial(el) for n, el in links.items()}, joints)

    def bodies(self) -> list[Body]:
        """The moving tree in depth-first order (parents before children), fixed joints
        merged. Links without <inertial> are allowed only as massless fixed frames."""
        children: dict[str, list[Joint]] = {}
        for j in self.joints:
            children.setdefault(j.parent, []).append(j)

        def inertial_of(link: str, moving: bool) -> Inertial:
            ine = self.inertials[link]
            if ine is None:
                if moving:
                    raise ModelError(f"link '{link}': missing <inertial> (mass and inertia)")
                return Inertial.zero()
            return ine

        root_inertial = inertial_of(self.root, True)
        bodies = [Body(self.root, -1, None, np.eye(3), np.zeros(3), root_inertial, [self.root],
                       {self.root: (np.eye(3), np.zeros(3))})]
        # Depth-first pre-order in URDF order (as Pinocchio numbers joints). Items are
        # (link, body index, link frame in that body's frame) or (joint, parent body, ...).
        stack: list[tuple] = [("link", self.root, 0, np.eye(3), np.zeros(3))]
        while stack:
            kind, item, bi, R_lb, p_lb = stack.pop()
            if kind == "link":
                for j in reversed(children.get(item, [])):
                    stack.append(("joint", j, bi, R_lb, p_lb))
                continue
            j = item
            R = R_lb @ j.R          # joint frame in the body frame
            p = R_lb @ j.p + p_lb
            if j.type == "fixed":
                body = bodies[bi]
                body.inertial = body.inertial.combined(inertial_of(j.child, False).transformed(R, p))
                body.links.append(j.child)
                body.link_frames[j.child] = (R, p)
                stack.append(("link", j.child, bi, R, p))
            else:
                bodies.append(Body(j.child, bi, j, R, p, inertial_of(j.child, True), [j.child],
                                   {j.child: (np.eye(3), np.zeros(3))}))
                stack.append(("link", j.child, len(bodies) - 1, np.eye(3), np.zeros(3)))
        return bodies
