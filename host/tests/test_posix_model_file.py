"""The POSIX firmware loads a compiled model file at start (--model) with the same loader
as the built-in table, and refuses a bad file with a message naming it."""

from __future__ import annotations

import subprocess

from stride.cli import main as stride_main
from stride.native import posix_firmware


def test_firmware_runs_a_compiled_variant(variant, tmp_path):
    robot, core = variant
    blob = tmp_path / "v.stridemodel"
    assert stride_main(["model", "compile", str(robot.path), "--no-c", "--blob-out", str(blob)]) == 0
    out = subprocess.run([str(posix_firmware()), "--model", str(blob), "--info"], capture_output=True, text=True, check=True).stdout
    assert f"MODEL {robot.name} joints={len(robot.joints)}" in out
    for j in robot.joints:
        assert f"JOINT {j.index} {j.name} id={j.servo.id}" in out


def test_firmware_refuses_bad_model_file(tmp_path):
    bad = tmp_path / "bad.stridemodel"
    bad.write_bytes(b"JUNK" + bytes(40))
    res = subprocess.run([str(posix_firmware()), "--model", str(bad)], capture_output=True, text=True)
    assert res.returncode != 0 and str(bad) in res.stderr and "bad magic" in res.stderr
    res = subprocess.run([str(posix_firmware()), "--model", str(tmp_path / "missing")], capture_output=True, text=True)
    assert res.returncode != 0 and "cannot open" in res.stderr
