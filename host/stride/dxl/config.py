"""The servo list of a robot (ID, model, joint, offset, direction) as the mock and
`stride servos` need it. A full robot description (a YAML naming its URDF) is read with
stride.model.spec.load_robot(), so the checks and the joint order are the model
compiler's; a YAML with only a `servos:` mapping (servos on a bench, before a robot is
assembled) is read directly. Or an ID range with one model (parse_ids)."""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path

import yaml

from ..servo_data import SERVOS
from .control_table import TABLES


@dataclass(frozen=True)
class ServoEntry:
    joint: str
    id: int
    model: str
    offset: float = 0.0      # rad: servo angle = direction * q + offset
    direction: int = 1


def robot_yaml(path: str | Path) -> Path:
    """A model folder (models/ref_biped) or its robot.yaml."""
    p = Path(path)
    if p.is_dir():
        p = p / "robot.yaml"
    if not p.exists():
        raise FileNotFoundError(f"robot description {p} not found")
    return p


def load_servo_map(path: str | Path) -> list[ServoEntry]:
    p = robot_yaml(path)
    doc = yaml.safe_load(p.read_text()) or {}
    if isinstance(doc, dict) and "urdf" in doc:
        from ..model.spec import load_robot

        robot = load_robot(p)
        return [ServoEntry(j.name, j.servo.id, j.servo.model, j.servo.offset, j.servo.direction) for j in robot.joints]
    if not isinstance(doc, dict):
        raise ValueError(f"{p}: not a YAML mapping")
    servos = doc.get("servos")
    if not isinstance(servos, dict) or not servos:
        raise ValueError(f"{p}: no 'servos:' mapping (joint name -> {{id, model, offset, direction}})")
    out = []
    seen: dict[int, str] = {}
    for joint, spec in servos.items():
        if not isinstance(spec, dict) or "id" not in spec or "model" not in spec:
            raise ValueError(f"{p}: servos.{joint} needs at least 'id' and 'model'")
        sid = int(spec["id"])
        model = str(spec["model"]).lower()
        if not 0 <= sid <= 252:
            raise ValueError(f"{p}: servos.{joint}: id {sid} out of range 0..252")
        if sid in seen:
            raise ValueError(f"{p}: servos.{joint}: id {sid} already used by {seen[sid]}")
        if model not in TABLES or model not in SERVOS:
            raise ValueError(f"{p}: servos.{joint}: unknown servo model '{model}' (known: {', '.join(sorted(TABLES))})")
        direction = int(spec.get("direction", 1))
        if direction not in (1, -1):
            raise ValueError(f"{p}: servos.{joint}: direction must be 1 or -1, not {direction}")
        seen[sid] = joint
        out.append(ServoEntry(str(joint), sid, model, float(spec.get("offset", 0.0)), direction))
    return out


def parse_ids(text: str) -> list[int]:
    """'1-20', '1,3,5-7' -> sorted unique IDs."""
    ids: set[int] = set()
    for part in text.split(","):
        part = part.strip()
        m = re.fullmatch(r"(\d+)(?:-(\d+))?", part)
        if not m:
            raise ValueError(f"bad ID list '{text}': '{part}' is not N or N-M")
        a = int(m.group(1))
        b = int(m.group(2) or a)
        if a > b or b > 252:
            raise ValueError(f"bad ID range '{part}' (IDs are 0..252, low to high)")
        ids.update(range(a, b + 1))
    return sorted(ids)


def update_offsets(path: str | Path, offsets: dict[str, float]) -> Path:
    """Rewrite the `offset:` of the named joints in the YAML's servos section in place,
    keeping every other line (and comment) as it was."""
    p = robot_yaml(path)
    lines = p.read_text().splitlines(keepends=True)
    in_servos = False
    done: set[str] = set()
    for i, line in enumerate(lines):
        if re.match(r"^servos\s*:", line):
            in_servos = True
            continue
        if in_servos and re.match(r"^\S", line) and not line.startswith("#"):
            in_servos = False
        if not in_servos:
            continue
        m = re.match(r"^(\s+)([A-Za-z0-9_]+)\s*:\s*\{(.*)\}(.*)$", line.rstrip("\n"))
        if not m or m.group(2) not in offsets:
            continue
        joint = m.group(2)
        body = m.group(3)
        value = f"{offsets[joint]:.4f}"
        if re.search(r"\boffset\s*:", body):
            body = re.sub(r"\boffset\s*:\s*[^,}]+", f"offset: {value}", body)
        else:
            body = body.rstrip() + f", offset: {value}"
        lines[i] = f"{m.group(1)}{joint}: {{{body}}}{m.group(4)}\n"
        done.add(joint)
    missing = set(offsets) - done
    if missing:
        raise ValueError(f"{p}: could not find a one-line servos entry for {', '.join(sorted(missing))}")
    p.write_text("".join(lines))
    return p
