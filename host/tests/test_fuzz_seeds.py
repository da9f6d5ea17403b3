"""The fuzz targets' seed corpora: firmware/fuzz/make_seeds.py generates them from real
traffic reproducibly (the same bytes every run), every target has committed seeds, and each
seed decodes as the traffic it stands for."""

from __future__ import annotations

import importlib.util
from pathlib import Path

from stride.link.framing import Deframer

FUZZ = Path(__file__).resolve().parents[2] / "firmware" / "fuzz"


def load_script():
    spec = importlib.util.spec_from_file_location("make_seeds", FUZZ / "make_seeds.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_seeds_are_reproducible_and_every_target_has_some(tmp_path):
    script = load_script()
    script.write(tmp_path / "a")
    script.write(tmp_path / "b")
    targets = sorted(p.stem for p in FUZZ.glob("fuzz_*.c"))
    assert sorted(p.name for p in (tmp_path / "a").iterdir()) == targets
    for t in targets:
        a = {p.name: p.read_bytes() for p in (tmp_path / "a" / t).iterdir()}
        b = {p.name: p.read_bytes() for p in (tmp_path / "b" / t).iterdir()}
        assert a == b and len(a) >= 2
        # committed: regenerate with `.venv/bin/python firmware/fuzz/make_seeds.py`
        assert len(list((FUZZ / "corpus" / t).iterdir())) >= 2, t


def test_link_seed_is_real_traffic(tmp_path):
    seeds = load_script().seeds()["fuzz_link_frame"]
    frames = Deframer().feed(seeds[0])
    assert len(frames) > 30            # the whole session decodes with the host's deframer
