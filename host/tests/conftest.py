"""Shared fixtures: the reference robot and variants, loaded through the model pipeline
and the firmware's own loader (libstride.so, built by `make build`)."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent))

from model_variants import REF, make_variant  # noqa: E402

from stride.core import CoreModel  # noqa: E402
from stride.model import load_robot  # noqa: E402
from stride.model.compiler import pack  # noqa: E402


@pytest.fixture(scope="session")
def ref_robot():
    return load_robot(REF)


@pytest.fixture(scope="session")
def ref_core(ref_robot):
    return CoreModel(pack(ref_robot))


VARIANTS = {
    "long_legs_heavy": dict(leg_scale=1.3, mass_scale=1.4),
    "short_no_arms": dict(leg_scale=0.8, mass_scale=0.7, arms=False),
    "no_waist_flipped_knee": dict(waist=False, flip_right_knee=True, hip_width=0.09),
    "knee_offset": dict(knee_offset_x=0.012, arms=False, waist=False),
}


@pytest.fixture(scope="session", params=sorted(VARIANTS))
def variant(request, tmp_path_factory):
    """(RobotDescription, CoreModel) of each variant model."""
    path = make_variant(tmp_path_factory.mktemp(request.param), name=request.param, **VARIANTS[request.param])
    robot = load_robot(path)
    return robot, CoreModel(pack(robot))
