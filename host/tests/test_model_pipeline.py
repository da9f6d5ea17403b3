"""The robot model pipeline: URDF + YAML -> firmware model table. Generated files are
current, the blob round-trips through the firmware's loader, and bad descriptions fail
with a message naming the element, leaving no half-written output."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

from model_variants import REF, copy_reference

from stride.cli import main as stride_main
from stride.core import CoreModel
from stride.model import ModelError, load_robot
from stride.model.compiler import c_source, pack

REPO = REF.parents[1]


def test_committed_model_table_is_current(ref_robot):
    want = c_source(ref_robot, pack(ref_robot))
    have = (REPO / "firmware" / "models" / "ref_biped.c").read_text()
    assert have == want, "firmware/models/ref_biped.c is stale: run `make models`"


def test_reference_urdf_is_current(tmp_path):
    out = tmp_path / "robot.urdf"
    subprocess.run([sys.executable, str(REPO / "scripts" / "gen_ref_biped_urdf.py"), str(out)], check=True)
    assert out.read_text() == (REF / "robot.urdf").read_text(), "robot.urdf is stale: rerun scripts/gen_ref_biped_urdf.py"


def test_compile_is_reproducible(ref_robot):
    assert pack(ref_robot) == pack(load_robot(REF))


def test_reference_robot_is_what_the_issue_asks(ref_robot, ref_core):
    assert 3.3 <= ref_robot.total_mass <= 3.7
    assert abs(ref_core.total_mass - ref_robot.total_mass) < 1e-4
    assert len(ref_robot.joints) == 21 and ref_core.n_joints == 21
    assert all(len(leg) == 6 for leg in ref_core.legs)
    assert all(w >= 0 for w in ref_core.waist) and [len(a) for a in ref_core.arms] == [3, 3]
    models = {j.servo.model for j in ref_robot.joints}
    assert "xm430-w350" in models and len(models) >= 2
    ids = [j.servo.id for j in ref_robot.joints]
    assert len(set(ids)) == len(ids)
    # about 0.55 m tall: sole to the top of the head at the zero pose
    import numpy as np
    bodies, _, soles = ref_core.fk(np.eye(3), np.zeros(3), np.zeros(21))
    head_top = bodies[ref_core.torso_body][1][2] + 0.17 + 0.05
    assert 0.50 <= head_top - soles[0][1][2] <= 0.60


def test_cli_compile_writes_both_outputs(tmp_path, capsys):
    c_out, blob_out = tmp_path / "m.c", tmp_path / "m.stridemodel"
    rc = stride_main(["model", "compile", str(REF), "--c-out", str(c_out), "--blob-out", str(blob_out)])
    assert rc == 0
    assert "21 joints" in capsys.readouterr().out
    assert CoreModel.from_file(blob_out).n_joints == 21
    assert "stride_model_default_blob" in c_out.read_text()


def _broken(tmp_path: Path, edit_yaml=None, edit_urdf=None) -> Path:
    d = copy_reference(tmp_path / "bot")
    if edit_yaml:
        doc = yaml.safe_load((d / "robot.yaml").read_text())
        edit_yaml(doc)
        (d / "robot.yaml").write_text(yaml.safe_dump(doc))
    if edit_urdf:
        (d / "robot.urdf").write_text(edit_urdf((d / "robot.urdf").read_text()))
    return d


def _set(path: list, value):
    def edit(doc):
        node = doc
        for k in path[:-1]:
            node = node[k]
        if value is None:
            del node[path[-1]]
        else:
            node[path[-1]] = value
    return edit


BAD = {
    "unknown joint in a leg": (dict(edit_yaml=_set(["legs", "left", "knee"], "l_kneee")), r"legs\.left\.knee.*'l_kneee'"),
    "leg missing a joint": (dict(edit_yaml=_set(["legs", "right", "ankle_roll"], None)), r"legs\.right.*not a 6-DOF leg.*ankle_roll"),
    "leg joints not a chain": (dict(edit_yaml=_set(["legs", "left", "knee"], "r_knee")), r"legs\.left\.knee.*not a 6-DOF chain"),
    "unknown servo model": (dict(edit_yaml=_set(["servos", "l_knee", "model"], "xm999")), r"servos\.l_knee\.model.*xm999"),
    "duplicate servo id": (dict(edit_yaml=_set(["servos", "r_knee", "id"], 4)), r"servos\.r_knee\.id.*already used by 'l_knee'"),
    "joint without servo": (dict(edit_yaml=_set(["servos", "waist_roll"], None)), r"'waist_roll' has no servo entry"),
    "missing inertia": (dict(edit_urdf=lambda t: re.sub(r'(<link name="l_shank">)\s*<inertial>.*?</inertial>', r"\1", t, flags=re.S)),
                        r"link 'l_shank': missing <inertial>"),
    "non-positive mass": (dict(edit_urdf=lambda t: t.replace('<mass value="0.24"/>', '<mass value="-0.1"/>', 1)),
                          r"link 'l_thigh': mass -0.1 is not positive"),
    "zero mass": (dict(edit_urdf=lambda t: t.replace('<mass value="0.24"/>', '<mass value="0"/>', 1)), r"link 'l_thigh': mass 0.0 is not positive"),
    "unknown link in joint": (dict(edit_urdf=lambda t: t.replace('<child link="l_foot"/>', '<child link="l_fooot"/>')), r"joint 'l_ankle_roll': unknown link 'l_fooot'"),
    "prismatic joint": (dict(edit_urdf=lambda t: t.replace('name="l_knee" type="revolute"', 'name="l_knee" type="prismatic"')), r"joint 'l_knee': type 'prismatic'"),
    "limits reversed": (dict(edit_urdf=lambda t: t.replace('lower="0" upper="2.4"', 'lower="2.4" upper="0"', 1)), r"joint 'l_knee': limit lower 2.4 is not below upper 0"),
    "unknown section": (dict(edit_yaml=_set(["gaits"], {})), r"unknown section 'gaits'"),
    "fractional P gain": (dict(edit_yaml=_set(["servos", "l_knee", "p_gain"], 850.5)), r"servos\.l_knee\.p_gain.*850\.5.*whole"),
    "P gain out of range": (dict(edit_yaml=_set(["servos", "l_knee", "p_gain"], 20000)), r"servos\.l_knee\.p_gain"),
    "sole without width": (dict(edit_yaml=_set(["feet", "left", "width"], None)), r"feet\.left\.width"),
    "hip axes apart": (dict(edit_urdf=lambda t: t.replace('<joint name="l_hip_pitch" type="revolute">\n    <parent link="l_hip_roll_link"/>\n    <child link="l_thigh"/>\n    <origin xyz="0 0 0"',
                                                             '<joint name="l_hip_pitch" type="revolute">\n    <parent link="l_hip_roll_link"/>\n    <child link="l_thigh"/>\n    <origin xyz="0 0 -0.02"')),
                       r"joint 'l_hip_yaw': .*leg geometry unsupported"),
}


@pytest.mark.parametrize("case", sorted(BAD))
def test_bad_description_names_the_element(case, tmp_path, capsys):
    edits, pattern = BAD[case]
    d = _broken(tmp_path, **edits)
    c_out, blob_out = tmp_path / "out.c", tmp_path / "out.stridemodel"
    c_out.write_text("previous")
    rc = stride_main(["model", "compile", str(d), "--c-out", str(c_out), "--blob-out", str(blob_out)])
    err = capsys.readouterr().err
    assert rc == 2
    assert re.search(pattern, err), f"{case}: message was {err!r}"
    assert c_out.read_text() == "previous" and not blob_out.exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["bot", "out.c"], "temporary files left behind"


def test_load_robot_raises_model_error_for_missing_folder(tmp_path):
    with pytest.raises(ModelError, match="no such file"):
        load_robot(tmp_path / "nothing")


def test_firmware_loader_rejects_damaged_blob(ref_robot):
    blob = bytearray(pack(ref_robot))
    blob[40] ^= 0xFF
    with pytest.raises(ModelError, match="checksum"):
        CoreModel(bytes(blob))


def test_a_robot_too_soft_to_stand_on_one_foot_is_warned_about(tmp_path, capsys):
    """The tall heavy variant's ankle roll servos are barely stiffer than the robot topples
    (it falls in turns and side steps): compiling it warns and names the gain to raise; at
    that gain the warning is gone. The reference robot compiles without one."""
    from conftest import VARIANTS
    from model_variants import make_variant

    from stride.model.stance import ankle_roll_stiffness

    assert stride_main(["model", "compile", str(REF), "--no-c", "--blob-out", str(tmp_path / "ref.stridemodel")]) == 0
    assert "warning" not in capsys.readouterr().err
    d = make_variant(tmp_path / "tall", name="long_legs_heavy", **VARIANTS["long_legs_heavy"])
    assert stride_main(["model", "compile", str(d), "--no-c", "--blob-out", str(tmp_path / "tall.stridemodel")]) == 0
    err = capsys.readouterr().err
    for side in ("l", "r"):
        m = re.search(rf"warning: {side}_ankle_roll: .* only (\d\.\d\d) x .* raise servos\.{side}_ankle_roll\.p_gain \(about (\d+)", err)
        assert m and float(m.group(1)) < 1.5, err
    want = int(m.group(2))
    doc = yaml.safe_load((d / "robot.yaml").read_text())
    for side in ("l", "r"):
        doc["servos"][f"{side}_ankle_roll"]["p_gain"] = want
    (d / "robot.yaml").write_text(yaml.safe_dump(doc))
    assert stride_main(["model", "info", str(d)]) == 0
    assert "warning" not in capsys.readouterr().err
    assert all(s.ratio >= 2.0 for s in ankle_roll_stiffness(load_robot(d)))
